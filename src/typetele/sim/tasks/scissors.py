"""Task 5, use scissors: the right hand holds a paper strip, the left hand cuts it through in one cut.

The scissors are shaped around the left LEAP hand's ``scissors_grasp``: the thumb
and index tips each sit in a finger loop (a closed ring, so they carry the
handles both ways), and the pivot is where the two fingertip paths from stretch
to contract are arcs about one point (the perpendicular bisectors of the two
chords meet). The handles are 4-5 cm long and the blades point away from the
handles, along the line where they meet. The blades meet ``DELTA`` per handle
before the contract (at about 64 % of the closure), so the rest of the fingers'
travel presses them shut.

The scissors hang open on a pin through their pivot (a rack over the strip's clip),
blades down, the hinge level: their loops face the left hand, which comes from the
side, its palm facing the rack (the hinge runs along the palm's normal), slides its
thumb and index tips into the loops and works the blades. The right hand has taken
the strip (a 19 cm card strip standing in a clip under the rack) between its index
and middle fingers (``finger_clamp``), lifted it out of the clip into the open blades
and holds it there, level; the left hand closes the blades across it. (The left hand
does not carry the scissors: hung on two LEAP fingertips in their loops they swing
and slip off in this simulation, so the pin holds them, as a rack's peg would.)

Cutting: the strip is a chain of segments held together by weld constraints. The
blades pass through the paper (they do not collide with it); when a close of the
blades (from at least half open to shut) ends with a joint of the chain on the
blades' plane and the strip's whole height at that joint between the blades, that
weld is switched off and the piece beyond it falls. A close that catches only part
of the strip's height notches it: a strip notched first is not cut "in one cut".
Success: the strip severed in one cut, the cut piece fallen away, the rest of the
strip still in the right hand and the left hand on the scissors.

Frames: ``S`` = the scissors' root body (lower blade, thumb loop): origin at the
pivot, z along the hinge, x along the closed blades.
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
    add_free_body,
    backed_off,
    body_subtree_geoms,
    frame,
    hinge_angle,
    moved,
    palm_down,
    set_free_pose,
    touching,
)

TYPE = "scissors_grasp"
HOLD = "finger_clamp"
BOX, CYL = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER

#: Fingertips (``tip_<finger>`` sites) of the left LEAP hand in its palm frame at the type's
#: stretch, half-way and contract postures (m), measured in the sim.
TIPS = {
    "thumb": np.array([[-0.0569, -0.0522, -0.1439], [-0.0546, -0.0374, -0.1478], [-0.0526, -0.0220, -0.1493]]),
    "index": np.array([[-0.0016, 0.0006, -0.1384], [-0.0210, 0.0006, -0.1359], [-0.0395, 0.0006, -0.1302]]),
}
PIVOT_BELOW_PALM = 0.163  # m, the scissors' plane along the palm's normal from the palm
DELTA = 0.3  # rad, each handle stops this short of the contract when the blades meet
INSERT = 0.01  # m the tips go into the loops past the design's depth
LOOP_HALF_R, LOOP_HALF_T = 0.015, 0.016  # m, the loops' inner half sizes (radial, tangential)
INSERT_CLOSURE = 0.0  # the closure at which the tips go into the loops of the open scissors (the stretch)
#: m, the loops' depth along the hinge (thumb, index): short rings about the fingertips' ends (which lie 1-2 cm
#: from the scissors' plane), so that a closing finger's tilting last link does not catch on a ring's rim
LOOP_DEPTH = {"thumb": 0.014, "index": 0.017}
BLADE_LEN = 0.075  # m
BLADE_MID = 0.0024  # m, the plane where the blades meet, along S z
CLOSED_ANGLE = 0.06  # rad, below this the blades have met
#: the strip: a 3 mm card strip (the clamp's design card is 1.6 mm: the fingers stop short of their contract
#: on it and press), 2.4 cm tall and 19 cm long: a 9 cm piece the right hand holds, five 2 cm pieces
STRIP_T, STRIP_H = 0.003, 0.024  # m, thickness and height
HELD_LEN, SEG_LEN, N_SEG = 0.09, 0.02, 5  # m, m, the pieces beyond the held one
STRIP_MASS = 0.0007  # kg per 10 cm (300 g/m2 card)
#: the strip in the right palm (``finger_clamp``'s design card): its near end, its side offset and height, m
STRIP_IN_PALM = np.array([0.055, -0.0276, -0.034])
CUT_JOINT = 2  # the scripted cut: joint i joins piece i to piece i + 1; joint 2 is 6 cm beyond the fingertips
CUT_TOL = SEG_LEN / 2  # m, a joint this close to the blades' plane is the one a close cuts
#: m, and it is between the closed blades when this close to their line (the blades are 8 mm wide; closing,
#: they draw a thin strip near their line in between them)
BETWEEN = 0.02
PIVOT_ABOVE_STRIP = 0.035  # m, the pivot over the strip's middle at the cut (the strip lies 2-5 cm along the blades)
FALLEN = 0.03  # m, success: the cut piece this far from where it was joined
CLIP_H = 0.06  # m, the clip's base: the strip stands on it, the right hand's fingers clear the table
#: m from the strip's near end to where the clip's base begins: past the right hand's fingertips, short of
#: the strip's middle (so that the strip standing on it does not tip over its edge)
CLIP_FROM = 0.078
CLIP = np.array([0.45, -0.02])  # m, nominal world x-y of the strip's near end
STRIP_UP = 0.15  # m the right hand lifts the strip out of the clip
JITTER = 0.01  # m, the strip's and the rack's places vary this much either way
RACK_JITTER = 0.005  # m, the rack's pin (and the scissors) vary this much either way about their place over the clip
PIN_SPRING, PIN_FRICTION = 0.05, 0.01  # N m / rad, N m: the pin holds the hanging scissors at rest
PIN_PLAY = 100.0  # N/m, the pin's play in the pivot (the scissors' weight sags it by 6 mm)
HINGE_FRICTION = 0.006  # N m: the blades stay as they are left (gravity does not close the open V)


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
    return np.array([np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)])


def _loop(body: mujoco.MjsBody, centre: np.ndarray, direction: float, height: float, rgba: list[float]) -> None:
    """A closed finger loop (four walls) around ``centre`` (x-y in the body), radial ``direction``."""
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


def scissors_upright(pivot: np.ndarray) -> Pose:
    """``world_T_S`` of closed scissors with their pivot at ``pivot``, blades pointing down, hinge along world +y."""
    return frame(x=[0.0, 0.0, -1.0], z=[0.0, 1.0, 0.0], pos=pivot)


def palm_for(world_T_s: Pose) -> Pose:
    """``world_T_palm`` of the left hand holding the scissors whose closed blades' frame would be ``world_T_s``.

    The palm is the same open or closed: closing turns the blades about the pivot, which stays put.
    """
    palm_T_s = Pose(np.array([*G["pivot"], -PIVOT_BELOW_PALM]), _yaw(float(G["blades"])))
    return world_T_s.compose(palm_T_s.inverse())


def open_scissors(world_T_s: Pose) -> Pose:
    """``world_T_S`` of the root of the scissors opened at the stretch, held by the palm of :func:`palm_for`.

    Open, the root (and the thumb's loop) is turned from the closed blades' line by the stretch's angle; the
    upper blade, at the hinge's ``G["open"]``, lies about as far the other way: the open blades make a V.
    """
    palm_T_root = Pose(np.array([*G["pivot"], -PIVOT_BELOW_PALM]), _yaw(float(G["root_open"])))
    return palm_for(world_T_s).compose(palm_T_root)


def strip_palm(near_end: np.ndarray) -> Pose:
    """``world_T_palm`` of the right hand holding the strip whose near end's mid-point is ``near_end``.

    Palm down, fingers along world +y: the strip runs along the fingers, its faces
    towards the index and the middle finger.
    """
    palm = palm_down(np.zeros(3), yaw=np.pi / 2)
    offset = np.array([STRIP_IN_PALM[0], STRIP_IN_PALM[1], STRIP_IN_PALM[2]])
    return Pose(np.asarray(near_end) - np.asarray(palm.compose(Pose(offset, [1, 0, 0, 0])).pos), palm.quat)


class Scissors(Task):
    name = "scissors"
    title = "Use Scissors"
    description = "The right hand holds the paper strip while the left hand cuts it into two pieces with the scissors."
    type_ids = {"left": (TYPE,), "right": (HOLD,)}  # noqa: RUF012
    time_limit = 9.0

    def build(self, spec: mujoco.MjSpec) -> None:
        steel, grip = [0.75, 0.76, 0.8, 1], [0.1, 0.3, 0.75, 1]
        # the blades pass through the paper: contype 4 (the paper's conaffinity is 1), conaffinity 1
        blade = {"contype": 4, "conaffinity": 1}
        rack = spec.worldbody.add_body(name="scissors_rack", mocap=True)  # the pin, placed at each reset
        rack.add_geom(type=CYL, size=[0.004, 0.03, 0], pos=[0, 0, -0.03], rgba=[0.3, 0.32, 0.35, 1], contype=0,
                      conaffinity=0)
        sc = rack.add_body(name="scissors")  # lower blade and the thumb's loop, hung on the pin
        # the pin sits loose in the pivot (two sprung slides in the scissors' plane): closing, the fingertips'
        # paths are not quite arcs about one point, and a tight pin would jam them
        for i, axis in enumerate(([1, 0, 0], [0, 1, 0])):
            sc.add_joint(name=f"scissors_play{i}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, stiffness=PIN_PLAY,
                         damping=0.5)
        sc.add_joint(name="scissors_pin", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], stiffness=PIN_SPRING,
                     frictionloss=PIN_FRICTION, damping=0.002)
        sc.add_geom(name="lower_blade", type=BOX, size=[BLADE_LEN / 2, 0.004, 0.0012],
                    pos=[BLADE_LEN / 2, 0, 0.0012], mass=0.01, rgba=steel, **blade)
        sc.add_geom(type=CYL, size=[0.006, 0.003, 0], pos=[0, 0, 0.003], mass=0.002, rgba=steel, **blade)
        bt, bi = float(G["beta_t"]), float(G["beta_i"])
        _handle(sc, bt, float(G["r_t"]), 0.003, grip)
        _loop(sc, float(G["r_t"]) * np.array([np.cos(bt), np.sin(bt)]), bt, LOOP_DEPTH["thumb"], grip)
        upper = sc.add_body(name="upper_blade")
        # opening turns the upper blade (and the index's handle) clockwise about S z
        upper.add_joint(name="scissors_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, -1],
                        limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[0.0, float(G["open"])],
                        damping=0.002, frictionloss=HINGE_FRICTION)
        upper.add_geom(name="upper_blade", type=BOX, size=[BLADE_LEN / 2, 0.004, 0.0012],
                       pos=[BLADE_LEN / 2, 0, 0.0036], mass=0.01, rgba=steel, **blade)
        _handle(upper, bi, float(G["r_i"]), 0.0075, grip)
        _loop(upper, float(G["r_i"]) * np.array([np.cos(bi), np.sin(bi)]), bi, LOOP_DEPTH["index"], grip)
        grey = [0.3, 0.32, 0.35, 1]
        # the strip: a chain of welded pieces along its x (their faces along y); it collides with the
        # hands, the clip and the table (contype 2 meets their conaffinity 1) but not with the blades
        # (contype 4 meets its conaffinity 1 only) nor with itself
        # (priority: its friction wins, with a torsional friction of a pad-sized patch: 3 cm, so that a pinch
        # holds the strip level against its weight's turn)
        paper = {"contype": 2, "conaffinity": 1, "condim": 4, "rgba": [0.97, 0.97, 0.95, 1], "priority": 1,
                 "friction": [1.2, 0.03, 0.001]}
        lengths = [HELD_LEN] + [SEG_LEN] * N_SEG
        start = 0.0
        for i, length in enumerate(lengths):
            piece = add_free_body(spec, f"strip{i}", pos=[start + length / 2, 0, 0])
            piece.add_geom(name=f"strip{i}_geom", type=BOX, size=[length / 2, STRIP_T / 2, STRIP_H / 2],
                           mass=STRIP_MASS * length / 0.1, **paper)
            start += length
        for i in range(N_SEG):
            weld = spec.add_equality(name=f"strip_joint{i}", type=mujoco.mjtEq.mjEQ_WELD, name1=f"strip{i}",
                                     name2=f"strip{i + 1}", objtype=mujoco.mjtObj.mjOBJ_BODY, solref=[0.005, 1.0])
            # anchor at piece i + 1's origin; its pose in piece i: end to end along x; torque scale 1
            data = np.zeros(len(weld.data))
            data[3:11] = [(lengths[i] + lengths[i + 1]) / 2, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
            weld.data = data
        # the clip: a block the strip's far part stands on, two low jaws on either face of its far end
        clip = add_free_body(spec, "clip")
        base = HELD_LEN + N_SEG * SEG_LEN - CLIP_FROM  # its length along the strip
        clip.add_geom(type=BOX, size=[base / 2, 0.02, CLIP_H / 2], pos=[0, 0, CLIP_H / 2], mass=0.5, rgba=grey)
        gap = STRIP_T / 2 + 0.001
        jaws = 2 * SEG_LEN
        for sy in (-1, 1):
            clip.add_geom(type=BOX, size=[jaws / 2, 0.003, 0.002], pos=[base / 2 - jaws / 2, sy * (gap + 0.003),
                                                                        CLIP_H + 0.002], mass=0.02, rgba=grey)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        near = np.r_[CLIP + rng.uniform(-JITTER, JITTER, 2), TABLE_Z + CLIP_H + STRIP_H / 2 + 0.0005]
        self.layout["strip"] = near
        along = _yaw(np.pi / 2)  # the strip's x along world +y
        start = 0.0
        for i, length in enumerate([HELD_LEN] + [SEG_LEN] * N_SEG):
            set_free_pose(model, data, f"strip{i}", near + np.array([0.0, start + length / 2, 0.0]), along)
            start += length
        base = HELD_LEN + N_SEG * SEG_LEN - CLIP_FROM
        clip_y = near[1] + CLIP_FROM + base / 2
        set_free_pose(model, data, "clip", np.array([near[0], clip_y, TABLE_Z]), along)
        # the pin over the clip, where the lifted strip's cut joint will be
        pivot = near + np.array([0.0, HELD_LEN + CUT_JOINT * SEG_LEN - BLADE_MID, STRIP_UP + PIVOT_ABOVE_STRIP])
        pivot[:2] += rng.uniform(-RACK_JITTER, RACK_JITTER, 2)
        self.layout["scissors"] = pivot
        root = open_scissors(scissors_upright(pivot))
        mocap = model.body_mocapid[model.body("scissors_rack").id]
        data.mocap_pos[mocap], data.mocap_quat[mocap] = root.pos, root.quat
        for joint in ("scissors_pin", "scissors_play0", "scissors_play1"):
            data.qpos[model.joint(joint).qposadr[0]] = 0.0
        data.qpos[model.joint("scissors_hinge").qposadr[0]] = float(G["open"])
        self._joints = [model.equality(f"strip_joint{i}").id for i in range(N_SEG)]
        self._left = body_subtree_geoms(model, "left/hand_")
        self._right = body_subtree_geoms(model, "right/hand_")
        self._opened, self._strokes = False, 0
        self.cut_joint: int | None = None  # which weld the cut switched off
        self.notched = False

    # ---------------------------------------------------------------- the cut
    def _joint_line(self, model: mujoco.MjModel, data: mujoco.MjData, i: int) -> tuple[np.ndarray, np.ndarray]:
        """The strip's top and bottom points (3,) m at joint ``i`` (the far end of piece ``i``), world frame."""
        bid = model.body(f"strip{i}").id
        rot = data.xmat[bid].reshape(3, 3)
        length = HELD_LEN if i == 0 else SEG_LEN
        end = data.xpos[bid] + rot[:, 0] * length / 2
        return end + rot[:, 2] * STRIP_H / 2, end - rot[:, 2] * STRIP_H / 2

    def blades_on_strip(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int | None, float]:
        """The joint nearest the blades' plane (within ``CUT_TOL``) and the share of its height between the blades."""
        sid = model.body("scissors").id
        rot, pivot = data.xmat[sid].reshape(3, 3), data.xpos[sid]
        best, best_share, best_off = None, 0.0, CUT_TOL
        for i in range(N_SEG):
            if data.eq_active[self._joints[i]] == 0:
                continue
            ends = [rot.T @ (p - pivot) for p in self._joint_line(model, data, i)]
            off = abs(np.mean([e[2] for e in ends]) - BLADE_MID)
            if off >= best_off:
                continue
            pts = np.linspace(ends[0], ends[1], 9)
            between = (pts[:, 0] > 0.005) & (pts[:, 0] < BLADE_LEN) & (np.abs(pts[:, 1]) < BETWEEN)
            best, best_share, best_off = i, float(np.mean(between)), off
        return best, best_share

    def tick(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """A close of the blades across the strip cuts it (switches a weld off), or notches it."""
        angle = hinge_angle(model, data, "scissors_hinge")
        if angle > 0.5 * float(G["open"]):
            self._opened = True
        if not (self._opened and angle < CLOSED_ANGLE):
            return
        self._opened = False
        self._strokes += 1
        joint, share = self.blades_on_strip(model, data)
        if joint is None or share == 0.0:
            return
        if share >= 1.0 and self.cut_joint is None:
            data.eq_active[self._joints[joint]] = 0
            self.cut_joint = joint
        elif self.cut_joint is None:
            self.notched = True

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """The strip severed in one cut, its piece fallen away, the rest in the right hand, the left on the scissors."""
        if self.cut_joint is None or self.notched:
            return False
        j = self.cut_joint
        end = np.mean(self._joint_line(model, data, j), axis=0)  # where the held part ends
        piece = model.body(f"strip{j + 1}").id
        start = data.xpos[piece] - data.xmat[piece].reshape(3, 3)[:, 0] * SEG_LEN / 2  # where the cut piece began
        fallen = float(np.linalg.norm(start - end)) > FALLEN
        held = touching(model, data, "strip0", self._right)
        worked = touching(model, data, "scissors", self._left) or touching(model, data, "upper_blade", self._left)
        return bool(fallen and held and worked)

    # ---------------------------------------------------------------- the scripted cut
    def solution(self) -> list[Phase]:
        near = self.layout["strip"]
        take = strip_palm(near)
        held = moved(take, [0.0, 0.0, STRIP_UP])
        in_rack = moved(palm_for(scissors_upright(self.layout["scissors"])), [0.0, -INSERT, 0.0])
        beside = backed_off(in_rack, 0.08)
        return [
            Phase("right above the strip, left beside the scissors", 2.0,
                  {"right": moved(take, [0.0, 0.0, 0.06]), "left": moved(beside, [0.0, 0.0, 0.1])},
                  {"right": HandGoal(HOLD, 0.0), "left": HandGoal(TYPE, INSERT_CLOSURE)}),
            Phase("right fingers either side of the strip, left level with the loops", 1.0,
                  {"right": take, "left": beside}),
            Phase("right clamps the strip (index, middle), left tips into the loops", 1.0, {"left": in_rack},
                  {"right": HandGoal(HOLD, 1.0)}),
            Phase("right lifts the strip into the open blades", 1.5, {"right": held}),
            Phase("cut (close the blades)", 1.0, {}, {"left": HandGoal(TYPE, 1.0)}),
            Phase("hold", 0.8, {}),
        ]
