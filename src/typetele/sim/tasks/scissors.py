"""Task 5, use scissors: the left hand closes hinged scissors across a paper strip standing in a clip.

The scissors are shaped around the left LEAP hand's ``scissors_grasp``: the thumb
and index tips each sit in a finger loop (a closed ring, so they carry the
handles both ways), and the pivot is where the two fingertip paths from stretch
to contract are arcs about one point (the perpendicular bisectors of the two
chords meet). The handles are 4-5 cm long and the blades point away from the
handles, along the line where they meet. The blades' closed stop is reached
``DELTA`` per handle before the contract, so the rest of the fingers' travel
presses them shut (it also shifts the closed tool in the hand, by
``CLOSED_IN_DESIGN``, measured in the sim).

The scissors lie open on a stand (a light tool on a smooth top) with the strip (a
2 g paper strip standing upright in a slotted clip beyond the stand's edge)
already between the open blades; they are laid so that, closed in the hand, their
meeting line crosses the strip (the seed shifts them along that line). The hand
puts its thumb and index into the loops from above and closes them. Cutting is
not simulated: the blades do not collide with the strip. Success: the blades are
closed and the line where they meet crosses the strip.

Frames: ``S`` = the scissors' root body (lower blade, thumb loop): origin at the
pivot on the stand's top, z up along the hinge, x along the closed blades.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.control.rotations import quat_from_rotvec, rotate
from typetele.devices.robot import Pose
from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    PARK_RIGHT,
    HandGoal,
    Phase,
    Task,
    add_free_body,
    backed_off,
    hinge_angle,
    set_free_pose,
)

TYPE = "scissors_grasp"
BOX, CYL = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER

#: Fingertips (``tip_<finger>`` sites) of the left LEAP hand in its palm frame at the type's
#: stretch, half-way and contract postures (m), measured in the sim.
TIPS = {
    "thumb": np.array([[-0.0569, -0.0522, -0.1439], [-0.0546, -0.0374, -0.1478], [-0.0526, -0.0220, -0.1493]]),
    "index": np.array([[-0.0016, 0.0006, -0.1384], [-0.0210, 0.0006, -0.1359], [-0.0395, 0.0006, -0.1302]]),
}
STAND_BELOW_PALM = 0.163  # m, the stand's top below the palm (the thumb's lowest link clears it)
DELTA = 0.3  # rad, each handle stops this short of the contract when the blades meet
LOOP_HALF_R, LOOP_HALF_T = 0.015, 0.016  # m, the loops' inner half sizes (radial, tangential)
BLADE_LEN = 0.075  # m
CLOSED_ANGLE = 0.06  # rad, below this the blades have met
STRIP_HALF = np.array([0.0004, 0.010, 0.045])  # m, a 2 cm x 9 cm paper strip (0.8 mm card)
STRIP_AT = 0.045  # m, from the pivot along the blades at the cut
STRIP_Z = 0.005  # m, strip centre above the stand top (it runs from 4 cm below the blades to 5 cm above)
STAND_TOP = TABLE_Z + 0.10  # m
CUT_PIVOT = np.array([0.45, 0.14])  # m, world x-y of the pivot at the cut
CUT_DIR = np.deg2rad(-75.0)  # rad, world yaw of the closed blades at the cut (towards the robot's middle)
#: Where the closed scissors end up in the hand, measured in the sim: S at the closure relative to the
#: design's meeting-line frame (x, y in m, yaw in rad). The blades close DELTA before the contract, so
#: the rest of the fingers' travel presses them shut and shifts the closed tool towards the thumb.
CLOSED_IN_DESIGN = (0.0007, -0.0111, -0.204)
START_JITTER = 0.008  # m, the scissors start this far either way along the blades from the cut


def _angle(v: np.ndarray) -> float:
    return float(np.arctan2(v[1], v[0]))


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _geometry() -> dict[str, float | np.ndarray]:
    """Pivot, handle directions and loop radii from the fingertip paths (left palm frame)."""
    th, ix = TIPS["thumb"][:, :2], TIPS["index"][:, :2]
    # the pivot: on both chords' perpendicular bisectors (equal radius at stretch and contract)
    a = np.stack([th[2] - th[0], ix[2] - ix[0]])
    b = np.array([a[0] @ (th[2] + th[0]) / 2, a[1] @ (ix[2] + ix[0]) / 2])
    pivot = np.linalg.solve(a, b)
    ang = {f: [_angle(p - pivot) for p in TIPS[f][:, :2]] for f in TIPS}
    blades = _wrap((ang["thumb"][2] + ang["index"][2]) / 2 + np.pi)  # meeting line, palm yaw
    beta_t = _wrap(ang["thumb"][2] + DELTA - blades)  # thumb handle in S
    beta_i = _wrap(ang["index"][2] - DELTA - blades)  # index handle in the upper blade's frame at 0
    open_angle = _wrap(ang["thumb"][0] - ang["index"][0]) - _wrap(beta_t - beta_i)
    return {
        "pivot": pivot, "blades": blades, "beta_t": beta_t, "beta_i": beta_i, "open": open_angle,
        "r_t": float(np.mean(np.linalg.norm(th - pivot, axis=1))),
        "r_i": float(np.mean(np.linalg.norm(ix - pivot, axis=1))),
        "root_open": _wrap(ang["thumb"][0] - beta_t),  # S yaw in the palm at the stretch
    }


G = _geometry()


def _yaw(a: float) -> np.ndarray:
    return quat_from_rotvec([0.0, 0.0, a])


def _loop(body: mujoco.MjsBody, centre: np.ndarray, direction: float, height: float, rgba: list[float]) -> None:
    """A closed finger loop (four walls on the stand) around ``centre`` (x-y in the body), radial ``direction``."""
    half_r, half_t, wall = LOOP_HALF_R, LOOP_HALF_T, 0.003  # m, wall: the walls' half thickness
    c, s = np.cos(direction), np.sin(direction)
    radial, tangent = np.array([c, s]), np.array([-s, c])
    quat = _yaw(direction)
    for sign in (-1, 1):
        p = centre + sign * (half_r + wall) * radial
        body.add_geom(type=BOX, size=[wall, half_t + 2 * wall, height / 2], pos=[*p, height / 2], quat=quat,
                      mass=0.004, rgba=rgba, condim=4)
        p = centre + sign * (half_t + wall) * tangent
        body.add_geom(type=BOX, size=[half_r, wall, height / 2], pos=[*p, height / 2], quat=quat, mass=0.004,
                      rgba=rgba, condim=4)


def _handle(body: mujoco.MjsBody, direction: float, radius: float, z: float, rgba: list[float]) -> None:
    """The bar from the pivot to the loop."""
    length = radius - LOOP_HALF_R
    c, s = np.cos(direction), np.sin(direction)
    body.add_geom(type=BOX, size=[length / 2, 0.004, 0.003], pos=[c * length / 2, s * length / 2, z],
                  quat=_yaw(direction), mass=0.006, rgba=rgba)


class Scissors(Task):
    name = "scissors"
    title = "Use Scissors"
    description = "Cut a paper strip with hinged scissors: the left hand closes the blades across the strip."
    type_ids = {"left": (TYPE,)}  # noqa: RUF012  (the strip stands in a clip: the right hand stays parked)
    time_limit = 12.0

    def build(self, spec: mujoco.MjSpec) -> None:
        steel, grip = [0.75, 0.76, 0.8, 1], [0.1, 0.3, 0.75, 1]
        sc = add_free_body(spec, "scissors")  # lower blade and the thumb's loop
        sc.add_geom(name="lower_blade", type=BOX, size=[BLADE_LEN / 2, 0.004, 0.0012],
                    pos=[BLADE_LEN / 2, 0, 0.0012], mass=0.01, rgba=steel)
        sc.add_geom(type=CYL, size=[0.006, 0.003, 0], pos=[0, 0, 0.003], mass=0.002, rgba=steel)
        bt, bi = float(G["beta_t"]), float(G["beta_i"])
        _handle(sc, bt, float(G["r_t"]), 0.003, grip)
        _loop(sc, float(G["r_t"]) * np.array([np.cos(bt), np.sin(bt)]), bt, 0.022, grip)
        upper = sc.add_body(name="upper_blade")
        # opening turns the upper blade (and the index's handle) clockwise seen from above
        upper.add_joint(name="scissors_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, -1],
                        limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[0.0, float(G["open"]) + 0.15],
                        damping=0.002, frictionloss=0.002)
        upper.add_geom(name="upper_blade", type=BOX, size=[BLADE_LEN / 2, 0.004, 0.0012],
                       pos=[BLADE_LEN / 2, 0, 0.0036], mass=0.01, rgba=steel)
        _handle(upper, bi, float(G["r_i"]), 0.0075, grip)
        _loop(upper, float(G["r_i"]) * np.array([np.cos(bi), np.sin(bi)]), bi, 0.03, grip)
        # the stand: a smooth block whose front edge lies just past the pivot at the cut (priority: its
        # friction, not the scissors' default, holds for their contacts)
        stand = spec.worldbody.add_body(name="scissors_stand", pos=[*CUT_PIVOT, TABLE_Z], quat=_yaw(CUT_DIR))
        h = STAND_TOP - TABLE_Z
        stand.add_geom(name="stand_block", type=BOX, size=[0.07, 0.08, h / 2], pos=[-0.055, 0, h / 2],
                       friction=[0.3, 0.005, 0.0001], priority=1, rgba=[0.3, 0.32, 0.35, 1])
        # the clip: a post and a slot that holds the strip upright, well below the blades
        clip = spec.worldbody.add_body(name="clip", pos=[*CUT_PIVOT, TABLE_Z], quat=_yaw(CUT_DIR))
        floor = STAND_TOP + STRIP_Z - STRIP_HALF[2]
        top = STAND_TOP - 0.015
        grey = [0.45, 0.42, 0.4, 1]
        clip.add_geom(type=BOX, size=[0.01, 0.02, (floor - TABLE_Z) / 2], pos=[STRIP_AT, 0, (floor - TABLE_Z) / 2],
                      rgba=grey, contype=3, conaffinity=3)
        jaw_h = (top - floor) / 2
        gap = STRIP_HALF[0] + 0.0004
        for sign in (-1, 1):
            clip.add_geom(type=BOX, size=[0.003, 0.016, jaw_h], pos=[STRIP_AT + sign * (gap + 0.003), 0,
                                                                    floor - TABLE_Z + jaw_h],
                          rgba=grey, contype=3, conaffinity=3)
            clip.add_geom(type=BOX, size=[gap, 0.003, jaw_h], pos=[STRIP_AT, sign * (STRIP_HALF[1] + 0.0035),
                                                                   floor - TABLE_Z + jaw_h],
                          rgba=grey, contype=3, conaffinity=3)
        paper = add_free_body(spec, "paper")
        # collides only with the clip (bit 2): the blades pass through it (cutting is not simulated)
        paper.add_geom(name="paper_strip", type=BOX, size=STRIP_HALF, mass=0.002, rgba=[0.97, 0.97, 0.95, 1],
                       contype=2, conaffinity=2, condim=4)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        d = np.array([np.cos(CUT_DIR), np.sin(CUT_DIR)])
        # where the closed blades should lie: across the strip, shifted along their meeting line
        pivot = CUT_PIVOT + rng.uniform(-START_JITTER, START_JITTER) * d
        cut = Pose(np.array([*pivot, STAND_TOP]), _yaw(CUT_DIR + rng.uniform(-0.05, 0.05)))
        # the scissors lie open where the hand's loops are at the stretch, so that closing lands them there
        x, y, yaw = CLOSED_IN_DESIGN
        start = cut.compose(Pose(np.array([x, y, 0.0]), _yaw(yaw)).inverse())
        sx = rotate(start.quat, np.array([1.0, 0.0, 0.0]))
        start_yaw = float(np.arctan2(sx[1], sx[0]))  # the meeting line's direction at the start
        self.layout["scissors"] = np.array([*start.pos[:2], STAND_TOP, start_yaw])
        set_free_pose(model, data, "scissors", np.array([*start.pos[:2], STAND_TOP + 0.0005]),
                      _yaw(start_yaw + self._root_open_world()))
        data.qpos[model.joint("scissors_hinge").qposadr[0]] = float(G["open"])
        strip = np.array([*(CUT_PIVOT + STRIP_AT * d), STAND_TOP + STRIP_Z])
        self.layout["strip"] = strip
        set_free_pose(model, data, "paper", strip, _yaw(CUT_DIR))

    @staticmethod
    def _root_open_world() -> float:
        """S's yaw relative to the meeting line when the scissors are open at the stretch."""
        return float(G["root_open"]) - float(G["blades"])

    def palm_for(self, world_T_s: Pose) -> Pose:
        """``world_T_palm`` with the fingertips in the loops, S being the meeting-line frame ``world_T_s``."""
        palm_T_s = Pose(np.array([*G["pivot"], -STAND_BELOW_PALM]), _yaw(float(G["blades"])))
        return world_T_s.compose(palm_T_s.inverse())

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        if hinge_angle(model, data, "scissors_hinge") > CLOSED_ANGLE:
            return False
        # the line where the blades meet (S's x axis, at the blades' height) must cross the strip
        sid, pid = model.body("scissors").id, model.body("paper").id
        strip_rot = data.xmat[pid].reshape(3, 3)
        s_rot = data.xmat[sid].reshape(3, 3)
        pivot = data.xpos[sid] + s_rot[:, 2] * 0.0025
        along = s_rot[:, 0]
        # where the meeting line meets the strip's mid-plane
        normal = strip_rot[:, 0]
        denom = float(along @ normal)
        if abs(denom) < 0.3:
            return False
        t = float((data.xpos[pid] - pivot) @ normal) / denom
        local = strip_rot.T @ (pivot + t * along - data.xpos[pid])
        return bool(0.01 < t < BLADE_LEN and abs(local[1]) < STRIP_HALF[1] and abs(local[2]) < STRIP_HALF[2])

    def solution(self) -> list[Phase]:
        x, y, z, yaw = self.layout["scissors"]
        start = self.palm_for(Pose(np.array([x, y, z]), _yaw(yaw)))
        return [
            Phase("above the loops", 2.0, {"left": backed_off(start, 0.06), "right": PARK_RIGHT},
                  {"left": HandGoal(TYPE, 0.0)}),
            Phase("thumb and index into the loops", 1.2, {"left": start}),
            Phase("close the blades (cut)", 1.5, {}, {"left": HandGoal(TYPE, 1.0)}),
            Phase("hold", 0.5, {}),
        ]
