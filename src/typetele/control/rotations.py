"""Quaternion helpers; they live in :mod:`typetele.core.rotations` (re-exported here)."""

from __future__ import annotations

from typetele.core.rotations import (
    orientation_error,
    quat_conj,
    quat_from_matrix,
    quat_from_rotvec,
    quat_mul,
    quat_normalize,
    quat_slerp,
    quat_to_matrix,
    quat_to_rotvec,
    rotate,
)

__all__ = [
    "orientation_error",
    "quat_conj",
    "quat_from_matrix",
    "quat_from_rotvec",
    "quat_mul",
    "quat_normalize",
    "quat_slerp",
    "quat_to_matrix",
    "quat_to_rotvec",
    "rotate",
]
