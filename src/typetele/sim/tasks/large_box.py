"""Task 8, open a large box: the left hand swings the hinged lid open, the right hand takes out the item inside.

The lid is hinged at the box's far edge and overhangs its front wall by a lip. The
left hand hooks (``hook_pull``) its curled fingertips under the lip
from the front, palm facing the box and fingers down, 2 cm deep under the 4 cm lip,
then carries the lid up on an arc about the hinge in three steps (the wrist
turns with the lid, so the hook keeps its hold) of 72 degrees in all, the curled
fingertips, ahead of the palm, holding the lid open at about 80 degrees, the lid
resting on the hook, while the right hand lifts the ball out with
``power_sphere_grasp``. (The arc ends at the end of the left arm's reach, its elbow
straight; a longer arc makes the arm flip there more often, dropping the lid.) A lid
that the hook carries past the vertical falls open onto its stop (115 degrees, like
a lid on its hinge strap).
The box is fixed; the ball's place in it is jittered by the seed.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.devices.robot import Pose
from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    HandGoal,
    Phase,
    Task,
    add_basket,
    add_free_body,
    body_pos,
    body_speed,
    body_subtree_geoms,
    frame,
    grasp_and_place,
    hinge_angle,
    moved,
    rotated,
    set_free_pose,
    touching,
)

BOX_POS = np.array([0.50, 0.0, TABLE_Z])
INNER = np.array([0.16, 0.15, 0.08])  # m, inner half sizes: a 32 x 30 x 16 cm box
WALL = 0.01  # m
LIP = 0.04  # m, how far the lid overhangs the front wall
LID_T = 0.01  # m, lid thickness
LID_MASS = 0.3  # kg, corrugated board
OPEN = np.radians(60)  # success: the lid is open past this
#: the arc the left wrist follows about the hinge, then holds the lid there (the lid rides 5-15
#: degrees ahead on the fingertips). Its end (0.86 m from the shoulder) is past the arm's reach
#: (about 0.81 m in this pose): the arm stops there with its elbow straight. At 80 degrees (0.91 m)
#: the arm, pushing on, flipped and dropped the lid shut in 8 of 20 operator trials; arcs of 62-64
#: degrees keep the arm just in reach but hold the lid closer to OPEN and lost it no less often
SWING = np.radians(72)
TOP = TABLE_Z + WALL + 2 * INNER[2]  # z of the walls' top (the lid's underside)
HINGE = np.array([BOX_POS[0] + INNER[0] + WALL, 0.0, TOP])
LID_FRONT = BOX_POS[0] - INNER[0] - WALL - LIP  # x of the lip's edge
BALL_R = 0.035  # m
BALL_SHIFT = np.array([0.01, 0.0, -0.004])  # the ball against power_sphere_grasp's 4 cm design sphere
HELD_SPEED = 0.1  # m/s, an item moving faster than the hand does is slipping or falling
HOOK = "hook_pull"
HOOK_CLOSURE = 0.7
#: palm position relative to the lip's front-bottom edge (world, m) for the hook: the curled
#: fingertips (at HOOK_CLOSURE about 8.5 cm in front of the palm and 4.5 cm below it) sit 2 cm
#: deep under the lip (a shallower hook lets the lid slip off when the wrist lags its turn)
HOOK_OFFSET = np.array([-0.065, 0.0, 0.035])


class LargeBox(Task):
    name = "large_box"
    title = "Open a Large Box"
    description = "Open the lid of the large box with the left hand, then pick up the item inside with the right."
    type_ids = {"left": (HOOK,), "right": ("power_sphere_grasp",)}  # noqa: RUF012
    time_limit = 20.0

    def build(self, spec: mujoco.MjSpec) -> None:
        add_basket(spec, "box", BOX_POS, INNER, wall=WALL, rgba=(0.75, 0.6, 0.4, 1))
        length = HINGE[0] - LID_FRONT
        lid = spec.worldbody.add_body(name="lid", pos=HINGE)
        lid.add_joint(name="lid_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], range=[0, 2.0],
                      damping=0.05, limited=mujoco.mjtLimited.mjLIMITED_TRUE)
        lid.add_geom(name="lid_panel", type=mujoco.mjtGeom.mjGEOM_BOX,
                     size=[length / 2, INNER[1] + WALL + 0.005, LID_T / 2], pos=[-length / 2, 0, LID_T / 2],
                     mass=LID_MASS, rgba=[0.8, 0.65, 0.45, 1], condim=4, friction=[1.0, 0.01, 0.001])
        item = add_free_body(spec, "item")
        item.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BALL_R, 0, 0], mass=0.08, rgba=[0.2, 0.7, 0.35, 1],
                      condim=4, friction=[0.9, 0.01, 0.001])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = BOX_POS + np.array([0.03, -0.04, WALL + BALL_R])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["item"] = pos
        set_free_pose(model, data, "item", pos)
        self._right = body_subtree_geoms(model, "right/hand_")
        self._box = body_subtree_geoms(model, "box")

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """The lid open past ``OPEN``; the item out of the box, above its rim, held still by the right hand."""
        return (hinge_angle(model, data, "lid_hinge") > OPEN and body_pos(model, data, "item")[2] > TOP + BALL_R
                and touching(model, data, "item", self._right) and not touching(model, data, "item", self._box)
                and body_speed(model, data, "item") < HELD_SPEED)

    def solution(self) -> list[Phase]:
        # the hook: palm facing the box (+x), fingers pointing down
        hook = frame(x=[0, 0, -1], z=[-1, 0, 0], pos=np.array([LID_FRONT, 0.07, TOP]) + HOOK_OFFSET)
        below = moved(hook, [0, 0, -0.03])
        arc = [rotated(hook, [0, SWING * k / 3, 0], about=HINGE) for k in (1, 2, 3)]
        t = "power_sphere_grasp"
        pick = grasp_and_place("right", Pose(self.layout["item"], [1, 0, 0, 0]), t, shift=BALL_SHIFT,
                               approach=HandGoal(t, 0.3, {"thumb": 0.9}), back_off=0.2, lift=0.25,
                               prefix="right: ")
        return [
            Phase("left in front of the lid, fingers down", 2.5, {"left": moved(below, [-0.04, 0, 0.0])},
                  {"left": HandGoal(HOOK, 0.0)}),
            Phase("left below the lip", 1.0, {"left": below}),
            Phase("hook the fingertips under the lip", 1.0, {}, {"left": HandGoal(HOOK, HOOK_CLOSURE)}),
            Phase("left takes up the lid", 0.8, {"left": hook}),
            Phase("lid up (arc about the hinge)", 1.8, {"left": arc[0]}),
            Phase("lid further up", 1.8, {"left": arc[1]}),
            Phase("lid held open", 1.8, {"left": arc[2]}),
            *pick,
            Phase("show the item, the lid still open", 0.8, {}),
        ]
