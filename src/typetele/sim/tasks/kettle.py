"""Task 7, use a heavy kettle: hang a 1.6 kg kettle from a three-finger wrap of its top handle, lift it, pour.

There is no fluid: pouring means the kettle is off the table and tilted with its
spout tip over the bowl. The handle runs over the top from back to spout (as on a
watering kettle), so tipping the spout down is a turn of the wrist about the
fingers, and the handle's length in the hand resists it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.control.rotations import quat_from_rotvec, rotate
from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    PARK_LEFT,
    HandGoal,
    Phase,
    Task,
    add_free_body,
    backed_off,
    body_pos,
    cylinder_grasp,
    moved,
    rotated,
    set_free_pose,
)

TYPE = "three_finger_load_bearing_wrap"
KETTLE_MASS = 1.6  # kg, filled with water
BODY_R, BODY_HALF = 0.085, 0.07  # m
HANDLE_R = 0.012  # m, a 2.4 cm grip
POST_FRONT, POST_BACK = 0.10, 0.19  # m from the grip point to the handle's posts
HANDLE_Z = BODY_HALF + 0.09  # m above the body centre: room for the wrapped fingers
BOWL = np.array([0.50, -0.40, TABLE_Z])
BOWL_R = 0.09
POUR_TILT = 0.55  # rad the wrist turns to pour
SPOUT_TIP = np.array([0.0, -BODY_R - 0.075, 0.065])  # kettle frame
#: where the wrist aims beyond the rigid-grasp prediction: the handle settles at the back of the
#: finger hook and the kettle swings back as it tips (measured in the scripted runs), m
POUR_AIM = np.array([0.08, 0.0, 0.0])
CYL, BOX = mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_BOX


class Kettle(Task):
    name = "kettle"
    title = "Use a Heavy Kettle"
    description = "Grasp the kettle, lift it and pour water into the container."
    type_ids = {"right": (TYPE,)}  # noqa: RUF012
    time_limit = 16.0

    def build(self, spec: mujoco.MjSpec) -> None:
        k = add_free_body(spec, "kettle")
        metal, black = [0.7, 0.72, 0.75, 1], [0.1, 0.1, 0.1, 1]
        k.add_geom(name="kettle_body", type=CYL, size=[BODY_R, BODY_HALF, 0], mass=KETTLE_MASS - 0.2, rgba=metal,
                   condim=4)
        # the top handle along the kettle's y, gripped above the body's centre; its front post stands
        # just past the ring finger (it stops the handle sliding through the hand as the kettle
        # tips forward), its back post well past the thumb
        k.add_geom(name="kettle_handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[HANDLE_R, 0, 0],
                   fromto=[0, -POST_FRONT, HANDLE_Z, 0, POST_BACK, HANDLE_Z], mass=0.05, rgba=black, condim=6,
                   friction=[1.0, 0.02, 0.001])
        k.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.009, 0, 0], mass=0.03, rgba=black,
                   fromto=[0, -POST_FRONT, HANDLE_Z, 0, -POST_FRONT, BODY_HALF])
        k.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.009, 0, 0], mass=0.03, rgba=black,
                   fromto=[0, POST_BACK, HANDLE_Z, 0, BODY_R - 0.02, BODY_HALF])
        # the spout: forward (-y, towards the bowl) and up from the body's side
        k.add_geom(type=CYL, size=[0.012, 0.06, 0], pos=[0, -BODY_R - 0.03, 0.02], quat=[0.9239, 0.3827, 0, 0],
                   mass=0.09, rgba=metal)
        k.add_site(name="spout_tip", pos=SPOUT_TIP, size=[0.005, 0, 0])
        bowl = spec.worldbody.add_body(name="bowl", pos=BOWL)
        bowl.add_geom(type=CYL, size=[BOWL_R, 0.004, 0], pos=[0, 0, 0.004], rgba=[0.9, 0.9, 0.85, 1])
        for i in range(12):
            a = 2 * np.pi * i / 12
            bowl.add_geom(type=BOX, size=[0.004, BOWL_R * np.tan(np.pi / 12), 0.03],
                          pos=[BOWL_R * np.cos(a), BOWL_R * np.sin(a), 0.03], quat=[np.cos(a / 2), 0, 0, np.sin(a / 2)],
                          rgba=[0.9, 0.9, 0.85, 1])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = np.array([0.46, -0.06, TABLE_Z + BODY_HALF])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["kettle"] = pos
        set_free_pose(model, data, "kettle", pos)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        k = body_pos(model, data, "kettle")
        tip = data.site_xpos[model.site("spout_tip").id]
        up = data.xmat[model.body("kettle").id].reshape(3, 3)[:, 2]
        tilted = np.degrees(np.arccos(np.clip(up[2], -1, 1))) > 20
        return bool(k[2] > TABLE_Z + BODY_HALF + 0.05 and tilted and np.linalg.norm(tip[:2] - BOWL[:2]) < BOWL_R
                    and tip[2] > BOWL[2])

    def solution(self) -> list[Phase]:
        kettle = self.layout["kettle"]
        handle = kettle + np.array([0, 0, HANDLE_Z])
        palm = cylinder_grasp(handle, [0, 1, 0], TYPE, "right", palm_normal=[0, 0, -1], fingers=[1, 0, 0])
        lift = 0.2
        # carry so that, after the pour turn about the handle, the spout tip is over the bowl
        spout = kettle + SPOUT_TIP + np.array([0, 0, lift])
        turned = rotated(moved(palm, [0, 0, lift]), [POUR_TILT, 0, 0], about=handle + np.array([0, 0, lift]))
        tip_turned = handle + np.array([0, 0, lift]) + rotate(quat_from_rotvec([POUR_TILT, 0, 0]),
                                                               spout - handle - np.array([0, 0, lift]))
        shift = np.r_[BOWL[:2] - tip_turned[:2], 0.0] + POUR_AIM
        hold = moved(moved(palm, [0, 0, lift]), shift)
        return [
            Phase("above the handle", 2.0, {"right": backed_off(palm, 0.08), "left": PARK_LEFT},
                  {"right": HandGoal(TYPE, 0.0)}),
            Phase("fingers past the handle", 1.2, {"right": palm}),
            Phase("wrap (three fingers)", 1.2, {}, {"right": HandGoal(TYPE, 1.0)}),
            Phase("lift", 2.0, {"right": moved(palm, [0, 0, lift])}),
            Phase("carry over the bowl", 2.5, {"right": hold}),
            Phase("pour", 3.0, {"right": moved(turned, shift)}),
            Phase("hold the pour", 0.8, {}),
        ]
