"""Task 7, use a heavy kettle: a watering kettle filled with water, lifted by its top handle and poured into a bowl.

The kettle is hollow: a floor, a ring wall and a closed top, 24 droplets of water
(:mod:`~typetele.sim.tasks.water`, 0.6 kg) on its floor, 1.6 kg in all. As on a
watering can, the spout is a channel that leaves the front wall at the floor and
rises gently forwards; the water stays in while the kettle is upright and runs out
of the spout once the kettle tips forwards past the spout's rise. The top handle
runs over the top from back to spout, so tipping the spout down is a turn of the
wrist about the fingers (``three_finger_load_bearing_wrap`` carries the weight),
and the handle's length in the hand resists it.

Success: water poured (at least ``POURED`` droplets in the bowl) while the kettle is
still in the hand, off the table.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.control.rotations import quat_from_rotvec, rotate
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
    cylinder_grasp,
    moved,
    rotated,
    set_free_pose,
    touching,
)
from typetele.sim.tasks.water import Water, floor_grid

TYPE = "three_finger_load_bearing_wrap"
KETTLE_MASS = 1.6  # kg, filled with water
WATER = Water("water", 24, radius=0.009, mass=0.025)  # 0.6 kg of it
BODY_R, BODY_HALF = 0.085, 0.07  # m, the body's outer radius and half height
SHELL_T = 0.004  # m, the sheet metal
N_WALL = 16  # the ring wall's panels (the one facing the spout, -y, has the spout's opening at its foot)
HANDLE_R = 0.012  # m, a 2.4 cm grip
POST_FRONT, POST_BACK = 0.10, 0.19  # m from the grip point to the handle's posts
HANDLE_Z = BODY_HALF + 0.09  # m above the body centre: room for the wrapped fingers
SPOUT_RISE = np.radians(25)  # the spout channel's rise from the horizontal
SPOUT_LEN = 0.13  # m
SPOUT_W, SPOUT_H = 0.03, 0.03  # m, the channel's inner width and height
BOWL = np.array([0.50, -0.40, TABLE_Z])
BOWL_R, BOWL_WALL_H = 0.09, 0.06  # m
POURED = 6  # droplets in the bowl that make a pour
POUR_TILT = 0.75  # rad the wrist turns to pour: the spout then runs downhill
#: where the wrist aims beyond the rigid-grasp prediction: the handle settles at the back of the
#: finger hook and the kettle swings back as it tips, m (tuned on seeds 0-99)
POUR_AIM = np.array([0.08, 0.05, 0.0])
CYL, BOX = mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_BOX


def _spout_frame() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The spout channel's floor start (at the body's floor, inside the front wall), axis and up, kettle frame."""
    axis = np.array([0.0, -np.cos(SPOUT_RISE), np.sin(SPOUT_RISE)])
    up = np.array([0.0, np.sin(SPOUT_RISE), np.cos(SPOUT_RISE)])
    start = np.array([0.0, -BODY_R + SHELL_T, -BODY_HALF + 2 * SHELL_T])
    return start, axis, up


def spout_tip() -> np.ndarray:
    """Where the water leaves the spout (the channel floor's far end), kettle frame, m."""
    start, axis, _ = _spout_frame()
    return start + SPOUT_LEN * axis


class Kettle(Task):
    name = "kettle"
    title = "Use a Heavy Kettle"
    description = "Grasp the watering kettle, lift it and pour its water into the bowl."
    type_ids = {"right": (TYPE,)}  # noqa: RUF012
    time_limit = 17.0

    def build(self, spec: mujoco.MjSpec) -> None:
        k = add_free_body(spec, "kettle")
        metal, black = [0.7, 0.72, 0.75, 1], [0.1, 0.1, 0.1, 1]
        shell = KETTLE_MASS - WATER.count * WATER.mass - 0.2  # kg of sheet metal (the handle and spout: 0.2 kg)
        k.add_geom(name="kettle_floor", type=CYL, size=[BODY_R, SHELL_T, 0], pos=[0, 0, -BODY_HALF + SHELL_T],
                   mass=0.3 * shell, rgba=metal, condim=4)
        k.add_geom(name="kettle_top", type=CYL, size=[BODY_R, SHELL_T / 2, 0], pos=[0, 0, BODY_HALF - SHELL_T / 2],
                   mass=0.2 * shell, rgba=metal)
        half_w = BODY_R * np.tan(np.pi / N_WALL)
        opening = SPOUT_H + 3 * SHELL_T  # m, the height of the spout's opening in the front panel
        for i in range(N_WALL):
            a = 2 * np.pi * i / N_WALL
            c, s = np.cos(a), np.sin(a)
            quat = [np.cos(a / 2), 0, 0, np.sin(a / 2)]
            low = -BODY_HALF + (opening if i == 3 * N_WALL // 4 else 0.0)  # the panel facing -y
            k.add_geom(type=BOX, size=[SHELL_T / 2, half_w, (BODY_HALF - low) / 2], quat=quat,
                       pos=[(BODY_R - SHELL_T / 2) * c, (BODY_R - SHELL_T / 2) * s, (BODY_HALF + low) / 2],
                       mass=0.5 * shell / N_WALL, rgba=metal, condim=4)
        # the spout: an open-ended square channel (floor, sides, roof) from the opening, rising forwards
        start, axis, up = _spout_frame()
        quat = quat_from_rotvec([-SPOUT_RISE, 0.0, 0.0])  # its y axis along -axis, z along up
        mid = start + axis * SPOUT_LEN / 2
        plates = [(up * -SHELL_T / 2, [SPOUT_W / 2 + SHELL_T, SPOUT_LEN / 2, SHELL_T / 2]),
                  (up * (SPOUT_H + SHELL_T / 2), [SPOUT_W / 2 + SHELL_T, SPOUT_LEN / 2, SHELL_T / 2])]
        plates += [(up * SPOUT_H / 2 + np.array([sx * (SPOUT_W + SHELL_T) / 2, 0, 0]),
                    [SHELL_T / 2, SPOUT_LEN / 2, SPOUT_H / 2]) for sx in (-1, 1)]
        for offset, size in plates:
            k.add_geom(type=BOX, size=size, pos=mid + offset, quat=quat, mass=0.1 / 4, rgba=metal, condim=4)
        k.add_site(name="spout_tip", pos=spout_tip(), size=[0.005, 0, 0])
        # the top handle along the kettle's y, gripped above the body's centre; its front post stands
        # just past the ring finger (it stops the handle sliding through the hand as the kettle
        # tips forward), its back post well past the thumb
        k.add_geom(name="kettle_handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[HANDLE_R, 0, 0],
                   fromto=[0, -POST_FRONT, HANDLE_Z, 0, POST_BACK, HANDLE_Z], mass=0.05, rgba=black, condim=6,
                   friction=[1.0, 0.02, 0.001])
        k.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.009, 0, 0], mass=0.025, rgba=black,
                   fromto=[0, -POST_FRONT, HANDLE_Z, 0, -POST_FRONT, BODY_HALF])
        k.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.009, 0, 0], mass=0.025, rgba=black,
                   fromto=[0, POST_BACK, HANDLE_Z, 0, BODY_R - 0.02, BODY_HALF])
        WATER.build(spec)
        bowl = spec.worldbody.add_body(name="bowl", pos=BOWL)
        bowl.add_geom(type=CYL, size=[BOWL_R, 0.004, 0], pos=[0, 0, 0.004], rgba=[0.9, 0.9, 0.85, 1])
        for i in range(12):
            a = 2 * np.pi * i / 12
            bowl.add_geom(type=BOX, size=[0.004, BOWL_R * np.tan(np.pi / 12), BOWL_WALL_H / 2],
                          pos=[BOWL_R * np.cos(a), BOWL_R * np.sin(a), BOWL_WALL_H / 2],
                          quat=[np.cos(a / 2), 0, 0, np.sin(a / 2)], rgba=[0.9, 0.9, 0.85, 1])

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = np.array([0.46, -0.06, TABLE_Z + BODY_HALF])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["kettle"] = pos
        set_free_pose(model, data, "kettle", pos)
        WATER.bind(model)
        floor = pos[2] - BODY_HALF + 2 * SHELL_T + WATER.radius + 0.001
        grid = floor_grid(WATER.count, BODY_R - SHELL_T - WATER.radius - 0.004, 2 * WATER.radius + 0.002)
        WATER.place(data, np.column_stack([grid + pos[:2], np.full(WATER.count, floor)]))
        self._right = body_subtree_geoms(model, "right/hand_")
        self._table = np.array([model.geom("table_top").id])

    def water_in_bowl(self, data: mujoco.MjData) -> int:
        """Droplets inside the bowl (within its wall, below its rim)."""
        return WATER.count_in_cylinder(data, BOWL, BOWL_R - 0.004, BOWL[2], BOWL[2] + BOWL_WALL_H)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """At least ``POURED`` droplets in the bowl, the kettle still held by the right hand off the table."""
        held = (touching(model, data, "kettle", self._right) and not touching(model, data, "kettle", self._table)
                and body_pos(model, data, "kettle")[2] > self.layout["kettle"][2] + 0.03)
        return held and self.water_in_bowl(data) >= POURED

    def solution(self) -> list[Phase]:
        kettle = self.layout["kettle"]
        handle = kettle + np.array([0, 0, HANDLE_Z])
        palm = cylinder_grasp(handle, [0, 1, 0], TYPE, "right", palm_normal=[0, 0, -1], fingers=[1, 0, 0])
        lift = 0.2
        # carry so that, after the pour turn about the handle, the spout tip is over the bowl
        spout = kettle + spout_tip() + np.array([0, 0, lift])
        turned = rotated(moved(palm, [0, 0, lift]), [POUR_TILT, 0, 0], about=handle + np.array([0, 0, lift]))
        tip_turned = handle + np.array([0, 0, lift]) + rotate(quat_from_rotvec([POUR_TILT, 0, 0]),
                                                               spout - handle - np.array([0, 0, lift]))
        shift = np.r_[BOWL[:2] - tip_turned[:2], 0.0] + POUR_AIM
        hold = moved(moved(palm, [0, 0, lift]), shift)
        return [
            Phase("above the handle", 2.0, {"right": backed_off(palm, 0.08), "left": PARK_LEFT},
                  {"right": HandGoal(TYPE, 0.0)}),
            Phase("fingers past the handle", 1.2, {"right": palm}),
            Phase("wrap (three fingers)", 1.2, {}, {"right": HandGoal(TYPE, 1.0)}),
            Phase("lift", 2.0, {"right": moved(palm, [0, 0, lift])}),
            Phase("carry over the bowl", 2.5, {"right": hold}),
            Phase("pour", 3.0, {"right": moved(turned, shift)}),
            Phase("hold the pour", 1.5, {}),
        ]
