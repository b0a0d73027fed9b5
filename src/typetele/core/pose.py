"""A rigid transform that is always valid: finite position, finite unit quaternion (wxyz)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]
#: A quaternion shorter than this has no direction to normalise to (a zeroed or lost orientation).
MIN_QUAT_NORM = 1e-6


class PoseError(TypeteleError, ValueError):
    """Numbers that are not a rigid transform: a wrong shape, NaN/inf, or a (near-)zero quaternion."""


def pose_problem(pos: Any, quat: Any) -> str | None:
    """Why ``pos`` (3,) m and ``quat`` (4,) wxyz are not a pose, in words; ``None`` when they are one."""
    checked = _checked(pos, quat)
    return checked if isinstance(checked, str) else None


def _checked(pos: Any, quat: Any) -> tuple[FloatArray, FloatArray] | str:
    """(position (3,), unit quaternion (4,)) as new float64 arrays, or the problem in words."""
    try:
        p = np.array(pos, dtype=np.float64).reshape(3)
        q = np.array(quat, dtype=np.float64).reshape(4)
    except (TypeError, ValueError):
        return f"position must be 3 numbers (m) and quaternion 4 numbers (wxyz), got {pos!r} and {quat!r}"
    p_list, q_list = p.tolist(), q.tolist()  # scalar checks on Python floats are the fast way for 7 numbers
    if not all(map(math.isfinite, p_list)):
        return f"position {p_list} m is not finite (NaN/inf)"
    if not all(map(math.isfinite, q_list)):
        return f"quaternion {q_list} is not finite (NaN/inf)"
    norm = math.hypot(*q_list)  # no overflow for large finite components
    if not norm >= MIN_QUAT_NORM:
        return f"quaternion {q_list} is (near) zero, norm {norm:.3g} < {MIN_QUAT_NORM:g}: it has no orientation"
    q /= norm
    return p, q


@dataclass(frozen=True)
class Pose:
    """A rigid transform ``a_T_b``: position (3,) m and orientation (4,) wxyz of frame b in frame a.

    The quaternion is normalised on construction. Raises :class:`PoseError` for a wrong
    shape, a non-finite number or a (near-)zero quaternion, so NaN never travels in a pose.
    """

    pos: FloatArray
    quat: FloatArray

    def __post_init__(self) -> None:
        checked = _checked(self.pos, self.quat)
        if isinstance(checked, str):
            raise PoseError(f"invalid pose: {checked}")
        object.__setattr__(self, "pos", checked[0])
        object.__setattr__(self, "quat", checked[1])

    def compose(self, other: Pose) -> Pose:
        """``a_T_c = a_T_b * b_T_c`` with ``self = a_T_b`` and ``other = b_T_c``."""
        from typetele.core.rotations import quat_mul, rotate

        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused by Pose() below
            pos = self.pos + rotate(self.quat, other.pos)
        return Pose(pos, quat_mul(self.quat, other.quat))

    def inverse(self) -> Pose:
        """``b_T_a`` from ``self = a_T_b``."""
        from typetele.core.rotations import quat_conj, rotate

        inv = quat_conj(self.quat)
        return Pose(-rotate(inv, self.pos), inv)

    @classmethod
    def identity(cls) -> Pose:
        return cls(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
