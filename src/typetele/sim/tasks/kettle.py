"""Task 7, use a heavy kettle: grip the handle of a 1.6 kg kettle, lift it and pour into a bowl.

There is no fluid: pouring means the kettle is off the table and tilted with its
spout tip over the bowl.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    HandGoal,
    Phase,
    Task,
    add_free_body,
    body_pos,
    grasp_offset,
    palm_down,
    set_free_pose,
)

KETTLE_MASS = 1.6  # kg, filled with water
BOWL = np.array([0.52, 0.12, TABLE_Z])
BOWL_R = 0.09
CYL = mujoco.mjtGeom.mjGEOM_CYLINDER


class Kettle(Task):
    name = "kettle"
    title = "Use a Heavy Kettle"
    description = "Grasp the kettle, lift it and pour water into the container."
    type_ids = {"right": ("three_finger_load_bearing_wrap",)}  # noqa: RUF012
    time_limit = 14.0

    def build(self, spec: mujoco.MjSpec) -> None:
        k = add_free_body(spec, "kettle")
        metal = [0.7, 0.72, 0.75, 1]
        k.add_geom(type=CYL, size=[0.08, 0.08, 0], mass=KETTLE_MASS - 0.15, rgba=metal)
        # handle over the top along x (a bail handle), 2.2 cm thick
        k.add_geom(name="kettle_handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.011, 0.06, 0],
                   quat=[0.7071, 0, 0.7071, 0], pos=[0, 0, 0.16], mass=0.05, rgba=[0.1, 0.1, 0.1, 1], condim=4)
        for sx in (-1, 1):
            k.add_geom(type=CYL, size=[0.009, 0.04, 0], pos=[sx * 0.06, 0, 0.12], mass=0.02, rgba=[0.1, 0.1, 0.1, 1])
        k.add_geom(type=CYL, size=[0.012, 0.06, 0], pos=[0.0, 0.11, 0.06], quat=[0.9239, -0.3827, 0, 0], mass=0.08,
                   rgba=metal)
        k.add_site(name="spout_tip", pos=[0, 0.15, 0.1], size=[0.005, 0, 0])
        bowl = spec.worldbody.add_body(name="bowl", pos=BOWL)
        bowl.add_geom(type=CYL, size=[BOWL_R, 0.004, 0], pos=[0, 0, 0.004], rgba=[0.9, 0.9, 0.85, 1])
        for i in range(12):
            a = 2 * np.pi * i / 12
            bowl.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.004, BOWL_R * np.tan(np.pi / 12), 0.03],
                          pos=[BOWL_R * np.cos(a), BOWL_R * np.sin(a), 0.03], quat=[np.cos(a / 2), 0, 0, np.sin(a / 2)],
                          rgba=[0.9, 0.9, 0.85, 1])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = np.array([0.48, -0.22, TABLE_Z + 0.08])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["kettle"] = pos
        set_free_pose(model, data, "kettle", pos)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        k = body_pos(model, data, "kettle")
        tip = data.site_xpos[model.site("spout_tip").id]
        up = data.xmat[model.body("kettle").id].reshape(3, 3)[:, 2]
        tilted = np.degrees(np.arccos(np.clip(up[2], -1, 1))) > 25
        return bool(k[2] > TABLE_Z + 0.13 and tilted and np.linalg.norm(tip[:2] - BOWL[:2]) < BOWL_R
                    and tip[2] > BOWL[2])

    def solution(self) -> list[Phase]:
        handle = self.layout["kettle"] + np.array([0, 0, 0.16])
        off = grasp_offset("right")
        over = BOWL + np.array([0, -0.2, 0.32])
        from typetele.control.rotations import quat_from_rotvec, quat_mul
        from typetele.devices.robot import Pose

        tilt = Pose(over - off, quat_mul(quat_from_rotvec([-0.6, 0, 0]), [1, 0, 0, 0]))
        t = "three_finger_load_bearing_wrap"
        return [
            Phase("above handle", 2.0, {"right": palm_down(handle - off + np.array([0, 0, 0.12]))},
                  {"right": HandGoal(t, 0.0)}),
            Phase("descend", 1.2, {"right": palm_down(handle - off + np.array([0, 0, 0.04]))}),
            Phase("wrap handle", 1.2, {}, {"right": HandGoal(t, 1.0)}),
            Phase("lift", 2.0, {"right": palm_down(handle - off + np.array([0, 0, 0.25]))}),
            Phase("carry", 2.5, {"right": palm_down(over - off)}),
            Phase("pour", 2.0, {"right": tilt}),
        ]
