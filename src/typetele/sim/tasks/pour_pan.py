"""Task 4, pouring from a pan: grip the pan's handle and pour its contents into a basket."""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    HandGoal,
    Phase,
    Task,
    add_basket,
    add_free_body,
    body_pos,
    grasp_offset,
    in_box,
    palm_down,
    set_free_pose,
)

PAN_R = 0.1  # m, a 20 cm frying pan
HANDLE_LEN = 0.09  # m, half length of the handle
BASKET = np.array([0.50, 0.12, TABLE_Z])
BASKET_INNER = np.array([0.12, 0.12, 0.07])
N_CONTENTS = 3
BOX = mujoco.mjtGeom.mjGEOM_BOX


class PourPan(Task):
    name = "pour_pan"
    title = "Pouring from Pan"
    description = "Grasp the handle of the pan and pour its contents into the basket."
    type_ids = {"right": ("small_diameter_wrap",)}  # noqa: RUF012
    time_limit = 14.0

    def build(self, spec: mujoco.MjSpec) -> None:
        pan = add_free_body(spec, "pan")
        dark = [0.15, 0.15, 0.17, 1]
        pan.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[PAN_R, 0.004, 0], mass=0.45, rgba=dark)
        for i in range(12):  # the rim as a ring of short walls
            a = 2 * np.pi * i / 12
            pan.add_geom(type=BOX, size=[0.005, PAN_R * np.tan(np.pi / 12), 0.02], mass=0.01, rgba=dark,
                         pos=[PAN_R * np.cos(a), PAN_R * np.sin(a), 0.02], quat=[np.cos(a / 2), 0, 0, np.sin(a / 2)])
        # handle along -y (towards the right arm), a 2.4 cm thick wooden grip, slightly raised
        pan.add_geom(name="pan_handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.012, HANDLE_LEN, 0],
                     quat=[0.7071, 0.7071, 0, 0], pos=[0, -(PAN_R + HANDLE_LEN), 0.03], mass=0.12,
                     rgba=[0.45, 0.28, 0.15, 1], condim=4)
        for i in range(N_CONTENTS):
            item = add_free_body(spec, f"food{i}")
            item.add_geom(type=BOX, size=[0.015, 0.015, 0.012], mass=0.02, rgba=[0.95, 0.8, 0.3, 1])
        add_basket(spec, "basket", BASKET, BASKET_INNER)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pan = np.array([0.48, -0.20, TABLE_Z + 0.004])
        pan[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["pan"] = pan
        set_free_pose(model, data, "pan", pan)
        for i in range(N_CONTENTS):
            a = 2 * np.pi * i / N_CONTENTS
            set_free_pose(model, data, f"food{i}", pan + np.array([0.04 * np.cos(a), 0.04 * np.sin(a), 0.018]))

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        centre = BASKET + np.array([0, 0, BASKET_INNER[2]])
        return all(in_box(body_pos(model, data, f"food{i}"), centre, BASKET_INNER) for i in range(N_CONTENTS))

    def solution(self) -> list[Phase]:
        handle = self.layout["pan"] + np.array([0, -(PAN_R + HANDLE_LEN), 0.03])
        off = grasp_offset("right")
        yaw = np.pi / 2  # fingers across the handle: palm along +y
        off_w = np.array([-off[1], off[0], 0])  # the offset turned by the yaw
        over = BASKET + np.array([0, -0.2, 0.2])
        tilt = np.array([np.cos(-0.55), np.sin(-0.55), 0, 0])  # roll the pan towards +y... about x
        return [
            Phase("above handle", 2.0, {"right": palm_down(handle - off_w + np.array([0, 0, 0.15]), yaw)},
                  {"right": HandGoal("small_diameter_wrap", 0.0)}),
            Phase("descend", 1.2, {"right": palm_down(handle - off_w + np.array([0, 0, 0.045]), yaw)}),
            Phase("grip", 1.0, {}, {"right": HandGoal("small_diameter_wrap", 1.0)}),
            Phase("lift", 1.5, {"right": palm_down(handle - off_w + np.array([0, 0, 0.2]), yaw)}),
            Phase("carry", 2.5, {"right": palm_down(over, yaw)}),
            Phase("pour", 2.5, {"right": _rolled(palm_down(over, yaw), tilt)}),
        ]


def _rolled(pose, rotation):
    from typetele.control.rotations import quat_mul
    from typetele.devices.robot import Pose

    return Pose(pose.pos, quat_mul(rotation, pose.quat))
