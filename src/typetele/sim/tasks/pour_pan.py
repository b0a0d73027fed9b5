"""Task 4, pouring from a pan: hold the pan's handle (three-finger load-bearing wrap), pour its contents into a basket.

As on real frying pans, the handle rises from the rim (a short slanted riser) and
then runs level, high enough for the wrapped fingers (about 6 cm below the handle's
axis) to clear the table; the hand takes it palm on top, fingers forward, exactly as
the kettle's handle, the riser in front of the hand, close to the pan (a short lever
for the pan's weight). Pouring is a slow (6 s) forward tip of the wrist (about the
fingers' direction), so the handle does not jerk out of the wrap, until the contents
slide over the far rim (its sides flare, as a frying pan's do) into the basket;
success also needs the pan still in the hand, above the basket's rim.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.control.rotations import quat_mul
from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    PARK_LEFT,
    HandGoal,
    Phase,
    Task,
    add_basket,
    add_free_body,
    at_rest_in,
    backed_off,
    body_pos,
    body_subtree_geoms,
    cylinder_grasp,
    moved,
    rotated,
    set_free_pose,
    touching,
)

TYPE = "three_finger_load_bearing_wrap"
PAN_R, PAN_FLOOR = 0.08, 0.004  # m, a 16 cm pan; half thickness of its floor
RIM_H = 0.025  # m, the rim's height
FLARE = np.radians(45)  # the rim leans outwards by this much from the vertical
PAN_MASS = 0.25  # kg, a small aluminium pan (floor and rim)
HANDLE_R = 0.0155  # m, a 3.1 cm grip: the design cylinder is 2.8 cm, so the wrap squeezes it
HANDLE_Z = 0.08  # m, the level grip's axis above the pan's floor
RISER_OUT = 0.035  # m, the riser's reach outwards from the rim
GRIP_LEN = 0.14  # m, the level grip
KNOB_R = 0.02  # m, the swelling at the grip's end
#: m along the grip from the riser, where the hand's design cylinder centres: close to the pan, so the
#: pan's weight hangs on a short lever (a hand further out lets the handle sag out of the wrap)
GRIP_AT = 0.05
BASKET = np.array([0.50, 0.12, TABLE_Z])
BASKET_INNER = np.array([0.12, 0.12, 0.07])
N_CONTENTS = 3
POUR_TIP = 1.2  # rad, the wrist's forward tip (the pan's far rim goes down)
#: m the grip rises over the table before the pour: the tipped pan's far rim clears the basket's wall
POUR_LIFT = 0.40
POUR_REACH = 0.10  # m, from the grip to where the contents leave the tipped pan, along the handle
BOX, CYL = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER
#: handle direction in the pan frame: outwards along -y (towards the right arm)
HANDLE_DIR = np.array([0.0, -1.0, 0.0])
RISER_FOOT = np.array([0.0, -PAN_R - RIM_H * np.tan(FLARE), RIM_H])
GRIP_ROOT = RISER_FOOT + np.array([0.0, -RISER_OUT, HANDLE_Z - RIM_H])


class PourPan(Task):
    name = "pour_pan"
    title = "Pouring from Pan"
    description = "Grasp the handle of the pan and pour its contents into the basket."
    type_ids = {"right": (TYPE,)}  # noqa: RUF012
    time_limit = 16.0

    def build(self, spec: mujoco.MjSpec) -> None:
        pan = add_free_body(spec, "pan")
        dark = [0.15, 0.15, 0.17, 1]
        pan.add_geom(name="pan_floor", type=CYL, size=[PAN_R, PAN_FLOOR, 0], mass=0.6 * PAN_MASS, rgba=dark,
                     condim=4, friction=[0.3, 0.005, 0.0001])
        n = 16
        slant = RIM_H / np.cos(FLARE)  # the rim's flared side, as on real frying pans
        top = PAN_R + RIM_H * np.tan(FLARE)
        for i in range(n):
            a = 2 * np.pi * i / n
            r = PAN_R + 0.5 * slant * np.sin(FLARE)
            q = quat_mul([np.cos(a / 2), 0, 0, np.sin(a / 2)], [np.cos(FLARE / 2), 0, np.sin(FLARE / 2), 0])
            pan.add_geom(type=BOX, size=[0.003, top * np.tan(np.pi / n), slant / 2], mass=0.4 * PAN_MASS / n,
                         rgba=dark, pos=[r * np.cos(a), r * np.sin(a), 0.5 * slant * np.cos(FLARE)], quat=q,
                         friction=[0.5, 0.005, 0.0001])
        # the handle: a metal riser from the rim's top, then a level wooden grip
        pan.add_geom(name="pan_riser", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.008, 0, 0],
                     fromto=[*RISER_FOOT, *GRIP_ROOT], mass=0.03, rgba=dark)
        pan.add_geom(name="pan_handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[HANDLE_R, 0, 0],
                     fromto=[*GRIP_ROOT, *(GRIP_ROOT + GRIP_LEN * HANDLE_DIR)], mass=0.08,
                     rgba=[0.45, 0.28, 0.15, 1], condim=6, friction=[1.0, 0.02, 0.001])
        # the grip swells at its end (as pan handles do): the hand cannot slide off as the pan tips
        pan.add_geom(name="pan_handle_end", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[KNOB_R, 0, 0],
                     pos=GRIP_ROOT + GRIP_LEN * HANDLE_DIR, mass=0.01, rgba=[0.45, 0.28, 0.15, 1], condim=4)
        for i in range(N_CONTENTS):
            item = add_free_body(spec, f"food{i}")
            item.add_geom(type=BOX, size=[0.015, 0.015, 0.012], mass=0.02, rgba=[0.95, 0.8, 0.3, 1],
                          friction=[0.3, 0.005, 0.0001])  # fried food on an oiled pan
        add_basket(spec, "basket", BASKET, BASKET_INNER)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pan = np.array([0.48, -0.14, TABLE_Z + PAN_FLOOR])
        pan[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["pan"] = pan
        self._right = body_subtree_geoms(model, "right/hand_")
        set_free_pose(model, data, "pan", pan)
        for i in range(N_CONTENTS):
            a = 2 * np.pi * i / N_CONTENTS + rng.uniform(-0.3, 0.3)
            set_free_pose(model, data, f"food{i}", pan + np.array([0.04 * np.cos(a), 0.04 * np.sin(a), 0.017]))

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """All the contents at rest in the basket (below its rim), the pan still in the hand above the rim."""
        centre = BASKET + np.array([0, 0, BASKET_INNER[2]])
        rim = BASKET[2] + 2 * BASKET_INNER[2]
        held = touching(model, data, "pan", self._right) and body_pos(model, data, "pan")[2] > rim
        return held and all(at_rest_in(model, data, f"food{i}", centre, BASKET_INNER, self._right)
                            for i in range(N_CONTENTS))

    def solution(self) -> list[Phase]:
        pan = self.layout["pan"]
        grip = pan + GRIP_ROOT + GRIP_AT * HANDLE_DIR
        palm = cylinder_grasp(grip, HANDLE_DIR, TYPE, "right", palm_normal=[0, 0, -1], fingers=[1, 0, 0])
        lift = POUR_LIFT
        # carry: the grip so that the tipped pan's far rim is over the basket's centre
        spot = grip[:2] - POUR_REACH * HANDLE_DIR[:2]
        delta = np.r_[BASKET[:2] - spot, lift]
        held = moved(palm, delta)
        turned = rotated(held, [-POUR_TIP, 0.0, 0.0], about=grip + delta)
        return [
            Phase("above the handle", 2.0, {"right": backed_off(palm, 0.08), "left": PARK_LEFT},
                  {"right": HandGoal(TYPE, 0.0)}, glide=True),
            Phase("fingers past the handle", 1.2, {"right": palm}, glide=True),
            Phase("wrap (three fingers)", 1.2, {}, {"right": HandGoal(TYPE, 1.0)}),
            Phase("lift", 1.5, {"right": moved(palm, [0, 0, lift])}, glide=True),
            Phase("carry over the basket", 2.5, {"right": held}, glide=True),
            Phase("pour", 6.0, {"right": turned}, glide=True),
            Phase("let the contents fall", 1.0, {}),
        ]

