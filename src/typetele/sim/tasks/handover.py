"""Task 3, handover: the left hand picks a can from a stand and hands it to the right hand."""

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

CAN_R, CAN_HALF = 0.033, 0.06  # m, a 330 ml can
STAND = np.array([0.48, 0.26, TABLE_Z])
STAND_HALF = np.array([0.05, 0.05, 0.04])


class Handover(Task):
    name = "handover"
    title = "Handover"
    description = "The left hand picks up a can from a stand and hands it over to the right hand."
    type_ids = {"left": ("handover",), "right": ("small_diameter_wrap",)}  # noqa: RUF012
    time_limit = 16.0

    def build(self, spec: mujoco.MjSpec) -> None:
        stand = spec.worldbody.add_body(name="stand", pos=STAND + np.array([0, 0, STAND_HALF[2]]))
        stand.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=STAND_HALF, rgba=[0.3, 0.32, 0.35, 1])
        can = add_free_body(spec, "can")
        can.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CAN_R, CAN_HALF, 0], mass=0.35, condim=4,
                     rgba=[0.75, 0.1, 0.12, 1])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = STAND + np.array([0, 0, 2 * STAND_HALF[2] + CAN_HALF])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["can"] = pos
        set_free_pose(model, data, "can", pos)
        self._right = body_subtree_geoms(model, "right/hand_")
        self._left = body_subtree_geoms(model, "left/hand_")
        self._static = np.array([model.geom("table_top").id, *body_subtree_geoms(model, "stand")])

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        can = body_pos(model, data, "can")
        return (can[2] > TABLE_Z + 0.1 and touching(model, data, "can", self._right)
                and not touching(model, data, "can", self._left) and not touching(model, data, "can", self._static))

    def solution(self) -> list[Phase]:
        can = self.layout["can"]
        off_l = grasp_offset("left")
        meet = np.array([0.50, 0.0, TABLE_Z + 0.3])
        yaw = np.pi / 2  # right hand fingers along +y, coming from the side
        return [
            Phase("left above can", 2.0, {"left": palm_down(can - off_l + np.array([0, 0, 0.2]))},
                  {"left": HandGoal("handover", 0.0)}),
            Phase("left descend", 1.2, {"left": palm_down(can - off_l + np.array([0, 0, 0.08]))}),
            Phase("left grasp", 1.0, {}, {"left": HandGoal("handover", 1.0)}),
            Phase("left lift to meet", 2.5, {"left": palm_down(meet - off_l + np.array([0, 0, 0.05]))}),
            Phase("right approach", 2.5, {"right": palm_down(meet + np.array([0.0, -0.12, -0.02]), yaw)},
                  {"right": HandGoal("small_diameter_wrap", 0.0)}),
            Phase("right grasp", 1.0, {}, {"right": HandGoal("small_diameter_wrap", 1.0)}),
            Phase("left release", 1.0, {}, {"left": HandGoal("handover", 0.0)}),
            Phase("left away", 1.5, {"left": palm_down(meet - off_l + np.array([0, 0.15, 0.15]))}),
        ]
