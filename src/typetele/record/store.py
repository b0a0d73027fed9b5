"""A dataset store on disk: atomic creation, and opening that names what is damaged.

A new store is built in a hidden sibling folder ``.<name>.<pid>.<hex>.building``
(same filesystem) and renamed into place once its skeleton (arrays, attributes,
``meta/episode_ends``) is complete, so a killed creator leaves either no store
or a whole one; the next creator removes builds whose process is gone.

Opening checks what a reader relies on before zarr touches it: the metadata
files parse as JSON, the root attributes have the fields and types the layout
promises, every array exists with its trailing shape and dtype, and
``meta/episode_ends`` is readable, increasing and within the data. The only
irregularities accepted are those a killed writer leaves (data past the last
end; trailing ``episode_ends`` entries still at the fill value 0); anything
else raises one :class:`DatasetError` line.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from glob import escape
from pathlib import Path
from typing import Any

import numpy as np

from typetele.errors import TypeteleError
from typetele.record.errors import DatasetError
from typetele.record.frame import STATE_DIM
from typetele.record.layout import DATASET_FORMAT, ArraySpec, array_specs

BUILD_SUFFIX = ".building"
ENDS = "episode_ends"
_BUILD_NAME = re.compile(r"(\d+)\.[0-9a-f]{8}")  # <pid>.<8 hex> between ".<name>." and BUILD_SUFFIX


def is_store(path: Path) -> bool:
    """A zarr group (format 2 or 3) is at ``path``."""
    return (path / ".zgroup").is_file() or (path / "zarr.json").is_file()


@contextmanager
def damage_named(path: Path, what: str) -> Iterator[None]:
    """Turn any failure while reading ``what`` into one :class:`DatasetError` line."""
    try:
        yield
    except TypeteleError:
        raise
    except Exception as exc:
        detail = str(exc).splitlines()[0][:200] if str(exc) else ""
        raise DatasetError(str(path), f"{what} is unreadable ({type(exc).__name__}{': ' if detail else ''}"
                                      f"{detail}); the store is damaged") from exc


# ---------------------------------------------------------------------------------------------- creation
def check_new_path(path: Path) -> None:
    """``path`` can receive a new store: missing, or an empty folder."""
    if path.is_symlink() and not path.exists():
        raise DatasetError(str(path), "is a broken symbolic link; pick a new path")
    if path.exists() and not path.is_dir():
        raise DatasetError(str(path), "is a file, not a dataset store (a folder); pick a new path")
    if path.is_dir() and any(path.iterdir()):
        raise DatasetError(str(path), "exists and is not a TypeTele dataset (no .zgroup); pick a new path")


def _build_owner(build: Path, path: Path) -> int | None:
    """The process id in a build folder's name, or ``None`` when it is not one of ``path``'s builds."""
    match = _BUILD_NAME.fullmatch(build.name[len(path.name) + 2 : -len(BUILD_SUFFIX)])
    return int(match.group(1)) if match else None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def abandoned_builds(path: Path) -> list[Path]:
    """Build folders of ``path`` whose creating process is gone (a creator killed before its rename)."""
    builds = path.parent.glob(f".{escape(path.name)}.*{BUILD_SUFFIX}") if path.parent.is_dir() else []
    return sorted(b for b in builds if (pid := _build_owner(b, path)) is not None and
                  (pid != os.getpid() and not _alive(pid)))


def remove_abandoned_builds(path: Path) -> int:
    """Delete :func:`abandoned_builds` of ``path``; returns how many."""
    builds = abandoned_builds(path)
    for build in builds:
        shutil.rmtree(build, ignore_errors=True)
    return len(builds)


def create_atomically(path: Path, build: Callable[[Path], None]) -> None:
    """Run ``build(folder)`` on a hidden sibling folder, then rename it to ``path`` in one step.

    Raises:
        DatasetError: ``path`` appeared meanwhile or the rename failed (the build is removed).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_abandoned_builds(path)
    folder = path.parent / f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}{BUILD_SUFFIX}"  # see _BUILD_NAME
    try:
        build(folder)
        os.rename(folder, path)  # atomic on one filesystem; replaces an empty folder
    except OSError as exc:
        shutil.rmtree(folder, ignore_errors=True)
        raise DatasetError(str(path), f"cannot create the store ({exc.strerror or exc})") from exc
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


# ---------------------------------------------------------------------------------------------- checks
def _json_file(path: Path, rel: str, *, required: bool = True) -> Any:
    file = path / rel
    if not file.is_file():
        if required:
            raise DatasetError(str(path), f"{rel} is missing; the store is damaged")
        return None
    try:
        return json.loads(file.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise DatasetError(str(path), f"{rel} is not valid JSON ({str(exc).splitlines()[0][:120]}); "
                                      "the store is damaged") from None


def _check_v2_metadata(path: Path, arrays: list[str]) -> None:
    """Every format-2 metadata file a reader opens parses as JSON."""
    for rel in (".zgroup", "data/.zgroup", "meta/.zgroup"):
        if not isinstance(_json_file(path, rel), dict):
            raise DatasetError(str(path), f"{rel} is not a JSON object; the store is damaged")
    for rel in (".zattrs", "data/.zattrs", "meta/.zattrs"):
        _json_file(path, rel, required=False)
    for name in arrays:
        if not (path / name).is_dir():
            raise DatasetError(str(path), f"missing array {name}; the store is damaged")
        if not isinstance(_json_file(path, f"{name}/.zarray"), dict):
            raise DatasetError(str(path), f"{name}/.zarray is not a JSON object; the store is damaged")
        _json_file(path, f"{name}/.zattrs", required=False)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_attributes(path: Path, attrs: dict[str, Any]) -> tuple[int, tuple[int, int] | None, str]:
    """(num_points, rgb (H, W) or None, rgb codec) from the root attributes; raises naming a bad field."""
    if attrs.get("format") != DATASET_FORMAT:
        raise DatasetError(str(path), f"not a TypeTele dataset (format {attrs.get('format')!r})")
    fps, points, rgb, types = (attrs.get(k) for k in ("fps", "num_points", "rgb_shape", "type_ids"))
    if not (_number(fps) and fps > 0):
        raise DatasetError(str(path), f"attribute fps is {fps!r}; expected a number > 0; the store is damaged")
    if not (isinstance(points, int) and not isinstance(points, bool) and points >= 1):
        raise DatasetError(str(path), f"attribute num_points is {points!r}; expected an integer >= 1; "
                                      "the store is damaged")
    if rgb is not None and not (isinstance(rgb, list) and len(rgb) == 3 and rgb[2] == 3
                                and all(isinstance(v, int) and v >= 1 for v in rgb)):
        raise DatasetError(str(path), f"attribute rgb_shape is {rgb!r}; expected null or [H, W, 3]; "
                                      "the store is damaged")
    if not (isinstance(types, list) and all(isinstance(t, str) for t in types)):
        raise DatasetError(str(path), f"attribute type_ids is {types!r}; expected a list of names; "
                                      "the store is damaged")
    codec = attrs.get("rgb_codec", "blosc0")
    return points, None if rgb is None else (rgb[0], rgb[1]), str(codec)


def _check_array(path: Path, group: Any, spec: ArraySpec) -> Any:
    """The array ``data/<spec.name>``, after checking its trailing shape and dtype."""
    name = f"data/{spec.name}"
    with damage_named(path, name):
        array = group.get(spec.name)
    if array is None or not hasattr(array, "shape"):
        raise DatasetError(str(path), f"missing array {name}; the store is damaged")
    if tuple(array.shape[1:]) != spec.tail or str(array.dtype) != spec.dtype:
        raise DatasetError(str(path), f"{name} is {tuple(array.shape)} {array.dtype}; the layout holds "
                                      f"(T, {', '.join(map(str, spec.tail))}) {spec.dtype}; the store is damaged"
                           .replace("(T, )", "(T,)"))
    return array


def committed_ends(path: Path, ends: np.ndarray, lengths: dict[str, int]) -> np.ndarray:
    """The committed entries of ``episode_ends``: without the trailing 0s a killed commit leaves.

    Raises:
        DatasetError: the rest is not strictly increasing from > 0, or ends past an array's data.
    """
    ends = np.asarray(ends, dtype=np.int64)
    count = len(ends)
    while count and ends[count - 1] == 0:
        count -= 1
    ends = ends[:count]
    steps = np.diff(np.concatenate([[0], ends]))
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise DatasetError(str(path), f"meta/{ENDS} is not increasing at entry {k} ({ends[max(k - 1, 0)]} then "
                                      f"{ends[k]}); the store is damaged")
    end = int(ends[-1]) if count else 0
    short = {name: n for name, n in lengths.items() if n < end}
    if short:
        name, n = min(short.items(), key=lambda item: item[1])
        raise DatasetError(str(path), f"data/{name} holds {n} frames but meta/{ENDS} commits {end}; "
                                      "the store is damaged")
    return ends


@dataclass(frozen=True)
class StoreLayout:
    """An opened, checked store.

    Attributes:
        root: the zarr group.
        attrs: the root attributes.
        arrays: the ``data/`` arrays of the layout, by name.
        lengths: rows of each of them (committed and not).
        ends: the committed ``episode_ends`` (int64).
        stored_ends: entries of ``meta/episode_ends`` on disk, committed or not.
    """

    root: Any
    attrs: dict[str, Any]
    arrays: dict[str, Any]
    lengths: dict[str, int]
    ends: np.ndarray
    stored_ends: int

    @property
    def committed_frames(self) -> int:
        return int(self.ends[-1]) if len(self.ends) else 0

    @property
    def uncommitted_frames(self) -> int:
        """Rows past the committed end (a killed or open episode); 0 when all arrays end there."""
        return max(self.lengths.values(), default=0) - self.committed_frames


def open_store(path: Path, mode: str = "r") -> StoreLayout:
    """Open and check the store at ``path`` (``mode`` ``"r"`` or ``"r+"``).

    Raises:
        DatasetError: one line naming the path and what is missing or damaged.
    """
    import zarr

    if not path.exists():
        raise DatasetError(str(path), "no zarr group here (no such folder; expected a dataset written by typetele)")
    if not path.is_dir():
        raise DatasetError(str(path), "no zarr group here (a file, not a folder; expected a dataset written by "
                                      "typetele)")
    if not is_store(path):
        raise DatasetError(str(path), "no zarr group here (expected a dataset written by typetele)")
    if (path / ".zgroup").is_file():  # what typetele writes: check the JSON before zarr parses it
        attrs = _json_file(path, ".zattrs", required=False)
        if not isinstance(attrs, dict):
            raise DatasetError(str(path), "no .zattrs metadata; not a TypeTele dataset")
        points, rgb, codec = _check_attributes(path, attrs)
        names = [f"data/{s.name}" for s in array_specs(points, STATE_DIM, rgb, codec)] + [f"meta/{ENDS}"]
        _check_v2_metadata(path, names)
    with damage_named(path, "the zarr group"):
        root = zarr.open_group(store=str(path), mode=mode, zarr_format=2 if mode != "r" else None)
        attrs = root.attrs.asdict()
    points, rgb, codec = _check_attributes(path, attrs)
    specs = array_specs(points, STATE_DIM, rgb, codec)
    for group in ("data", "meta"):
        with damage_named(path, f"group {group}/"):
            present = group in root and hasattr(root[group], "array_keys")
        if not present:
            raise DatasetError(str(path), f"missing group {group}/; the store is damaged")
    data = root["data"]
    arrays = {spec.name: _check_array(path, data, spec) for spec in specs}
    lengths = {name: int(array.shape[0]) for name, array in arrays.items()}
    if rgb is None and "img" in data:
        raise DatasetError(str(path), "holds data/img but its rgb_shape attribute is null; the store is damaged")
    with damage_named(path, f"meta/{ENDS}"):
        ends_array = root["meta"].get(ENDS)
        if ends_array is not None and (len(ends_array.shape) != 1 or ends_array.dtype.kind not in "iu"):
            raise DatasetError(str(path), f"meta/{ENDS} is {tuple(ends_array.shape)} {ends_array.dtype}; "
                                          "expected (E,) int64; the store is damaged")
        stored = np.asarray(ends_array[:]) if ends_array is not None else None
    if stored is None:
        raise DatasetError(str(path), f"missing array meta/{ENDS}; the store is damaged")
    ends = committed_ends(path, stored, lengths)
    return StoreLayout(root=root, attrs=attrs, arrays=arrays, lengths=lengths, ends=ends, stored_ends=len(stored))

