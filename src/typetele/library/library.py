"""The type library: built-in types, user types, look-up and model checks.

Built-in types live in ``typetele/library/types/*.json``, one file per type. A user
library directory (``TypeLibrary.load(user_dirs=...)`` or the ``TYPETELE_LIBRARY``
environment variable, ``os.pathsep``-separated) adds types or overrides built-in ones
with the same id; its files go through the same validation.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from typetele.errors import LibraryError, TypeteleError, UnknownNameError
from typetele.library.bounded_json import FILE_FIELD, JSONInputError, load_bounded_json
from typetele.library.schema import SINGLE_HAND_ROLE, ManipulationType, parse_type

if TYPE_CHECKING:
    from typetele.robots.hands import HandModel

FloatArray = npt.NDArray[np.float64]
BUILTIN_DIR = Path(__file__).with_name("types")
ENV_LIBRARY = "TYPETELE_LIBRARY"
LIBRARY_VERSION = "1.0"


MAX_TYPE_FILE_BYTES = 1 << 20  # the largest built-in type file is about 6 kB
MAX_TYPE_FILE_NESTING = 32  # a type file nests 6 levels deep


def load_type_file(path: Path) -> ManipulationType:
    """Parse one type file; any problem raises :class:`LibraryError` naming the file, the field
    and what would be valid (non-UTF-8 bytes, deep nesting and non-finite numbers included)."""
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_TYPE_FILE_BYTES + 1)
    except OSError as exc:
        raise LibraryError(str(path), FILE_FIELD, f"cannot be read ({exc}); valid: a readable JSON file") from exc
    try:
        data = load_bounded_json(raw, max_bytes=MAX_TYPE_FILE_BYTES, max_depth=MAX_TYPE_FILE_NESTING)
    except JSONInputError as exc:
        raise LibraryError(str(path), exc.field, exc.problem) from None
    return parse_type(data, source=str(path))


def _type_files(directory: Path) -> list[Path]:
    if not directory.is_dir():
        raise LibraryError(str(directory), "<directory>", "not a directory; valid: a directory of type files (*.json)")
    return sorted(directory.glob("*.json"))


def _duplicate_id(kind: ManipulationType, path: Path, seen: dict[tuple[Path, str], Path]) -> LibraryError | None:
    """The error for a second file of one folder with an id already taken (else None; ``seen`` updated)."""
    key = (path.parent, kind.id)
    first = seen.setdefault(key, path)
    if first == path:
        return None
    return LibraryError(
        str(path), "id", f"{kind.id!r} is already the id of {first}; valid: an id no other file in its folder has"
    )


def load_type_directory(directory: Path) -> list[ManipulationType]:
    """Every type file of ``directory``; two files with one id are refused, naming both."""
    seen: dict[tuple[Path, str], Path] = {}
    kinds = []
    for path in _type_files(directory):
        kind = load_type_file(path)
        duplicate = _duplicate_id(kind, path, seen)
        if duplicate is not None:
            raise duplicate
        kinds.append(kind)
    return kinds


def user_library_dirs() -> list[Path]:
    """The folders named by the ``TYPETELE_LIBRARY`` environment variable."""
    return [Path(p) for p in os.environ.get(ENV_LIBRARY, "").split(os.pathsep) if p]


@dataclass(frozen=True)
class ValidationReport:
    """What :func:`validate_type_files` found.

    Attributes:
        valid: the types whose files passed every check.
        problems: one error per bad file (or folder), in file order.
        hands: hand models the valid types were checked on, sorted.
    """

    valid: tuple[ManipulationType, ...]
    problems: tuple[TypeteleError, ...]
    hands: tuple[str, ...]


def validate_type_files(paths: Sequence[Path]) -> ValidationReport:
    """Check each type file (or each file of a folder) on its own and against the others.

    A file passes when it parses, its postures fit their hand models and no earlier file of
    the same folder has its id. Every bad file is reported, not only the first.
    """
    problems: list[TypeteleError] = []
    files: list[Path] = []
    for path in paths:
        if path.is_dir():
            files.extend(_type_files(path))
        elif path.exists():
            files.append(path)
        else:
            missing = "does not exist; valid: a type file or a folder of them"
            problems.append(LibraryError(str(path), FILE_FIELD, missing))
    seen: dict[tuple[Path, str], Path] = {}
    valid: list[ManipulationType] = []
    hands: set[str] = set()
    for path in files:
        try:
            kind = load_type_file(path)
            duplicate = _duplicate_id(kind, path, seen)
            if duplicate is not None:
                raise duplicate
            hands.update(check_type_models(kind))
        except TypeteleError as exc:
            problems.append(exc)
            continue
        valid.append(kind)
    return ValidationReport(tuple(valid), tuple(problems), tuple(sorted(hands)))


@dataclass(frozen=True)
class PostureVectors:
    """Stretch and contract joint vectors of one hand in one type.

    Attributes:
        joint_names: (n_joints,) in the hand model's order.
        stretch: (n_joints,) rad.
        contract: (n_joints,) rad.
    """

    joint_names: tuple[str, ...]
    stretch: FloatArray
    contract: FloatArray


class TypeLibrary:
    """An ordered, validated collection of :class:`ManipulationType`."""

    def __init__(self, types: Iterable[ManipulationType], version: str = LIBRARY_VERSION) -> None:
        self._types: dict[str, ManipulationType] = {}
        for t in types:
            self._types[t.id] = t
        self.version = version

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, user_dirs: Sequence[Path | str] | None = None, *, include_builtin: bool = True) -> TypeLibrary:
        """Built-in types, then each user directory in turn (later ids override earlier ones).

        Within one directory an id must be unique: a second file with it is refused.

        ``user_dirs`` defaults to the ``TYPETELE_LIBRARY`` environment variable.
        """
        directories = [BUILTIN_DIR] if include_builtin else []
        directories += user_library_dirs() if user_dirs is None else [Path(d) for d in user_dirs]
        return cls(kind for directory in directories for kind in load_type_directory(directory))

    # ------------------------------------------------------------------ look-up
    def __len__(self) -> int:
        return len(self._types)

    def __iter__(self) -> Iterator[ManipulationType]:
        return iter(self._types.values())

    def __contains__(self, type_id: object) -> bool:
        return type_id in self._types

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(self._types)

    def get(self, type_id: str) -> ManipulationType:
        """The type with ``type_id``; an unknown id lists close matches and the valid ids."""
        try:
            return self._types[type_id]
        except KeyError:
            raise UnknownNameError("type id", type_id, self._types) from None

    def by_category(self, category: str) -> list[ManipulationType]:
        return [t for t in self if t.category == category]

    def with_type(self, new: ManipulationType) -> TypeLibrary:
        """A copy of this library with ``new`` added (or replacing the type of the same id)."""
        return TypeLibrary([*(t for t in self if t.id != new.id), new], version=self.version)

    # ------------------------------------------------------------------ postures
    def vectors(self, type_id: str, hand: str, role: str | None = None) -> PostureVectors:
        """Stretch and contract vectors of ``hand`` in ``type_id``, checked against the model."""
        kind = self.get(type_id)
        posture = kind.posture(hand, role)
        model = _hand_model(kind, hand)
        check_posture_limits(kind, hand, model.joint_names, model.joint_limits)
        stretch = model.vector(dict(posture.stretch))
        contract = model.vector(dict(posture.contract))
        return PostureVectors(model.joint_names, stretch, contract)

    def validate_models(self, hands: Iterable[str] | None = None) -> list[str]:
        """Check every posture against its hand model (joint names, limits).

        Returns the hand names checked. Raises :class:`LibraryError` on the first problem.
        """
        wanted = set(hands) if hands is not None else None
        checked: set[str] = set()
        for kind in self:
            checked.update(check_type_models(kind, wanted))
        return sorted(checked)


LIMIT_SLACK = 1e-6  # rad


def _hand_model(kind: ManipulationType, hand: str) -> HandModel:
    """The hand model ``hand`` that ``kind`` has postures for; a failure names the type file."""
    from typetele.robots.hands import load_hand

    try:
        return load_hand(hand)
    except TypeteleError as exc:
        role = next((r.name for r in kind.roles.values() if hand in r.postures), SINGLE_HAND_ROLE)
        raise LibraryError(kind.source, f"roles.{role}.postures.{hand}", f"hand model cannot be loaded: {exc}") from exc


def check_type_models(kind: ManipulationType, hands: Iterable[str] | None = None) -> list[str]:
    """Check the postures of ``kind`` on their hand models (only ``hands`` if given).

    Returns the hand names checked; raises :class:`LibraryError` naming the file on a problem.
    """
    wanted = set(hands) if hands is not None else None
    checked = sorted({h for role in kind.roles.values() for h in role.postures if wanted is None or h in wanted})
    for hand in checked:
        model = _hand_model(kind, hand)
        check_posture_limits(kind, hand, model.joint_names, model.joint_limits)
    return checked


def check_posture_limits(kind: ManipulationType, hand: str, joint_names: Sequence[str], limits: FloatArray) -> None:
    """Raise :class:`LibraryError` if a posture of ``kind`` for ``hand`` names an unknown
    joint, misses one, or leaves a joint's limits."""
    index = {name: i for i, name in enumerate(joint_names)}
    for role in kind.roles.values():
        if hand not in role.postures:
            continue
        posture = role.postures[hand]
        for which, joints in (("stretch", posture.stretch), ("contract", posture.contract)):
            path = f"roles.{role.name}.postures.{hand}.{which}"
            missing = [j for j in joint_names if j not in joints]
            if missing:
                raise LibraryError(kind.source, path, f"missing joints {missing}; {hand} has {list(joint_names)}")
            for joint, angle in joints.items():
                if joint not in index:
                    raise LibraryError(
                        kind.source, f"{path}.{joint}", f"{hand} has no such joint; valid: {', '.join(joint_names)}"
                    )
                low, high = limits[index[joint]]
                if not (low - LIMIT_SLACK <= angle <= high + LIMIT_SLACK):
                    raise LibraryError(
                        kind.source,
                        f"{path}.{joint}",
                        f"{angle:.4f} rad is outside the joint limit [{low:.4f}, {high:.4f}] rad",
                    )
