"""The type library: built-in types, user types, look-up and model checks.

Built-in types live in ``typetele/library/types/*.json``, one file per type. A user
library directory (``TypeLibrary.load(user_dirs=...)`` or the ``TYPETELE_LIBRARY``
environment variable, ``os.pathsep``-separated) adds types or overrides built-in ones
with the same id; its files go through the same validation.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from typetele.errors import LibraryError, UnknownNameError
from typetele.library.schema import ManipulationType, parse_type

FloatArray = npt.NDArray[np.float64]
BUILTIN_DIR = Path(__file__).with_name("types")
ENV_LIBRARY = "TYPETELE_LIBRARY"
LIBRARY_VERSION = "1.0"


def load_type_file(path: Path) -> ManipulationType:
    """Parse one type file; any problem raises :class:`LibraryError` naming the file."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise LibraryError(str(path), "<file>", f"not valid JSON: {exc}") from exc
    except OSError as exc:
        raise LibraryError(str(path), "<file>", f"cannot be read: {exc}") from exc
    return parse_type(data, source=str(path))


def _type_files(directory: Path) -> list[Path]:
    if not directory.is_dir():
        raise LibraryError(str(directory), "<directory>", "not a directory of type files (*.json)")
    return sorted(directory.glob("*.json"))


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

        ``user_dirs`` defaults to the ``TYPETELE_LIBRARY`` environment variable.
        """
        if user_dirs is None:
            env = os.environ.get(ENV_LIBRARY, "")
            user_dirs = [p for p in env.split(os.pathsep) if p]
        files: list[Path] = _type_files(BUILTIN_DIR) if include_builtin else []
        for directory in user_dirs:
            files.extend(_type_files(Path(directory)))
        return cls(load_type_file(f) for f in files)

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
        from typetele.robots.hands import load_hand

        model = load_hand(hand)
        kind = self.get(type_id)
        posture = kind.posture(hand, role)
        check_posture_limits(kind, hand, model.joint_names, model.joint_limits)
        stretch = model.vector(dict(posture.stretch))
        contract = model.vector(dict(posture.contract))
        return PostureVectors(model.joint_names, stretch, contract)

    def validate_models(self, hands: Iterable[str] | None = None) -> list[str]:
        """Check every posture against its hand model (joint names, limits).

        Returns the hand names checked. Raises :class:`LibraryError` on the first problem.
        """
        from typetele.robots.hands import load_hand

        wanted = set(hands) if hands is not None else None
        checked: set[str] = set()
        for kind in self:
            for role in kind.roles.values():
                for hand in role.postures:
                    if wanted is not None and hand not in wanted:
                        continue
                    model = load_hand(hand)
                    check_posture_limits(kind, hand, model.joint_names, model.joint_limits)
                    checked.add(hand)
        return sorted(checked)


LIMIT_SLACK = 1e-6  # rad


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
