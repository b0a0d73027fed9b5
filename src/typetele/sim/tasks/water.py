"""Water as particles: small frictionless spheres that flow out of a tipped container and collect in another.

MuJoCo has no fluid; a few dozen free spheres, each with the mass of its share of
the water, behave enough like one for these tasks: they rest on a container's
floor, slide towards its lowest opening when it tips, pour out of a spout and stay
in a bowl. Their contacts are frictionless (``condim`` 1, and ``priority`` so that
the sphere's setting wins over the other geom's), so they slide rather than roll
and cost one constraint row each. Their contacts are stiff (a 4 ms time constant,
MuJoCo's default is 20 ms), so that a fast droplet stops within its radius instead of
sinking through a thin floor; a viscous drag (free-joint damping, time constant
``drag_s``) stands for the air's and brings spilled droplets to rest.
"""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]
WATER_RGBA = (0.25, 0.55, 0.95, 0.85)


class Water:
    """``count`` droplets named ``<prefix>0`` .. : spheres of ``radius`` m and ``mass`` kg each, drag ``drag_s`` s.

    Call :meth:`build` on the scene spec, :meth:`bind` once on the compiled model, then
    :meth:`place` at every reset.
    """

    def __init__(self, prefix: str, count: int, *, radius: float, mass: float, drag_s: float = 1.0) -> None:
        self.prefix, self.count, self.radius, self.mass, self.drag_s = prefix, count, radius, mass, drag_s
        self._qpos = np.zeros(0, dtype=int)
        self._dof = np.zeros(0, dtype=int)

    @property
    def names(self) -> list[str]:
        return [f"{self.prefix}{i}" for i in range(self.count)]

    def build(self, spec: mujoco.MjSpec, *, rgba: tuple[float, ...] = WATER_RGBA) -> None:
        for name in self.names:
            body = spec.worldbody.add_body(name=name)
            joint = body.add_freejoint(name=name)
            joint.damping = [self.mass / self.drag_s, 0.0, 0.0]  # N s/m: the speed decays by e in drag_s
            body.add_geom(name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[self.radius, 0, 0],
                          mass=self.mass, rgba=list(rgba), condim=1, priority=2, friction=[0.0, 0.0, 0.0],
                          solref=[0.004, 1.0])

    def bind(self, model: mujoco.MjModel) -> None:
        """Look up the droplets' state addresses in ``model``."""
        joints = [model.joint(n) for n in self.names]
        self._qpos = np.array([j.qposadr[0] for j in joints])
        self._dof = np.array([j.dofadr[0] for j in joints])

    def place(self, data: mujoco.MjData, points: FloatArray) -> None:
        """Put the droplets at ``points`` (count, 3) m, world frame, at rest."""
        points = np.asarray(points, dtype=np.float64).reshape(self.count, 3)
        for adr, dof, p in zip(self._qpos, self._dof, points, strict=True):
            data.qpos[adr : adr + 7] = [*p, 1.0, 0.0, 0.0, 0.0]
            data.qvel[dof : dof + 6] = 0.0

    def positions(self, data: mujoco.MjData) -> FloatArray:
        """(count, 3) m, world frame."""
        return np.stack([data.qpos[a : a + 3] for a in self._qpos])

    def speeds(self, data: mujoco.MjData) -> FloatArray:
        """(count,) m/s."""
        return np.array([np.linalg.norm(data.qvel[d : d + 3]) for d in self._dof])

    def count_in_cylinder(self, data: mujoco.MjData, centre: FloatArray, radius: float, bottom: float,
                          top: float) -> int:
        """How many droplets lie in the upright cylinder of ``radius`` m about ``centre`` (x, y), z in [bottom, top]."""
        p = self.positions(data)
        inside = (np.linalg.norm(p[:, :2] - np.asarray(centre)[:2], axis=1) <= radius) & (p[:, 2] >= bottom) & (
            p[:, 2] <= top)
        return int(np.count_nonzero(inside))


def floor_grid(count: int, radius: float, spacing: float) -> FloatArray:
    """``count`` points (x, y) on a square grid of ``spacing`` m within ``radius`` m of the origin, nearest first."""
    n = int(np.ceil(radius / spacing))
    grid = np.array([(i * spacing, j * spacing) for i in range(-n, n + 1) for j in range(-n, n + 1)])
    grid = grid[np.linalg.norm(grid, axis=1) <= radius]
    order = np.argsort(np.linalg.norm(grid, axis=1), kind="stable")
    if len(grid) < count:
        raise TypeteleError(f"only {len(grid)} grid points of {spacing} m fit within {radius} m, {count} asked")
    return grid[order[:count]]
