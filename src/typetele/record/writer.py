"""The crash-safe dataset writer: whole episodes appended to a zarr store, or none of them.

Frames of the open episode are written past the committed end of the ``data/``
arrays, a chunk at a time (RGB every frame, low-dimensional arrays at the end);
``meta/episode_ends`` is extended only after all of them are on disk, so it
never references a half-written episode. Every file is replaced atomically
(zarr's local store writes a temporary file and renames it). Opening a store
repairs what a killed writer left: trailing ``episode_ends`` that are not
increasing or point past the data are dropped, data past the last end is
truncated, and leftover temporary files are removed.

Durability is against a killed process (the OS page cache survives it), not a
power cut: nothing is fsync-ed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from typetele.record.errors import DatasetError, FrameError
from typetele.record.frame import N_POINTS, STATE_DIM, STATE_FIELDS, RecordFrame
from typetele.record.layout import (
    DATASET_FORMAT,
    DATASET_VERSION,
    ArraySpec,
    array_specs,
    base_metadata,
    register_image_codecs,
    rgb_codec_name,
)

TYPE_NONE = -1


def _open_group(path: Path, mode: str) -> Any:
    import zarr

    return zarr.open_group(store=str(path), mode=mode, zarr_format=2 if mode != "r" else None)


def _remove_partial_files(path: Path) -> int:
    """Delete the temporary ``*.partial`` files a killed atomic write leaves; returns how many."""
    count = 0
    for leftover in path.rglob("*.partial"):
        leftover.unlink(missing_ok=True)
        count += 1
    return count


def valid_episode_ends(ends: np.ndarray, n_data: int) -> int:
    """How many leading entries of ``ends`` are a valid episode index: strictly increasing, > 0, <= ``n_data``."""
    ends = np.asarray(ends, dtype=np.int64)
    ok = (ends > np.concatenate([[0], ends[:-1]])) & (ends <= n_data)
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if len(bad) else len(ends)


class EpisodeWriter:
    """Appends episodes of :class:`RecordFrame` to a store, creating or repairing it on open.

    Not thread-safe: one thread (the recorder's) calls it.

    Args:
        path: the store directory (created when missing).
        fps: frame rate recorded in the metadata; ``None`` keeps an existing store's (15 for a new one).
        num_points: points per cloud; ``None``: as stored (4096 for a new one).
        rgb_shape: (H, W) of the RGB images, or ``None`` for no RGB. Ignored for an existing store.
        rgb_codec: ``"jpeg"`` (each frame a JPEG of ``jpeg_quality``) or ``"lossless"`` (Blosc/zstd);
            ignored for an existing store.
        state_fields: the 44 names of state and action values.
        metadata: extra root attributes for a new store (JSON values).
        checkpoint: called with ``"frame_written"`` and ``"data_written"`` (before the episode is
            committed); a hook for crash tests.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        fps: float | None = None,
        num_points: int | None = None,
        rgb_shape: tuple[int, int] | None = (480, 640),
        rgb_codec: str = "jpeg",
        jpeg_quality: int = 90,
        state_fields: Sequence[str] = STATE_FIELDS,
        metadata: dict[str, Any] | None = None,
        checkpoint: Callable[[str], None] | None = None,
    ) -> None:
        self.path = Path(path)
        self._checkpoint = checkpoint
        register_image_codecs()
        if (self.path / ".zgroup").exists():
            self._root = _open_group(self.path, "r+")
            self._check_existing(fps, num_points)
        else:
            if self.path.exists() and any(self.path.iterdir()):
                raise DatasetError(str(self.path), "exists and is not a TypeTele dataset (no .zgroup); pick a new path")
            if len(state_fields) != STATE_DIM:
                raise FrameError(f"state_fields: expected {STATE_DIM} names, got {len(state_fields)}")
            codec = rgb_codec_name(rgb_codec, jpeg_quality)
            self._root = self._create(fps or 15.0, num_points or N_POINTS, rgb_shape, codec, tuple(state_fields),
                                      metadata)
        attrs = self._root.attrs.asdict()
        self.fps = float(attrs["fps"])
        self.num_points = int(attrs["num_points"])
        self.rgb_shape = None if attrs["rgb_shape"] is None else tuple(attrs["rgb_shape"][:2])
        self._type_ids: list[str] = list(attrs["type_ids"])
        self._specs = array_specs(self.num_points, STATE_DIM, self.rgb_shape, attrs["rgb_codec"])
        self._arrays = {s.name: self._root["data"][s.name] for s in self._specs}
        self._ends = self._root["meta"]["episode_ends"]
        self.recovered_frames = self._recover()
        self._committed = self._committed_end()
        self._pending: dict[str, list[np.ndarray]] | None = None
        self._written: dict[str, int] = {}
        self._episode_frames = 0

    # ------------------------------------------------------------------ open / create
    def _create(
        self,
        fps: float,
        num_points: int,
        rgb_shape: tuple[int, int] | None,
        rgb_codec: str,
        fields: tuple[str, ...],
        metadata: dict[str, Any] | None,
    ) -> Any:
        if not fps > 0:
            raise DatasetError(str(self.path), f"fps must be > 0, got {fps!r}")
        root = _open_group(self.path, "w")
        root.attrs.update(base_metadata(fps=fps, state_fields=fields, num_points=num_points, rgb_shape=rgb_shape,
                                        rgb_codec=rgb_codec, extra=metadata))
        data = root.require_group("data")
        for spec in array_specs(num_points, STATE_DIM, rgb_shape, rgb_codec):
            self._create_array(data, spec)
        ends = ArraySpec("episode_ends", (), "int64", 1024, "blosc0")
        root.require_group("meta").create_array(ends.name, shape=(0,), chunks=(ends.chunk_frames,), dtype=ends.dtype,
                                                compressors=ends.compressor(), fill_value=0)
        return root

    @staticmethod
    def _create_array(group: Any, spec: ArraySpec) -> None:
        group.create_array(spec.name, shape=(0, *spec.tail), chunks=(spec.chunk_frames, *spec.tail),
                           dtype=spec.dtype, compressors=spec.compressor(), fill_value=0)

    def _check_existing(self, fps: float | None, num_points: int | None) -> None:
        attrs = self._root.attrs.asdict()
        if attrs.get("format") != DATASET_FORMAT:
            raise DatasetError(str(self.path), f"not a TypeTele dataset (format {attrs.get('format')!r})")
        if attrs.get("format_version") != DATASET_VERSION:
            raise DatasetError(str(self.path), f"dataset format version {attrs.get('format_version')!r}; "
                                               f"this writer knows {DATASET_VERSION}")
        if fps is not None and abs(float(attrs["fps"]) - fps) > 1e-9:
            raise DatasetError(str(self.path), f"recorded at {attrs['fps']} fps; cannot append at {fps} fps")
        if num_points is not None and int(attrs["num_points"]) != num_points:
            raise DatasetError(str(self.path), f"holds {attrs['num_points']} points per cloud, not {num_points}")

    def _recover(self) -> int:
        """Repair a store left by a killed writer; returns the number of uncommitted frames dropped."""
        _remove_partial_files(self.path)
        n_data = min(a.shape[0] for a in self._arrays.values())
        ends = self._ends[:]
        keep = valid_episode_ends(ends, n_data)
        if keep < len(ends):
            self._ends.resize((keep,))
        end = int(ends[keep - 1]) if keep else 0
        dropped = max(a.shape[0] for a in self._arrays.values()) - end
        for array in self._arrays.values():
            if array.shape[0] != end:
                array.resize((end, *array.shape[1:]))
        return dropped

    def _committed_end(self) -> int:
        n = self._ends.shape[0]
        return int(self._ends[n - 1]) if n else 0

    # ------------------------------------------------------------------ properties
    @property
    def num_episodes(self) -> int:
        """Committed episodes."""
        return int(self._ends.shape[0])

    @property
    def num_frames(self) -> int:
        """Committed frames."""
        return self._committed

    @property
    def in_episode(self) -> bool:
        return self._pending is not None

    @property
    def episode_frames(self) -> int:
        """Frames of the open episode so far (0 when none is open)."""
        return self._episode_frames

    @property
    def type_ids(self) -> tuple[str, ...]:
        """Type id of each code (code = index)."""
        return tuple(self._type_ids)

    # ------------------------------------------------------------------ episodes
    def start_episode(self) -> None:
        if self._pending is not None:
            raise DatasetError(str(self.path), "an episode is already open; end or discard it first")
        self._pending = {s.name: [] for s in self._specs}
        self._written = {s.name: self._committed for s in self._specs}
        self._episode_frames = 0

    def add_frame(self, frame: RecordFrame) -> None:
        """Append one frame to the open episode (RGB is on disk when this returns)."""
        if self._pending is None:
            raise DatasetError(str(self.path), "no open episode; call start_episode() first")
        if frame.point_cloud.shape != (self.num_points, 3):
            raise FrameError(f"point_cloud: this dataset holds ({self.num_points}, 3), got {frame.point_cloud.shape}")
        rows: dict[str, np.ndarray] = {
            "point_cloud": frame.point_cloud,
            "state": frame.state,
            "action": frame.action,
            "timestamp": np.asarray(frame.timestamp, dtype=np.float64),
            "type_code": np.array([self._code(t) for t in frame.types], dtype=np.int16),
        }
        if self.rgb_shape is not None:
            if frame.rgb is None or frame.rgb.shape[:2] != self.rgb_shape:
                got = None if frame.rgb is None else frame.rgb.shape
                raise FrameError(f"rgb: this dataset holds ({self.rgb_shape[0]}, {self.rgb_shape[1]}, 3), got {got}")
            rows["img"] = frame.rgb
        for name, row in rows.items():
            self._pending[name].append(row)
        self._episode_frames += 1
        self._flush(final=False)
        if self._checkpoint:
            self._checkpoint("frame_written")

    def end_episode(self) -> int | None:
        """Commit the open episode; returns its index, or ``None`` (nothing committed) when it has no frames."""
        if self._pending is None:
            raise DatasetError(str(self.path), "no open episode to end")
        if self._episode_frames == 0:
            self._pending = None
            return None
        self._flush(final=True)
        new_end = self._committed + self._episode_frames
        if any(a.shape[0] != new_end for a in self._arrays.values()):  # pragma: no cover - internal invariant
            raise DatasetError(str(self.path), "data arrays disagree in length; episode not committed")
        if self._checkpoint:
            self._checkpoint("data_written")
        self._ends.append(np.array([new_end], dtype=np.int64))  # the commit point
        self._committed = new_end
        self._pending = None
        self._episode_frames = 0
        return self.num_episodes - 1

    def discard_episode(self) -> int:
        """Drop the open episode (what was written past the committed end is truncated); returns its frames."""
        if self._pending is None:
            raise DatasetError(str(self.path), "no open episode to discard")
        frames = self._episode_frames
        for array in self._arrays.values():
            if array.shape[0] != self._committed:
                array.resize((self._committed, *array.shape[1:]))
        self._pending = None
        self._episode_frames = 0
        return frames

    def close(self) -> None:
        """Discard an open episode (it was never committed)."""
        if self._pending is not None:
            self.discard_episode()

    def __enter__(self) -> EpisodeWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ internals
    def _code(self, type_id: str | None) -> int:
        if type_id is None:
            return TYPE_NONE
        if not isinstance(type_id, str) or not type_id:
            raise FrameError(f"type id must be a non-empty string or None, got {type_id!r}")
        try:
            return self._type_ids.index(type_id)
        except ValueError:
            self._type_ids.append(type_id)
            self._root.attrs.update({"type_ids": list(self._type_ids)})  # before any frame that uses it
            return len(self._type_ids) - 1

    def _flush(self, *, final: bool) -> None:
        """Write pending rows: whole chunks only, or everything when ``final``."""
        assert self._pending is not None
        for spec in self._specs:
            rows = self._pending[spec.name]
            start = self._written[spec.name]
            count = len(rows) if final else (start + len(rows)) // spec.chunk_frames * spec.chunk_frames - start
            if count <= 0:
                continue
            array = self._arrays[spec.name]
            stop = start + count
            array.resize((stop, *spec.tail))
            array[start:stop] = np.stack(rows[:count]) if count > 1 else rows[0][None]
            del rows[:count]
            self._written[spec.name] = stop

