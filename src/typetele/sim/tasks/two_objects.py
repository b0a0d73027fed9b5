"""Task 9, grasp two objects: one hand holds a cup, then also a cylinder."""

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
    body_subtree_geoms,
    grasp_offset,
    palm_down,
    set_free_pose,
    touching,
)

CUP_R, CUP_HALF = 0.035, 0.045  # m
CYL_R, CYL_HALF = 0.018, 0.07  # m


class TwoObjects(Task):
    name = "two_objects"
    title = "Grasp Two Objects"
    description = "Grasp two medium-sized objects with one hand: first a cup, then a cylinder."
    type_ids = {"right": ("dual_object_grasp",)}  # noqa: RUF012
    time_limit = 14.0

    def build(self, spec: mujoco.MjSpec) -> None:
        cup = add_free_body(spec, "cup")
        cup.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CUP_R, CUP_HALF, 0], mass=0.15, condim=4,
                     rgba=[0.95, 0.95, 0.9, 1])
        cyl = add_free_body(spec, "cylinder")
        cyl.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CYL_R, CYL_HALF, 0], mass=0.1, condim=4,
                     rgba=[0.2, 0.45, 0.85, 1])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        cup = np.array([0.50, -0.16, TABLE_Z + CUP_HALF])
        cyl = np.array([0.50, -0.34, TABLE_Z + CYL_HALF])
        cup[:2] += rng.uniform(-0.01, 0.01, 2)
        cyl[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout.update(cup=cup, cylinder=cyl)
        set_free_pose(model, data, "cup", cup)
        set_free_pose(model, data, "cylinder", cyl)
        self._right = body_subtree_geoms(model, "right/hand_")

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return all(body_pos(model, data, n)[2] > self.layout[n][2] + 0.04 and touching(model, data, n, self._right)
                   for n in ("cup", "cylinder"))

    def solution(self) -> list[Phase]:
        cup, cyl = self.layout["cup"], self.layout["cylinder"]
        off = grasp_offset("right")
        t = "dual_object_grasp"
        return [
            Phase("above cup", 2.0, {"right": palm_down(cup - off + np.array([0, 0, 0.15]))},
                  {"right": HandGoal(t, 0.0)}),
            Phase("descend", 1.2, {"right": palm_down(cup - off + np.array([0, 0, 0.07]))}),
            Phase("hold cup (index, thumb)", 1.0, {}, {"right": HandGoal(t, 0.6)}),
            Phase("lift cup", 1.5, {"right": palm_down(cup - off + np.array([0, 0, 0.15]))}),
            Phase("over cylinder", 2.0, {"right": palm_down(cyl - off + np.array([0, 0.1, 0.17]))}),
            Phase("descend on cylinder", 1.2, {"right": palm_down(cyl - off + np.array([0, 0.1, 0.11]))}),
            Phase("close ring and middle", 1.0, {}, {"right": HandGoal(t, 1.0)}),
            Phase("lift both", 1.5, {"right": palm_down(cyl - off + np.array([0, 0.1, 0.2]))}),
        ]
