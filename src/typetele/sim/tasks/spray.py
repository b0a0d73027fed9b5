"""Task 6, spray water: grasp the spray bottle and pull its trigger (a sprung hinge) through its travel."""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    HandGoal,
    Phase,
    Task,
    add_free_body,
    grasp_offset,
    hinge_angle,
    palm_down,
    set_free_pose,
)

TRAVEL = 0.35  # rad, trigger travel
PULLED = 0.9 * TRAVEL  # success threshold


class Spray(Task):
    name = "spray"
    title = "Spray Water"
    description = "Use the spray bottle to spray water toward the target direction."
    type_ids = {"right": ("trigger_grasp",)}  # noqa: RUF012
    time_limit = 10.0

    def build(self, spec: mujoco.MjSpec) -> None:
        bottle = add_free_body(spec, "bottle")  # 500 ml bottle, water inside: 0.55 kg
        bottle.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.035, 0.09, 0], mass=0.5, condim=4,
                        rgba=[0.3, 0.6, 0.9, 0.9])
        bottle.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.014, 0.025, 0], pos=[0, 0, 0.115], mass=0.02,
                        rgba=[0.95, 0.95, 0.95, 1])
        bottle.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.04, 0.015, 0.015], pos=[0.02, 0, 0.155], mass=0.02,
                        rgba=[0.95, 0.95, 0.95, 1])
        trigger = bottle.add_body(name="trigger", pos=[0.045, 0, 0.14])
        trigger.add_joint(name="trigger_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0],
                          range=[0.0, TRAVEL], stiffness=0.3, springref=0.0, damping=0.005)
        trigger.add_geom(name="trigger_lever", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.006, 0.01, 0.03],
                         pos=[0.0, 0, -0.03], mass=0.01, rgba=[0.9, 0.3, 0.2, 1], condim=4)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = np.array([0.50, -0.22, TABLE_Z + 0.09])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["bottle"] = pos
        set_free_pose(model, data, "bottle", pos, [0, 0, 0, 1])  # nozzle towards -x (the robot side)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return hinge_angle(model, data, "trigger_hinge") >= PULLED

    def solution(self) -> list[Phase]:
        b = self.layout["bottle"]
        off = grasp_offset("right")
        return [
            Phase("above bottle", 2.0, {"right": palm_down(b - off + np.array([0, 0, 0.25]))},
                  {"right": HandGoal("trigger_grasp", 0.0)}),
            Phase("descend", 1.5, {"right": palm_down(b - off + np.array([0, 0, 0.16]))}),
            Phase("pull trigger", 1.5, {}, {"right": HandGoal("trigger_grasp", 1.0)}),
        ]
