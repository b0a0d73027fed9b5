"""A picture of the simulated scene close up on one hand: what a failure looked like."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from typetele.teleop.rig import SimRig

UInt8Image = npt.NDArray[np.uint8]


def hand_closeup(sim: SimRig, side: str, *, width: int = 480, height: int = 360, distance: float = 0.4,
                 azimuth: float = 200.0, elevation: float = -25.0) -> UInt8Image:
    """(height, width, 3) RGB of the scene seen from a free camera aimed at ``side``'s palm.

    Azimuth and elevation are in degrees (MuJoCo's free camera), distance in m.
    """
    import mujoco

    from typetele.sim.camera import ensure_headless_gl

    ensure_headless_gl()
    camera = mujoco.MjvCamera()
    camera.lookat[:] = sim.rig.world_T_palm(side).pos  # type: ignore[arg-type]
    camera.azimuth, camera.elevation, camera.distance = azimuth, elevation, distance
    option = mujoco.MjvOption()
    option.geomgroup[:] = [1, 1, 1, 0, 0, 0]
    with mujoco.Renderer(sim.world.model, height, width) as renderer:
        renderer.update_scene(sim.world.data, camera, scene_option=option)
        return renderer.render().copy()
