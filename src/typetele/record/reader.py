"""Reading a dataset store: metadata, episodes, frames. Read-only; sees committed episodes only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from typetele.record.errors import DatasetError
from typetele.record.frame import RecordFrame
from typetele.record.layout import register_image_codecs
from typetele.record.store import damage_named, open_store
from typetele.record.writer import TYPE_NONE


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
        array = self._reader._data(name)
        with damage_named(self._reader.path, f"data/{name}"):
            return array[self.start : self.stop]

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
        DatasetError: the path is not a TypeTele dataset, or a damaged one: one line naming the path and
            the problem (:func:`typetele.record.store.open_store`).
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        register_image_codecs()
        layout = open_store(self.path, "r")
        self._root = layout.root
        self._arrays = dict(layout.arrays)
        with damage_named(self.path, "group data/"):
            self._names = tuple(sorted(self._root["data"].array_keys()))
        self.metadata: dict[str, Any] = layout.attrs
        self.episode_ends = layout.ends
        self.uncommitted_frames = layout.uncommitted_frames

    def _data(self, name: str) -> Any:
        if name not in self._arrays:
            if name not in self.array_names:
                raise DatasetError(str(self.path), f"no array data/{name}; it has {', '.join(self.array_names)}")
            with damage_named(self.path, f"data/{name}"):
                self._arrays[name] = self._root["data"][name]
        return self._arrays[name]

    @property
    def array_names(self) -> tuple[str, ...]:
        return self._names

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
        return "img" in self._arrays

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
        with damage_named(self.path, f"frame {index} of episode {ep.index}"):
            return RecordFrame(
                point_cloud=self._data("point_cloud")[i],
                state=self._data("state")[i],
                action=self._data("action")[i],
                types=self.decode_types(self._data("type_code")[i]),
                timestamp=float(self._data("timestamp")[i]),
                rgb=self._data("img")[i] if self.has_rgb else None,
            )

    def disk_bytes(self) -> int:
        """Bytes of all files of the store."""
        return sum(p.stat().st_size for p in self.path.rglob("*") if p.is_file())

    def info(self) -> dict[str, Any]:
        """A JSON-able summary of the committed episodes: metadata, arrays (committed rows, dtypes), episodes.

        ``uncommitted_frames`` counts rows past the last committed episode (a killed or open one).

        Raises:
            DatasetError: a chunk it reads (timestamps) is damaged.
        """
        n = self.num_frames
        arrays = {name: {"shape": [n, *self._data(name).shape[1:]], "dtype": str(self._data(name).dtype)}
                  for name in self.array_names}
        episodes = [{"index": e.index, "frames": len(e), "duration_s": round(e.duration_s, 4)}
                    for e in self.episodes()]
        meta = {k: v for k, v in self.metadata.items() if k not in ("state_fields", "action_fields")}
        return {"path": str(self.path), "num_episodes": self.num_episodes, "num_frames": n,
                "uncommitted_frames": self.uncommitted_frames, "disk_mb": round(self.disk_bytes() / 1e6, 3),
                "metadata": meta, "state_fields": self.metadata.get("state_fields"), "arrays": arrays,
                "episodes": episodes}
