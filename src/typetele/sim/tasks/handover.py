"""Task 3, handover: the left hand picks a tall can from a stand and hands it to the right hand.

Both hands wrap the can with the ``handover`` type's design cylinder (axis along
the palm's y, so the palms face each other across the can, fingers forward). Each
wrap covers about 12 cm of the can, so the can is a tall one (a 24 cm canister)
and the hands hold it one above the other: the giver low, the receiver high. The
stand is a slim post under the can, so the giver's lowest finger clears it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    PARK_RIGHT,
    HandGoal,
    Phase,
    Task,
    add_free_body,
    backed_off,
    body_pos,
    body_speed,
    body_subtree_geoms,
    cylinder_grasp,
    moved,
    set_free_pose,
    touching,
)

TYPE = "handover"
CAN_R, CAN_HALF = 0.033, 0.12  # m, a 24 cm canister (chips, tennis balls) of the design can's diameter
CAN_MASS = 0.3  # kg
STAND = np.array([0.46, 0.20, TABLE_Z])  # m, foot of the stand
STAND_H, STAND_R = 0.06, 0.022  # m, a slim post with a small top
GIVER_Z, RECEIVER_Z = -0.058, 0.062  # m, where each wrap's design cylinder centre sits along the can
MEET = np.array([0.50, 0.02, TABLE_Z + 0.32])  # m, the can's centre at the handover
CYL = mujoco.mjtGeom.mjGEOM_CYLINDER
HELD_SPEED = 0.1  # m/s, a can moving faster than the hand does is slipping or falling


class Handover(Task):
    name = "handover"
    title = "Handover"
    description = "The left hand picks up a can from a stand and hands it over to the right hand."
    type_ids = {"left": (TYPE,), "right": (TYPE,)}  # noqa: RUF012
    time_limit = 18.0

    def build(self, spec: mujoco.MjSpec) -> None:
        stand = spec.worldbody.add_body(name="stand", pos=STAND)
        grey = [0.3, 0.32, 0.35, 1]
        stand.add_geom(type=CYL, size=[0.05, 0.004, 0], pos=[0, 0, 0.004], rgba=grey)
        stand.add_geom(type=CYL, size=[STAND_R, STAND_H / 2, 0], pos=[0, 0, STAND_H / 2], rgba=grey)
        can = add_free_body(spec, "can")
        can.add_geom(name="can_body", type=CYL, size=[CAN_R, CAN_HALF, 0], mass=CAN_MASS, condim=4,
                     rgba=[0.75, 0.1, 0.12, 1])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = STAND + np.array([0, 0, STAND_H + CAN_HALF])
        pos[:2] += rng.uniform(-0.006, 0.006, 2)  # the can stands somewhere on the post's top
        self.layout["can"] = pos
        set_free_pose(model, data, "can", pos)
        self._right = body_subtree_geoms(model, "right/hand_")
        self._left = body_subtree_geoms(model, "left/hand_")
        self._static = np.array([model.geom("table_top").id, *body_subtree_geoms(model, "stand")])

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """The can held up by the right hand alone (not slipping), the left hand and the stand clear of it."""
        can = body_pos(model, data, "can")
        return (can[2] > TABLE_Z + 0.1 and body_speed(model, data, "can") < HELD_SPEED
                and touching(model, data, "can", self._right)
                and not touching(model, data, "can", self._left) and not touching(model, data, "can", self._static))

    def solution(self) -> list[Phase]:
        can = self.layout["can"]
        up = [0.0, 0.0, 1.0]
        # giver: palm facing -y (towards the right hand), fingers forward; receiver: the mirror
        give = cylinder_grasp(can + np.array([0, 0, GIVER_Z]), up, TYPE, "left", palm_normal=[0, -1, 0],
                              fingers=[1, 0, 0])
        lift = moved(give, [0, 0, 0.06])
        at_meet = moved(give, MEET - can)
        take = cylinder_grasp(MEET + np.array([0, 0, RECEIVER_Z]), up, TYPE, "right", palm_normal=[0, 1, 0],
                              fingers=[1, 0, 0])
        return [
            Phase("left beside the can", 2.0, {"left": backed_off(give, 0.08), "right": PARK_RIGHT},
                  {"left": HandGoal(TYPE, 0.0)}),
            Phase("left around the can", 1.2, {"left": give}),
            Phase("left wraps (giver)", 1.0, {}, {"left": HandGoal(TYPE, 1.0)}),
            Phase("left lifts off the stand", 1.0, {"left": lift}),
            Phase("left brings the can to the middle", 2.5, {"left": at_meet}),
            Phase("right beside the can's top", 2.0, {"right": backed_off(take, 0.08)},
                  {"right": HandGoal(TYPE, 0.0)}),
            Phase("right around the can", 1.2, {"right": take}),
            Phase("right wraps (receiver)", 1.0, {}, {"right": HandGoal(TYPE, 1.0)}),
            Phase("left lets go", 1.0, {}, {"left": HandGoal(TYPE, 0.0)}),
            Phase("left away", 1.5, {"left": backed_off(at_meet, 0.10)}),
            Phase("right holds", 0.5, {"right": moved(take, [0, -0.02, 0.03])}),
        ]



