"""A picture of the simulated scene close up on one hand: what a failure looked like."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from typetele.experiment.observer import View
from typetele.teleop.rig import SimRig

UInt8Image = npt.NDArray[np.uint8]


def hand_closeup(sim: SimRig, side: str, *, width: int = 480, height: int = 360, distance: float = 0.4,
                 azimuth: float = 200.0, elevation: float = -25.0, lookat: npt.ArrayLike | None = None) -> UInt8Image:
    """(height, width, 3) RGB of the scene seen from a free camera aimed at ``lookat`` (3,) m, else ``side``'s palm.

    Azimuth and elevation are in degrees (MuJoCo's free camera), distance in m.
    """
    import mujoco

    from typetele.sim.camera import ensure_headless_gl

    ensure_headless_gl()
    camera = mujoco.MjvCamera()
    camera.lookat[:] = sim.rig.world_T_palm(side).pos if lookat is None else np.asarray(lookat)  # type: ignore[arg-type]
    camera.azimuth, camera.elevation, camera.distance = azimuth, elevation, distance
    option = mujoco.MjvOption()
    option.geomgroup[:] = [1, 1, 1, 0, 0, 0]
    with mujoco.Renderer(sim.world.model, height, width) as renderer:
        renderer.update_scene(sim.world.data, camera, scene_option=option)
        return renderer.render().copy()


def view_image(sim: SimRig, side: str, view: View) -> UInt8Image:
    """The close-up ``view`` asks for, now: aimed at its point, its body or ``side``'s palm."""
    lookat = None
    if view.point is not None:
        lookat = np.asarray(view.point, dtype=np.float64)
    elif view.body is not None:
        lookat = sim.world.data.body(view.body).xpos.copy()
    return hand_closeup(sim, side, lookat=lookat, distance=0.3 if view.point is not None else 0.4)
