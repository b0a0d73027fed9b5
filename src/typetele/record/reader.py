"""Reading a dataset store: metadata, episodes, frames. Read-only; sees committed episodes only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from typetele.record.errors import DatasetError
from typetele.record.frame import RecordFrame
from typetele.record.layout import DATASET_FORMAT, register_image_codecs
from typetele.record.writer import TYPE_NONE, valid_episode_ends

_REQUIRED = ("point_cloud", "state", "action", "timestamp", "type_code")


@dataclass(frozen=True)
class Episode:
    """The frames ``[start, stop)`` of one episode; arrays are read on access.

    Attributes:
        index: episode number.
        start, stop: frame range in the ``data/`` arrays.
    """

    index: int
    start: int
    stop: int
    _reader: DatasetReader

    def __len__(self) -> int:
        return self.stop - self.start

    def array(self, name: str) -> np.ndarray:
        """The episode's rows of ``data/<name>`` (e.g. ``"state"``: (T, 44) float32)."""
        return self._reader._data(name)[self.start : self.stop]

    @property
    def duration_s(self) -> float:
        t = self.array("timestamp")
        return float(t[-1] - t[0]) if len(t) > 1 else 0.0

    def types(self) -> list[tuple[str | None, str | None]]:
        """(left, right) type id of each frame."""
        return [self._reader.decode_types(row) for row in self.array("type_code")]


class DatasetReader:
    """A dataset store opened for reading.

    Raises:
        DatasetError: the path is not a TypeTele dataset, naming the path and the problem.
    """

    def __init__(self, path: Path | str) -> None:
        import zarr

        self.path = Path(path)
        register_image_codecs()
        if not (self.path / ".zgroup").exists() and not (self.path / "zarr.json").exists():
            raise DatasetError(str(self.path), "no zarr group here (expected a dataset written by typetele)")
        self._root = zarr.open_group(store=str(self.path), mode="r")
        self.metadata: dict[str, Any] = self._root.attrs.asdict()
        if self.metadata.get("format") != DATASET_FORMAT:
            raise DatasetError(str(self.path), f"not a TypeTele dataset (format {self.metadata.get('format')!r})")
        for name in _REQUIRED:
            if name not in self._root["data"]:
                raise DatasetError(str(self.path), f"missing array data/{name}")
        n_data = min(self._data(n).shape[0] for n in self.array_names)
        ends = np.asarray(self._root["meta"]["episode_ends"][:], dtype=np.int64)
        self.episode_ends = ends[: valid_episode_ends(ends, n_data)]

    def _data(self, name: str) -> Any:
        try:
            return self._root["data"][name]
        except KeyError:
            raise DatasetError(str(self.path), f"no array data/{name}; it has {', '.join(self.array_names)}") from None

    @property
    def array_names(self) -> tuple[str, ...]:
        return tuple(sorted(self._root["data"].array_keys()))

    @property
    def fps(self) -> float:
        return float(self.metadata["fps"])

    @property
    def type_ids(self) -> tuple[str, ...]:
        return tuple(self.metadata.get("type_ids", ()))

    @property
    def num_episodes(self) -> int:
        return len(self.episode_ends)

    @property
    def num_frames(self) -> int:
        return int(self.episode_ends[-1]) if len(self.episode_ends) else 0

    @property
    def has_rgb(self) -> bool:
        return "img" in self.array_names

    def decode_types(self, codes: np.ndarray) -> tuple[str | None, str | None]:
        """(left, right) type ids of a (2,) code row."""
        names = self.type_ids
        left, right = (None if int(c) == TYPE_NONE else names[int(c)] for c in codes)
        return left, right

    def episode(self, index: int) -> Episode:
        if not -self.num_episodes <= index < self.num_episodes:
            raise DatasetError(str(self.path), f"episode {index} out of range; it has {self.num_episodes} "
                                               f"(0..{self.num_episodes - 1})")
        index %= self.num_episodes
        start = int(self.episode_ends[index - 1]) if index else 0
        return Episode(index, start, int(self.episode_ends[index]), self)

    def episodes(self) -> list[Episode]:
        return [self.episode(i) for i in range(self.num_episodes)]

    def frame(self, episode: int, index: int) -> RecordFrame:
        """Frame ``index`` of ``episode`` as a :class:`RecordFrame`."""
        ep = self.episode(episode)
        if not 0 <= index < len(ep):
            raise DatasetError(str(self.path), f"frame {index} out of range; episode {episode} has {len(ep)}")
        i = ep.start + index
        rgb = self._data("img")[i] if self.has_rgb else None
        return RecordFrame(
            point_cloud=self._data("point_cloud")[i],
            state=self._data("state")[i],
            action=self._data("action")[i],
            types=self.decode_types(self._data("type_code")[i]),
            timestamp=float(self._data("timestamp")[i]),
            rgb=rgb,
        )

    def disk_bytes(self) -> int:
        """Bytes of all files of the store."""
        return sum(p.stat().st_size for p in self.path.rglob("*") if p.is_file())

    def info(self) -> dict[str, Any]:
        """A JSON-able summary: metadata, arrays with shapes and dtypes, episodes with lengths and durations."""
        arrays = {n: {"shape": list(self._data(n).shape), "dtype": str(self._data(n).dtype)} for n in self.array_names}
        episodes = [{"index": e.index, "frames": len(e), "duration_s": round(e.duration_s, 4)} for e in self.episodes()]
        meta = {k: v for k, v in self.metadata.items() if k not in ("state_fields", "action_fields")}
        return {"path": str(self.path), "num_episodes": self.num_episodes, "num_frames": self.num_frames,
                "disk_mb": round(self.disk_bytes() / 1e6, 3), "metadata": meta,
                "state_fields": self.metadata.get("state_fields"), "arrays": arrays, "episodes": episodes}
