"""Task 1, pick and place: the right hand puts a tennis ball into a basket."""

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
    at_rest_in,
    grasp_and_place,
    hand_geoms,
    moved,
    set_free_pose,
)

BALL_R = 0.033  # m, ITF tennis ball
BASKET = np.array([0.46, 0.02, TABLE_Z])
BASKET_INNER = np.array([0.11, 0.11, 0.06])
#: where the ball sits relative to power_sphere_grasp's 3.4 cm design sphere, palm frame, m
BALL_SHIFT = np.array([0.005, 0.0, 0.0])
#: thumb closure on the way down, per hand family: mostly closed so that it clears the table; an
#: Allegro thumb closed that far lands on top of the ball, so it comes in more open
APPROACH_THUMB = {"leap": 0.9, "allegro": 0.7}
#: the other fingers' closure on the way down, per hand family: a little curled; the smaller Shadow
#: comes in open (curled by 0.3, its ring finger lands on the ball and rolls it away)
APPROACH_FINGERS = {"leap": 0.3, "allegro": 0.3, "shadow": 0.0}


class PickPlace(Task):
    name = "pick_place"
    title = "Pick and Place"
    description = "Pick up the tennis ball and place it into the basket."
    type_ids = {"right": ("power_sphere_grasp",)}  # noqa: RUF012
    time_limit = 13.0

    def build(self, spec: mujoco.MjSpec) -> None:
        ball = add_free_body(spec, "ball")
        ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BALL_R, 0, 0], mass=0.058, condim=4,
                      friction=[0.9, 0.01, 0.001], rgba=[0.83, 0.93, 0.2, 1])
        add_basket(spec, "basket", BASKET, BASKET_INNER)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = np.array([0.52, -0.24, TABLE_Z + BALL_R])
        pos[:2] += rng.uniform(-0.015, 0.015, 2)
        self.layout["ball"] = pos
        set_free_pose(model, data, "ball", pos)
        self._hands = hand_geoms(model)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """The ball at rest inside the basket (below its rim), no hand touching it."""
        centre = BASKET + np.array([0, 0, BASKET_INNER[2]])
        return at_rest_in(model, data, "ball", centre, BASKET_INNER, self._hands)

    def solution(self) -> list[Phase]:
        # palm down over the ball, which is about the design sphere's size; the thumb comes in
        # mostly closed so it clears the table
        t = "power_sphere_grasp"
        thumb = APPROACH_THUMB.get(self.hand_family, APPROACH_THUMB["leap"])
        fingers = APPROACH_FINGERS.get(self.hand_family, APPROACH_FINGERS["leap"])
        phases = grasp_and_place("right", Pose(self.layout["ball"], [1, 0, 0, 0]), t, shift=BALL_SHIFT,
                                 approach=HandGoal(t, fingers, {"thumb": thumb}), place=BASKET + np.array([0, 0, 0.09]))
        released = next(ph.wrist["right"] for ph in reversed(phases) if "right" in ph.wrist)
        return [*phases, Phase("hand up out of the basket", 1.0, {"right": moved(released, [0, 0, 0.12])})]
