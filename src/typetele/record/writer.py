"""The crash-safe dataset writer: whole episodes appended to a zarr store, or none of them.

A new store is built beside its path and renamed into place once complete
(:func:`typetele.record.store.create_atomically`), so a killed creator leaves no
store or a whole one. Frames of the open episode are written past the committed
end of the ``data/`` arrays, a chunk at a time (RGB every frame, low-dimensional
arrays at the end); ``meta/episode_ends`` is extended only after all of them are
on disk, so it never references a half-written episode. Every file is replaced
atomically (zarr's local store writes a temporary file and renames it). Opening
a store checks it (:func:`typetele.record.store.open_store`) and repairs what a
killed writer left: a trailing ``episode_ends`` entry still 0 is dropped, data
past the last end is truncated, and leftover temporary files are removed.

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
    DATASET_VERSION,
    ArraySpec,
    array_specs,
    base_metadata,
    register_image_codecs,
    rgb_codec_name,
)
from typetele.record.store import StoreLayout, check_new_path, create_atomically, is_store, open_store

TYPE_NONE = -1
AS_STORED: Any = "as stored"  # ``rgb_shape`` default: an existing store's, (480, 640) for a new one
NEW_RGB_SHAPE = (480, 640)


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


def _size(shape: tuple[int, int] | None) -> str:
    return "no RGB images" if shape is None else f"{shape[0]}x{shape[1]} (HxW) RGB images"


def check_appendable(
    layout: StoreLayout,
    path: Path,
    *,
    fps: float | None = None,
    num_points: int | None = None,
    rgb_shape: tuple[int, int] | None = AS_STORED,
) -> None:
    """Refuse, before anything is recorded, to append frames another store's shapes or rate cannot hold.

    ``None`` (``AS_STORED`` for ``rgb_shape``) accepts what the store holds.

    Raises:
        DatasetError: naming the store's value and the requested one.
    """
    attrs = layout.attrs
    if attrs.get("format_version") != DATASET_VERSION:
        raise DatasetError(str(path), f"dataset format version {attrs.get('format_version')!r}; "
                                      f"this writer knows {DATASET_VERSION}")
    if fps is not None and abs(float(attrs["fps"]) - fps) > 1e-9:
        raise DatasetError(str(path), f"recorded at {attrs['fps']} fps; cannot append at {fps} fps")
    if num_points is not None and int(attrs["num_points"]) != num_points:
        raise DatasetError(str(path), f"holds {attrs['num_points']} points per cloud; cannot append clouds of "
                                      f"{num_points} points (record into a new store)")
    if rgb_shape is not AS_STORED:
        stored = None if attrs["rgb_shape"] is None else tuple(attrs["rgb_shape"][:2])
        wanted = None if rgb_shape is None else (int(rgb_shape[0]), int(rgb_shape[1]))
        if stored != wanted:
            raise DatasetError(str(path), f"holds {_size(stored)}; cannot append {_size(wanted)} "
                                          "(use the store's camera size, or record into a new store)")


def check_can_record(
    path: Path | str,
    *,
    fps: float | None = None,
    num_points: int | None = None,
    rgb_shape: tuple[int, int] | None = AS_STORED,
) -> None:
    """Check, without writing, that an :class:`EpisodeWriter` with these settings can open ``path``.

    Cheap: call it before a slow model load. A missing path, or an empty folder, is fine.

    Raises:
        DatasetError: the path holds something else, a damaged store, or a store of other shapes or rate.
    """
    path = Path(path)
    if is_store(path):
        check_appendable(open_store(path, "r"), path, fps=fps, num_points=num_points, rgb_shape=rgb_shape)
    else:
        check_new_path(path)


class EpisodeWriter:
    """Appends episodes of :class:`RecordFrame` to a store, creating or repairing it on open.

    Not thread-safe: one thread (the recorder's) calls it.

    Args:
        path: the store directory (created, atomically, when missing).
        fps: frame rate recorded in the metadata; ``None`` keeps an existing store's (15 for a new one).
        num_points: points per cloud; ``None``: as stored (4096 for a new one).
        rgb_shape: (H, W) of the RGB images, or ``None`` for no RGB; by default an existing store's
            ((480, 640) for a new one). An existing store of another size is refused.
        rgb_codec: ``"jpeg"`` (each frame a JPEG of ``jpeg_quality``) or ``"lossless"`` (Blosc/zstd);
            ignored for an existing store.
        state_fields: the 44 names of state and action values.
        metadata: extra root attributes for a new store (JSON values).
        checkpoint: called with ``"frame_written"`` and ``"data_written"`` (before the episode is
            committed); a hook for crash tests.

    Raises:
        DatasetError: the path holds something else or a damaged store (one line saying what), or a
            store whose rate or shapes differ from those asked for.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        fps: float | None = None,
        num_points: int | None = None,
        rgb_shape: tuple[int, int] | None = AS_STORED,
        rgb_codec: str = "jpeg",
        jpeg_quality: int = 90,
        state_fields: Sequence[str] = STATE_FIELDS,
        metadata: dict[str, Any] | None = None,
        checkpoint: Callable[[str], None] | None = None,
    ) -> None:
        self.path = Path(path)
        self._checkpoint = checkpoint
        register_image_codecs()
        if not is_store(self.path):
            check_new_path(self.path)
            if len(state_fields) != STATE_DIM:
                raise FrameError(f"state_fields: expected {STATE_DIM} names, got {len(state_fields)}")
            codec = rgb_codec_name(rgb_codec, jpeg_quality)
            shape = NEW_RGB_SHAPE if rgb_shape is AS_STORED else rgb_shape
            self._create(15.0 if fps is None else fps, N_POINTS if num_points is None else num_points, shape, codec,
                         tuple(state_fields), metadata)
        layout = open_store(self.path, "r+")
        check_appendable(layout, self.path, fps=fps, num_points=num_points, rgb_shape=rgb_shape)
        _remove_partial_files(self.path)
        self._root = layout.root
        attrs = layout.attrs
        self.fps = float(attrs["fps"])
        self.num_points = int(attrs["num_points"])
        self.rgb_shape = None if attrs["rgb_shape"] is None else tuple(attrs["rgb_shape"][:2])
        self._type_ids: list[str] = list(attrs["type_ids"])
        self._specs = array_specs(self.num_points, STATE_DIM, self.rgb_shape, attrs.get("rgb_codec", "blosc0"))
        self._arrays = {s.name: layout.arrays[s.name] for s in self._specs}
        self._ends = self._root["meta"]["episode_ends"]
        self.recovered_frames = self._recover(layout)
        self._committed = layout.committed_frames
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
    ) -> None:
        """Build the empty store beside :attr:`path` and rename it into place (a kill leaves none or all)."""
        if not fps > 0:
            raise DatasetError(str(self.path), f"fps must be > 0, got {fps!r}")
        if not num_points >= 1:
            raise DatasetError(str(self.path), f"num_points must be >= 1, got {num_points!r}")
        if rgb_shape is not None and not (len(rgb_shape) == 2 and all(int(v) >= 1 for v in rgb_shape)):
            raise DatasetError(str(self.path), f"rgb_shape must be (H, W) with H, W >= 1 px, got {rgb_shape!r}")
        attrs = base_metadata(fps=fps, state_fields=fields, num_points=num_points, rgb_shape=rgb_shape,
                              rgb_codec=rgb_codec, extra=metadata)

        def build(folder: Path) -> None:
            root = _open_group(folder, "w")
            data = root.require_group("data")
            for spec in array_specs(num_points, STATE_DIM, rgb_shape, rgb_codec):
                self._create_array(data, spec)
            ends = ArraySpec("episode_ends", (), "int64", 1024, "blosc0")
            root.require_group("meta").create_array(ends.name, shape=(0,), chunks=(ends.chunk_frames,),
                                                    dtype=ends.dtype, compressors=ends.compressor(), fill_value=0)
            root.attrs.put(attrs)  # one write, last: only a complete skeleton carries the format mark

        create_atomically(self.path, build)

    @staticmethod
    def _create_array(group: Any, spec: ArraySpec) -> None:
        group.create_array(spec.name, shape=(0, *spec.tail), chunks=(spec.chunk_frames, *spec.tail),
                           dtype=spec.dtype, compressors=spec.compressor(), fill_value=0)

    def _recover(self, layout: StoreLayout) -> int:
        """Repair what a killed writer left; returns the number of uncommitted frames dropped."""
        if layout.stored_ends != len(layout.ends):  # an end grown but never written: still the fill value 0
            self._ends.resize((len(layout.ends),))
        end = layout.committed_frames
        for array in self._arrays.values():
            if array.shape[0] != end:
                array.resize((end, *array.shape[1:]))
        return layout.uncommitted_frames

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

