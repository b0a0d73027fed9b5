"""Point clouds as iDP3 takes them: world frame, cropped to the workspace, voxel then random sampled.

All functions take and return ``(M, 3)`` arrays in metres and are vectorised
(one sort for the voxel grid, no per-point Python loops).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.record.errors import FrameError
from typetele.record.frame import N_POINTS

F32Array = npt.NDArray[np.float32]


#: The default workspace, relative to the table top's height (m): in front of the arm bases, within the
#: arms' reach across the table, from 1 cm above the top (the table and flat things lying on it, such as
#: a basket's floor, are left out) to 45 cm above it (a lifted object, the hands above the objects).
WORKSPACE_X = (0.12, 0.95)
WORKSPACE_Y = (-0.60, 0.60)
WORKSPACE_Z_ABOVE_TABLE = (0.01, 0.45)


def _default_lo() -> np.ndarray:
    from typetele.sim import constants as C

    return np.array([WORKSPACE_X[0], WORKSPACE_Y[0], C.TABLE_Z + WORKSPACE_Z_ABOVE_TABLE[0]])


def _default_hi() -> np.ndarray:
    from typetele.sim import constants as C

    return np.array([WORKSPACE_X[1], WORKSPACE_Y[1], C.TABLE_Z + WORKSPACE_Z_ABOVE_TABLE[1]])


@dataclass(frozen=True, kw_only=True)
class CropBox:
    """An axis-aligned box in the world frame, ``lo`` and ``hi`` (3,) m.

    The default is the workspace above the table (:data:`WORKSPACE_X` ...), as iDP3 crops its
    clouds to the robot's workspace: without the table top, the objects on it get a fair share
    of the sampled points (at the start of pick_place the tennis ball gets over 100 of 4096,
    against 11 when the table is kept).
    """

    lo: np.ndarray = field(default_factory=_default_lo)
    hi: np.ndarray = field(default_factory=_default_hi)

    def __post_init__(self) -> None:
        lo = np.asarray(self.lo, dtype=np.float64).reshape(-1)
        hi = np.asarray(self.hi, dtype=np.float64).reshape(-1)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
            raise FrameError(f"crop box: lo and hi must be 3 finite numbers (m), got {lo!r}, {hi!r}")
        if np.any(hi <= lo):
            raise FrameError(f"crop box: every hi must exceed its lo, got lo={lo.tolist()} hi={hi.tolist()}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    def crop(self, points: npt.ArrayLike) -> F32Array:
        """The points of (M, 3) inside the box (bounds included); NaN rows fall outside."""
        p = _as_points(points, drop_nonfinite=False)
        lo, hi = self.lo.astype(np.float32), self.hi.astype(np.float32)
        inside = (p[:, 0] >= lo[0]) & (p[:, 0] <= hi[0]) & (p[:, 1] >= lo[1]) & (p[:, 1] <= hi[1])
        inside &= (p[:, 2] >= lo[2]) & (p[:, 2] <= hi[2])
        return p[inside]


def _as_points(points: npt.ArrayLike, *, drop_nonfinite: bool = True) -> F32Array:
    p = np.asarray(points, dtype=np.float32)
    if p.ndim != 2 or p.shape[1] != 3:
        raise FrameError(f"points: expected an (M, 3) array in metres, got shape {p.shape}")
    if drop_nonfinite:
        finite = np.isfinite(p).all(axis=1)
        if not finite.all():
            p = p[finite]
    return p


def voxel_downsample(points: npt.ArrayLike, voxel_size: float) -> F32Array:
    """One point per occupied voxel of edge ``voxel_size`` m: the centroid of its points, (K, 3) float32.

    Voxels are ordered by their grid index, so the result does not depend on the
    input's point order.
    """
    if not voxel_size > 0:
        raise FrameError(f"voxel_size must be > 0 m, got {voxel_size!r}")
    p = _as_points(points)
    if len(p) == 0:
        return p
    cells = np.floor(p * np.float32(1.0 / voxel_size)).astype(np.int64)  # grid anchored at the world origin
    cells -= cells.min(axis=0)
    dims = cells.max(axis=0) + 1
    keys = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    first = np.flatnonzero(np.concatenate([[True], sorted_keys[1:] != sorted_keys[:-1]]))
    counts = np.diff(np.append(first, len(keys)))
    sums = np.add.reduceat(p[order].astype(np.float64), first, axis=0)
    return (sums / counts[:, None]).astype(np.float32)


def sample_points(points: npt.ArrayLike, n: int, rng: np.random.Generator) -> F32Array:
    """Exactly ``n`` points, (n, 3) float32: a uniform random subset without replacement.

    With fewer than ``n`` points, all are kept and the rest are padded with randomly
    repeated points; an empty cloud gives ``n`` points at the origin.
    """
    if n < 1:
        raise FrameError(f"number of points must be >= 1, got {n}")
    p = _as_points(points)
    m = len(p)
    if m == 0:
        return np.zeros((n, 3), dtype=np.float32)
    if m >= n:  # sorted indices keep the voxel order, which compresses better and changes no set
        return p[np.sort(rng.choice(m, size=n, replace=False))]
    return np.concatenate([p, p[np.sort(rng.integers(0, m, size=n - m))]])


@dataclass(kw_only=True)
class PointCloudSampler:
    """Crop to ``crop``, voxel down-sample, then sample exactly ``num_points`` with a seeded generator.

    The generator is created once from ``seed``: the same inputs in the same order
    give the same clouds.
    """

    crop: CropBox = field(default_factory=CropBox)
    voxel_size: float = 0.005
    num_points: int = N_POINTS
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.voxel_size > 0:
            raise FrameError(f"voxel_size must be > 0 m, got {self.voxel_size!r}")
        if self.num_points < 1:
            raise FrameError(f"num_points must be >= 1, got {self.num_points}")
        self._rng = np.random.default_rng(self.seed)

    def __call__(self, points: npt.ArrayLike) -> F32Array:
        """(M, 3) world-frame points in metres to (num_points, 3) float32."""
        return sample_points(voxel_downsample(self.crop.crop(points), self.voxel_size), self.num_points, self._rng)
