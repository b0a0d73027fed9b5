"""Task 2, collect and store: a doll, a broom and a basketball go into a basket, in that order."""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    Phase,
    Task,
    add_basket,
    add_free_body,
    body_pos,
    in_box,
    pick_and_place,
    set_free_pose,
)

BASKET = np.array([0.50, 0.10, TABLE_Z])
BASKET_INNER = np.array([0.17, 0.2, 0.1])
OBJECTS = ("doll", "broom", "basketball")
CAPSULE, SPHERE, BOX, CYL = (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE,
                             mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER)


class CollectStore(Task):
    name = "collect_store"
    title = "Collect and Store"
    description = "Collect the doll, the broom and the basketball from the table and store them in the basket."
    type_ids = {"right": ("soft_object_grasp", "small_diameter_wrap", "wide_span_grasp")}  # noqa: RUF012
    time_limit = 30.0

    def build(self, spec: mujoco.MjSpec) -> None:
        doll = add_free_body(spec, "doll")  # a 20 cm plush doll lying on its back
        doll.add_geom(type=CAPSULE, size=[0.035, 0.05, 0], quat=[0.7071, 0, 0.7071, 0], mass=0.1,
                      rgba=[0.9, 0.55, 0.6, 1], condim=4)
        doll.add_geom(type=SPHERE, size=[0.04, 0, 0], pos=[0.1, 0, 0.005], mass=0.04, rgba=[0.95, 0.8, 0.7, 1])
        broom = add_free_body(spec, "broom")  # a hand broom: 35 cm handle, brush head
        broom.add_geom(type=CYL, size=[0.012, 0.13, 0], quat=[0.7071, 0.7071, 0, 0], pos=[0, 0.05, 0], mass=0.1,
                       rgba=[0.3, 0.5, 0.8, 1], condim=4)
        broom.add_geom(type=BOX, size=[0.03, 0.05, 0.02], pos=[0, -0.12, 0.008], mass=0.12,
                       rgba=[0.85, 0.75, 0.4, 1])
        ball = add_free_body(spec, "basketball")  # a size-3 youth basketball
        ball.add_geom(type=SPHERE, size=[0.09, 0, 0], mass=0.3, rgba=[0.85, 0.4, 0.12, 1], condim=4)
        add_basket(spec, "basket", BASKET, BASKET_INNER)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        nominal = {"doll": [0.42, -0.18, TABLE_Z + 0.035], "broom": [0.62, -0.2, TABLE_Z + 0.012],
                   "basketball": [0.42, -0.40, TABLE_Z + 0.09]}
        for name, pos in nominal.items():
            p = np.array(pos)
            p[:2] += rng.uniform(-0.01, 0.01, 2)
            self.layout[name] = p
            set_free_pose(model, data, name, p)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        centre = BASKET + np.array([0, 0, BASKET_INNER[2]])
        return all(in_box(body_pos(model, data, n), centre, BASKET_INNER + np.array([0, 0, 0.05])) for n in OBJECTS)

    def solution(self) -> list[Phase]:
        place = BASKET + np.array([0, -0.05, 0.1])
        types = dict(zip(OBJECTS, self.type_ids["right"], strict=True))
        heights = {"doll": 0.06, "broom": 0.05, "basketball": 0.13}
        phases: list[Phase] = []
        for name in OBJECTS:
            phases += pick_and_place("right", self.layout[name], place, types[name], height=heights[name],
                                     clearance=0.2, prefix=f"{name}: ")
        return phases
