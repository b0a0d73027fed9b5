"""Task 9, grasp two objects: one hand holds a water cup, then also a cylinder.

Both grasps are ``dual_object_grasp``'s, palm down over upright objects (the design
cylinders run along the palm normal): the water cup (a 6.5 cm plastic tumbler, twice
the design cylinder's width) is pinched by the thumb and the index, the index
closing about three quarters of its way before it meets the cup, the cup hanging
below the palm; then the straight middle and ring fingers close on a 3.6 cm cylinder
by their side joints. The cup hangs about 20 cm below the palm, so the cylinder is a
tall one (a 21 cm canister) whose top the hand comes down on, keeping the cup clear
of the table.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.devices.robot import Pose
from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    PARK_LEFT,
    HandGoal,
    Phase,
    Task,
    add_free_body,
    backed_off,
    body_pos,
    body_speed,
    body_subtree_geoms,
    grasp_palm,
    moved,
    set_free_pose,
    touching,
)

TYPE = "dual_object_grasp"
CUP_R, CUP_HALF = 0.0325, 0.045  # m, a 6.5 cm x 9 cm plastic water cup
CUP_WALL = 0.002  # m
CYL_R, CYL_HALF = 0.018, 0.105  # m, a 3.6 cm cylinder, 21 cm tall
GRIP_BELOW_TOP = 0.025  # m, where the middle and ring fingers take the cylinder
#: where each object sits relative to its design object, palm frame, m: the cup's centre between the
#: thumb and index pads where they meet it, 2.5 cm below its rim; the cylinder between the middle
#: and ring fingertips
CUP_SHIFT = np.array([0.022, 0.0, -0.012])
CYL_SHIFT = np.array([0.013, -0.012, -0.025])
HELD_SPEED = 0.1  # m/s, an object moving faster than the hand does is slipping or falling
CUP = np.array([0.50, -0.16])  # m, nominal table positions
CYLINDER = np.array([0.54, -0.38])
CYL = mujoco.mjtGeom.mjGEOM_CYLINDER


class TwoObjects(Task):
    name = "two_objects"
    title = "Grasp Two Objects"
    description = "Grasp two medium-sized objects with one hand: first a water cup, then a cylinder."
    type_ids = {"right": (TYPE,)}  # noqa: RUF012
    time_limit = 14.0

    def build(self, spec: mujoco.MjSpec) -> None:
        cup = add_free_body(spec, "cup")  # a plastic cup: a floor and a wall (as a ring of thin boxes)
        white = [0.85, 0.92, 0.97, 0.9]
        cup.add_geom(type=CYL, size=[CUP_R, CUP_WALL / 2, 0], pos=[0, 0, -CUP_HALF + CUP_WALL / 2], mass=0.012,
                     rgba=white, condim=4)
        n = 20
        for i in range(n):
            a = 2 * np.pi * i / n
            cup.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[CUP_WALL / 2, CUP_R * np.tan(np.pi / n), CUP_HALF],
                         pos=[(CUP_R - CUP_WALL / 2) * np.cos(a), (CUP_R - CUP_WALL / 2) * np.sin(a), 0],
                         quat=[np.cos(a / 2), 0, 0, np.sin(a / 2)], mass=0.0015, rgba=white, condim=4)
        cyl = add_free_body(spec, "cylinder")
        cyl.add_geom(type=CYL, size=[CYL_R, CYL_HALF, 0], mass=0.08, condim=4, rgba=[0.2, 0.45, 0.85, 1])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        cup = np.r_[CUP + rng.uniform(-0.01, 0.01, 2), TABLE_Z + CUP_HALF]
        cyl = np.r_[CYLINDER + rng.uniform(-0.01, 0.01, 2), TABLE_Z + CYL_HALF]
        self.layout.update(cup=cup, cylinder=cyl)
        set_free_pose(model, data, "cup", cup)
        set_free_pose(model, data, "cylinder", cyl)
        self._right = body_subtree_geoms(model, "right/hand_")
        self._table = np.array([model.geom("table_top").id])

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """Both objects lifted 4 cm off the table, each in the right hand and held there (not slipping)."""
        return all(body_pos(model, data, n)[2] > self.layout[n][2] + 0.04 and touching(model, data, n, self._right)
                   and body_speed(model, data, n) < HELD_SPEED and not touching(model, data, n, self._table)
                   for n in ("cup", "cylinder"))

    def solution(self) -> list[Phase]:
        cup, cyl = self.layout["cup"], self.layout["cylinder"]
        up = Pose.identity().quat  # both design cylinders run along the palm normal: palm down, fingers +x
        palm_cup = grasp_palm(Pose(cup, up), TYPE, "right", 0, shift=CUP_SHIFT)
        palm_cyl = grasp_palm(Pose(cyl + np.array([0, 0, CYL_HALF - GRIP_BELOW_TOP]), up), TYPE, "right", 1,
                              shift=CYL_SHIFT)
        pinch = HandGoal(TYPE, 0.0, {"thumb": 1.0, "index": 1.0})
        return [
            Phase("above the cup", 2.0, {"right": backed_off(palm_cup, 0.08), "left": PARK_LEFT},
                  {"right": HandGoal(TYPE, 0.0)}),
            Phase("thumb and index around the cup", 1.2, {"right": palm_cup}),
            Phase("pinch the cup (thumb, index)", 1.0, {}, {"right": pinch}),
            Phase("lift the cup", 1.2, {"right": moved(palm_cup, [0, 0, 0.1])}),
            Phase("above the rod", 2.0, {"right": backed_off(palm_cyl, 0.07)}),
            Phase("rod between middle and ring", 1.2, {"right": palm_cyl}),
            Phase("close middle and ring (side joints)", 1.0, {}, {"right": HandGoal(TYPE, 1.0)}),
            Phase("lift both", 1.5, {"right": moved(palm_cyl, [0, 0, 0.1])}),
        ]
