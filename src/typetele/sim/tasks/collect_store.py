"""Task 2, collect and store: a doll, a broom and a basketball go into a basket, in that order.

Each pick puts the object where its type's design object sits in the hand: the
doll's plush torso is ``soft_object_grasp``'s sphere, the bench brush's handle is
``small_diameter_wrap``'s cylinder (the brush stands on its bristles, its handle
level at the block's top, so the wrapped fingers clear the table) and the toy
basketball is ``power_sphere_grasp``'s sphere.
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
    add_basket,
    add_free_body,
    at_rest_in,
    cylinder_grasp,
    design_pose,
    grasp_and_place,
    hand_geoms,
    moved,
    set_free_pose,
)

BASKET = np.array([0.50, 0.10, TABLE_Z])
BASKET_INNER = np.array([0.17, 0.2, 0.1])
OBJECTS = ("doll", "broom", "basketball")
TYPES = {"doll": "soft_object_grasp", "broom": "small_diameter_wrap", "basketball": "power_sphere_grasp"}
TORSO_R = 0.05  # m, the plush doll's round torso: the design sphere
HEAD_R = 0.035
BRUSH_HALF = np.array([0.03, 0.06, 0.03])  # m, the brush block (with its bristles)
HANDLE_R, HANDLE_LEN = 0.012, 0.16  # m
BALL_R = 0.045  # m, a toy basketball (9 cm), foam
#: design-object shifts (palm frame, m): where each object sits relative to its type's design object
#: (the doll's torso 7 mm towards the fingertips and the palm, so the fingers close over its equator;
#: measured over seeds 0-7: a 5 mm change either way still holds it, 15 mm does not)
SHIFTS = {"doll": np.array([0.007, 0.0, 0.007]), "broom": np.zeros(3), "basketball": np.array([0.0, 0.0, 0.0])}
CAPSULE, SPHERE, BOX, CYL = (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE,
                             mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER)


class CollectStore(Task):
    name = "collect_store"
    title = "Collect and Store"
    description = "Collect the doll, the broom and the basketball from the table and store them in the basket."
    type_ids = {"right": tuple(TYPES[o] for o in OBJECTS)}  # noqa: RUF012
    time_limit = 36.0

    def build(self, spec: mujoco.MjSpec) -> None:
        doll = add_free_body(spec, "doll")  # a 20 cm plush doll sitting on the table
        pink, skin = [0.9, 0.55, 0.6, 1], [0.95, 0.8, 0.7, 1]
        doll.add_geom(type=SPHERE, size=[TORSO_R, 0, 0], mass=0.08, rgba=pink, condim=4, friction=[1.0, 0.01, 0.001])
        doll.add_geom(type=SPHERE, size=[HEAD_R, 0, 0], pos=[-0.01, 0, TORSO_R + HEAD_R - 0.01], mass=0.03,
                      rgba=skin, contype=0, conaffinity=0)
        for sy in (1, -1):  # legs forward (it sits on them), arms at the sides (visual)
            doll.add_geom(type=CAPSULE, size=[0.013, 0.025, 0], pos=[0.045, sy * 0.022, -TORSO_R + 0.013],
                          quat=[0.7071, 0, 0.7071, 0], mass=0.005, rgba=pink, condim=4)
            doll.add_geom(type=CAPSULE, size=[0.01, 0.02, 0], pos=[0.0, sy * (TORSO_R + 0.006), 0.0], mass=0.004,
                          rgba=skin, contype=0, conaffinity=0)
        broom = add_free_body(spec, "broom")  # a bench brush standing on its bristles, handle along -y
        broom.add_geom(name="broom_brush", type=BOX, size=BRUSH_HALF, mass=0.12, rgba=[0.85, 0.75, 0.4, 1],
                       condim=4)
        broom.add_geom(name="broom_handle", type=CAPSULE, size=[HANDLE_R, 0, 0], mass=0.05, rgba=[0.3, 0.5, 0.8, 1],
                       fromto=[0, -BRUSH_HALF[1], BRUSH_HALF[2] - HANDLE_R,
                               0, -BRUSH_HALF[1] - HANDLE_LEN, BRUSH_HALF[2] - HANDLE_R], condim=4)
        ball = add_free_body(spec, "basketball")
        # condim 6: a foam ball's rolling resistance (without it, it rolls on across the basket's floor)
        ball.add_geom(type=SPHERE, size=[BALL_R, 0, 0], mass=0.06, rgba=[0.85, 0.4, 0.12, 1], condim=6,
                      friction=[1.0, 0.01, 0.001])
        add_basket(spec, "basket", BASKET, BASKET_INNER)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        # clear of the basket's near wall (y = -0.11), the hand's width away
        nominal = {"doll": [0.42, -0.26, TABLE_Z + TORSO_R], "broom": [0.62, -0.21, TABLE_Z + BRUSH_HALF[2]],
                   "basketball": [0.40, -0.45, TABLE_Z + BALL_R]}
        for name, pos in nominal.items():
            p = np.array(pos)
            p[:2] += rng.uniform(-0.01, 0.01, 2)
            self.layout[name] = p
            set_free_pose(model, data, name, p)
        self._hands = hand_geoms(model)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """All three objects at rest inside the basket (below its rim), no hand touching them."""
        centre = BASKET + np.array([0, 0, BASKET_INNER[2]])
        return all(at_rest_in(model, data, n, centre, BASKET_INNER, self._hands) for n in OBJECTS)

    def solution(self) -> list[Phase]:
        places = {"doll": BASKET + np.array([-0.06, -0.08, 0.16]), "broom": BASKET + np.array([0.04, 0.0, 0.17]),
                  "basketball": BASKET + np.array([-0.06, 0.08, 0.16])}
        phases: list[Phase] = [Phase("park the left hand", 0.5, {"left": PARK_LEFT})]
        for name in OBJECTS:
            t = TYPES[name]
            pos = self.layout[name]
            if name == "broom":
                grip = pos + np.array([0.0, -BRUSH_HALF[1] - 0.07, BRUSH_HALF[2] - HANDLE_R])
                palm_obj = _cylinder_frame(grip, t)
                phases += grasp_and_place("right", palm_obj, t, place=places[name] + (grip - pos), back_off=0.08,
                                          lift=0.3, prefix=f"{name}: ")
            else:
                phases += grasp_and_place("right", Pose(pos, [1, 0, 0, 0]), t, shift=SHIFTS[name],
                                          approach=HandGoal(t, 0.45), place=places[name],
                                          back_off=0.15, lift=0.3, prefix=f"{name}: ")
            last = next(ph.wrist["right"] for ph in reversed(phases) if "right" in ph.wrist)
            phases.append(Phase(f"{name}: hand up out of the basket", 1.0, {"right": moved(last, [0, 0, 0.15])}))
        phases.append(Phase("the objects settle in the basket", 1.5, {}))
        return phases


def _cylinder_frame(point: np.ndarray, type_id: str) -> Pose:
    """The object frame for a level handle along y at ``point``, taken palm down, fingers forward."""
    palm = cylinder_grasp(point, [0, 1, 0], type_id, "right", palm_normal=[0, 0, -1], fingers=[1, 0, 0])
    return palm.compose(design_pose(type_id, "right"))
