"""How the policy sees the wrists' orientations: the recorded rotation vectors, or a continuous 6-D form.

The recording layout (:mod:`typetele.record.frame`) stores each wrist's orientation as a
rotation vector, which jumps where the angle crosses pi: the same orientation is +pi·u on one
frame and -pi·u on the next. A wrist that works near a half turn from its start (the large
box's left hand spends half of its frames within 0.5 rad of the wrap) then gives the network
targets that flip sign, and their average is a wrong orientation. The ``6d`` form (Zhou et
al., "On the Continuity of Rotation Representations", CVPR 2019; the ``rotation_6d`` of
Diffusion Policy) replaces each rotation vector by the first two columns of its rotation
matrix, continuous everywhere; a prediction is turned back by Gram-Schmidt.

Layout of a ``6d`` vector (50,): left position (3), left R[:, 0] and R[:, 1] (6), right
position (3), right columns (6), then the 32 hand joints unchanged.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from typetele.policy.errors import PolicyError

F32Array = npt.NDArray[np.float32]
ROTATIONS = ("rotvec", "6d")
#: where the two rotation vectors sit in the recorded (44,) layout
ROTVEC_SLICES = (slice(3, 6), slice(9, 12))
#: where the two wrists' matrix columns sit in the (50,) 6-D layout: each rotation vector's 3 become 6
COLUMN_SLICES = tuple(slice(part.start + 3 * k, part.stop + 3 * (k + 1)) for k, part in enumerate(ROTVEC_SLICES))
RECORDED_DIM = 44
SIX_D_DIM = RECORDED_DIM + 2 * 3
#: columns shorter than this (or parallel within it) name no rotation, so decoding gives NaN
DEGENERATE = 1e-6


def policy_dim(rotation: str) -> int:
    """Size of the state and action the network sees under ``rotation``."""
    _check(rotation)
    return RECORDED_DIM if rotation == "rotvec" else SIX_D_DIM


def encode(recorded: npt.ArrayLike, rotation: str) -> F32Array:
    """(..., 44) recorded values -> (..., policy_dim) the network sees."""
    x = np.asarray(recorded, dtype=np.float64)
    _check(rotation, x.shape[-1], RECORDED_DIM)
    if rotation == "rotvec":
        return x.astype(np.float32)
    return _converted(x, ROTVEC_SLICES, _columns)


def decode(features: npt.ArrayLike, rotation: str) -> F32Array:
    """(..., policy_dim) network values -> (..., 44) recorded layout; NaN where the columns name no rotation."""
    y = np.asarray(features, dtype=np.float64)
    _check(rotation, y.shape[-1], policy_dim(rotation))
    if rotation == "rotvec":
        return y.astype(np.float32)
    return _converted(y, COLUMN_SLICES, _rotvec)


def _converted(x: np.ndarray, wrists: tuple[slice, ...], convert) -> F32Array:  # type: ignore[no-untyped-def]
    """``x`` with each wrist slice replaced by ``convert`` of it, the values between them unchanged."""
    parts, start = [], 0
    for part in wrists:
        parts += [x[..., start:part.start], convert(x[..., part])]
        start = part.stop
    parts.append(x[..., start:])
    return np.concatenate(parts, axis=-1).astype(np.float32)


def _check(rotation: str, got: int | None = None, expected: int | None = None) -> None:
    if rotation not in ROTATIONS:
        raise PolicyError(f"wrist rotation {rotation!r} is not one of {', '.join(ROTATIONS)}")
    if got is not None and got != expected:
        raise PolicyError(f"expected {expected} values per frame for the {rotation!r} wrist rotation, got {got}")


def _columns(rotvec: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 6) the first two columns of their matrices."""
    from scipy.spatial.transform import Rotation

    flat = rotvec.reshape(-1, 3)
    matrices = Rotation.from_rotvec(flat).as_matrix()
    return np.concatenate([matrices[:, :, 0], matrices[:, :, 1]], axis=-1).reshape(*rotvec.shape[:-1], 6)


def _rotvec(columns: np.ndarray) -> np.ndarray:
    """(..., 6) two (not necessarily orthonormal) columns -> (..., 3) rotation vectors by Gram-Schmidt."""
    from scipy.spatial.transform import Rotation

    flat = columns.reshape(-1, 6)
    a, b = flat[:, :3], flat[:, 3:]
    a_norm = np.linalg.norm(a, axis=1, keepdims=True)
    x = a / np.maximum(a_norm, DEGENERATE)
    b = b - np.sum(x * b, axis=1, keepdims=True) * x
    b_norm = np.linalg.norm(b, axis=1, keepdims=True)
    y = b / np.maximum(b_norm, DEGENERATE)
    z = np.cross(x, y)
    bad = (a_norm[:, 0] < DEGENERATE) | (b_norm[:, 0] < DEGENERATE) | ~np.isfinite(flat).all(axis=1)
    out = np.full((len(flat), 3), np.nan)
    good = ~bad
    if good.any():
        matrices = np.stack([x[good], y[good], z[good]], axis=-1)
        out[good] = Rotation.from_matrix(matrices).as_rotvec()
    return out.reshape(*columns.shape[:-1], 3)
