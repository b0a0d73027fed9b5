"""Task 9, grasp two objects: one hand holds a cup, then also a cylinder.

Both grasps are ``dual_object_grasp``'s design objects, palm down over upright
objects (the design cylinders run along the palm normal): the small cup sits in
the thumb-index gap (design object 0), then the straight middle and ring fingers
close on a slim rod by their side joints (design object 1). The cup hangs about
15 cm below the palm, so the rod is a tall one (a 20 cm dowel on a foot) whose top
the hand comes down on, keeping the cup clear of the table.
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
    body_subtree_geoms,
    grasp_palm,
    moved,
    set_free_pose,
    touching,
)

TYPE = "dual_object_grasp"
CUP_R, CUP_HALF = 0.0175, 0.035  # m, a small (35 mm) cup, 1.5 mm over the design cylinder
CUP_WALL = 0.002  # m
CYL_R, CYL_HALF = 0.011, 0.1  # m, a 22 mm dowel, 20 cm tall (the design rod's diameter)
FOOT_R, FOOT_HALF = 0.03, 0.004  # m, the dowel's foot
GRIP_BELOW_TOP = 0.03  # m, where the middle and ring fingers take the rod
CUP = np.array([0.50, -0.16])  # m, nominal table positions
CYLINDER = np.array([0.54, -0.36])
CYL = mujoco.mjtGeom.mjGEOM_CYLINDER


class TwoObjects(Task):
    name = "two_objects"
    title = "Grasp Two Objects"
    description = "Grasp two medium-sized objects with one hand: first a cup, then a cylinder."
    type_ids = {"right": (TYPE,)}  # noqa: RUF012
    time_limit = 14.0

    def build(self, spec: mujoco.MjSpec) -> None:
        cup = add_free_body(spec, "cup")  # a plastic cup: a floor and a wall (as a ring of thin boxes)
        white = [0.95, 0.95, 0.9, 1]
        cup.add_geom(type=CYL, size=[CUP_R, CUP_WALL / 2, 0], pos=[0, 0, -CUP_HALF + CUP_WALL / 2], mass=0.01,
                     rgba=white, condim=4)
        n = 16
        for i in range(n):
            a = 2 * np.pi * i / n
            cup.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[CUP_WALL / 2, CUP_R * np.tan(np.pi / n), CUP_HALF],
                         pos=[(CUP_R - CUP_WALL / 2) * np.cos(a), (CUP_R - CUP_WALL / 2) * np.sin(a), 0],
                         quat=[np.cos(a / 2), 0, 0, np.sin(a / 2)], mass=0.002, rgba=white, condim=4)
        cyl = add_free_body(spec, "cylinder")
        cyl.add_geom(type=CYL, size=[CYL_R, CYL_HALF, 0], mass=0.05, condim=4, rgba=[0.2, 0.45, 0.85, 1])
        cyl.add_geom(type=CYL, size=[FOOT_R, FOOT_HALF, 0], pos=[0, 0, -CYL_HALF + FOOT_HALF], mass=0.05,
                     rgba=[0.15, 0.3, 0.6, 1])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        cup = np.r_[CUP + rng.uniform(-0.01, 0.01, 2), TABLE_Z + CUP_HALF]
        cyl = np.r_[CYLINDER + rng.uniform(-0.01, 0.01, 2), TABLE_Z + CYL_HALF]
        self.layout.update(cup=cup, cylinder=cyl)
        set_free_pose(model, data, "cup", cup)
        set_free_pose(model, data, "cylinder", cyl)
        self._right = body_subtree_geoms(model, "right/hand_")

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return all(body_pos(model, data, n)[2] > self.layout[n][2] + 0.04 and touching(model, data, n, self._right)
                   for n in ("cup", "cylinder"))

    def solution(self) -> list[Phase]:
        cup, cyl = self.layout["cup"], self.layout["cylinder"]
        up = Pose.identity().quat  # both design cylinders run along the palm normal: palm down, fingers +x
        palm_cup = grasp_palm(Pose(cup, up), TYPE, "right", 0)
        palm_cyl = grasp_palm(Pose(cyl + np.array([0, 0, CYL_HALF - GRIP_BELOW_TOP]), up), TYPE, "right", 1)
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
