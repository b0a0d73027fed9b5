"""Pictures of recorded point clouds: world-frame points splatted through a virtual pinhole camera, coloured by height.

A :class:`CloudView` looks at the workspace from the front right and above, so the
cloud's depth shows (the recording camera's own viewpoint would make it look like
the RGB image). Each point is a small square coloured by its height, from dark blue
at the table to yellow higher up; where squares overlap, the nearest point shows.
Pure numpy, a few milliseconds for 4096 points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

UInt8Image = npt.NDArray[np.uint8]

#: height colour map stops (fraction of the height range -> RGB)
_STOPS = np.array([[0.0, 40, 30, 110], [0.25, 40, 90, 170], [0.5, 30, 160, 150], [0.75, 120, 200, 70],
                   [1.0, 250, 230, 40]], dtype=np.float64)
BACKGROUND = (18, 18, 24)


def _default_eye() -> np.ndarray:
    from typetele.sim import constants as C

    return np.array([1.25, -0.95, C.TABLE_Z + 0.85])


def _default_target() -> np.ndarray:
    from typetele.sim import constants as C

    return np.array([0.42, 0.0, C.TABLE_Z + 0.12])


def height_colours(z: npt.ArrayLike, z_range: tuple[float, float]) -> UInt8Image:
    """(M,) heights (m) -> (M, 3) uint8 colours over ``z_range``."""
    lo, hi = z_range
    f = np.clip((np.asarray(z, dtype=np.float64) - lo) / max(hi - lo, 1e-9), 0.0, 1.0)
    return np.stack([np.interp(f, _STOPS[:, 0], _STOPS[:, c]) for c in (1, 2, 3)], axis=1).astype(np.uint8)


@dataclass(frozen=True, kw_only=True)
class CloudView:
    """A virtual camera for pictures of clouds.

    Attributes:
        eye, target: camera position and the point it looks at, world frame, m.
        fov_deg: vertical field of view.
        point_px: edge of each drawn point, px.
        z_range: heights mapped onto the colour map, m (default: the table top to 0.45 m above).
    """

    eye: np.ndarray = field(default_factory=_default_eye)
    target: np.ndarray = field(default_factory=_default_target)
    fov_deg: float = 36.0
    point_px: int = 2
    z_range: tuple[float, float] | None = None

    def render(self, points: npt.ArrayLike, height: int, width: int) -> UInt8Image:
        """(N, 3) world points -> (height, width, 3) uint8 picture (non-finite points are skipped)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        p = p[np.isfinite(p).all(axis=1)]
        image = np.empty((height, width, 3), dtype=np.uint8)
        image[:] = BACKGROUND
        if len(p) == 0:
            return image
        forward = np.asarray(self.target, float) - np.asarray(self.eye, float)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        rel = p - np.asarray(self.eye, float)
        depth = rel @ forward
        keep = depth > 1e-3
        rel, depth, p = rel[keep], depth[keep], p[keep]
        focal = 0.5 * height / np.tan(np.radians(self.fov_deg) / 2)
        u = np.round(width / 2 + focal * (rel @ right) / depth).astype(np.int64)
        v = np.round(height / 2 + focal * (rel @ down) / depth).astype(np.int64)
        if self.z_range is None:
            from typetele.sim import constants as C

            z_range = (C.TABLE_Z, C.TABLE_Z + 0.45)
        else:
            z_range = self.z_range
        colours = height_colours(p[:, 2], z_range)
        offsets = [(du, dv) for du in range(self.point_px) for dv in range(self.point_px)]
        uu = np.concatenate([u + du for du, _ in offsets])
        vv = np.concatenate([v + dv for _, dv in offsets])
        dd = np.tile(depth, len(offsets))
        cc = np.tile(colours, (len(offsets), 1))
        inside = (uu >= 0) & (uu < width) & (vv >= 0) & (vv < height)
        pixel, dd, cc = (vv * width + uu)[inside], dd[inside], cc[inside]
        nearest = np.lexsort((dd, pixel))  # by pixel, nearest first within each
        pixel, cc = pixel[nearest], cc[nearest]
        first = np.concatenate([[True], pixel[1:] != pixel[:-1]])
        image.reshape(-1, 3)[pixel[first]] = cc[first]
        return image
