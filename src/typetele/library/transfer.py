"""Derive a type's postures for another robot hand from its LEAP design.

Each LEAP posture is read as contact targets: its fingertip positions in the LEAP
palm frame. They move to the target hand through a *knuckle frame* that both hands
define the same way from their own open geometry (origin at the index/middle/ring
knuckles, x along the open fingers, y from the ring towards the index knuckle,
z = x × y) and are scaled by the ratio of the hands' finger lengths. Fingers map by
name; a fifth (little) finger follows the ring target, offset by the target hand's
own ring-to-little knuckle spacing. The target hand's joints are then solved by
damped least squares in *reduced coordinates*: only the joints of its fingers move
(a wrist stays at 0), and a joint coupled to another by an equality constraint (the
Inspire's mimic joints) is never free, it follows its leader by the model's
multiplier and offset.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.errors import KinematicsError, UnknownNameError
from typetele.robots.fingers import Finger, Side
from typetele.robots.hands import HANDS, HandModel, load_hand

if TYPE_CHECKING:
    from typetele.library.transfer_fit import FitResult

FloatArray = npt.NDArray[np.float64]

SOURCE_FAMILY = "leap"
FRAME_FINGERS: tuple[Finger, ...] = ("index", "middle", "ring")
TRANSFER_HANDS: tuple[str, ...] = tuple(n for n, s in HANDS.items() if s.family != SOURCE_FAMILY)
IK_TOLERANCE = 1e-4  # m: stop when every fingertip is this close
IK_ITERATIONS = 300
IK_DAMPING = 1e-4
CLOSING_ROUNDS = 4
MAX_CLOSING = 0.025  # m: a fingertip target moves at most this far onto its object
BACK_OFF_FRACTIONS = (0.95, 0.9, 0.85, 0.8, 0.7, 0.6, 0.5)  # of the stretch-to-contract target path


# --------------------------------------------------------------------------- joint coupling


@dataclass(frozen=True, eq=False)
class JointCoupling:
    """Joint vector as an affine function of the free (actuated) joints: ``q = A u + b``.

    Attributes:
        free: (k,) indices into the joint vector of the joints the solver moves.
        A: (n_joints, k) dq/du; a coupled (mimic) joint has its leader's multiplier.
        b: (n_joints,) rad; offsets of coupled joints, 0 elsewhere (locked joints stay at 0).
        u_limits: (k, 2) rad bounds of ``u`` keeping every joint, leader and followers, in range.
        followers: follower joint index -> (leader joint index, offset rad, multiplier).
    """

    free: npt.NDArray[np.int64]
    A: FloatArray
    b: FloatArray
    u_limits: FloatArray
    followers: dict[int, tuple[int, float, float]] = field(default_factory=dict)

    def joints(self, u: FloatArray) -> FloatArray:
        """(n_joints,) rad from (k,) free joint angles."""
        return self.A @ u + self.b

    def free_part(self, q: FloatArray) -> FloatArray:
        """(k,) free joint angles of a full vector, clipped to their bounds."""
        return np.clip(q[self.free], self.u_limits[:, 0], self.u_limits[:, 1])


def joint_coupling(hand: HandModel) -> JointCoupling:
    """The :class:`JointCoupling` of ``hand``: its finger joints free, joint equalities honoured.

    A MuJoCo joint equality ``q1 = c0 + c1 q2`` (what a URDF ``mimic`` compiles to) makes
    joint 1 follow joint 2. Higher polynomial terms are refused.
    """
    model = hand.model
    name_to_index = {name: i for i, name in enumerate(hand.joint_names)}
    followers: dict[int, tuple[int, float, float]] = {}
    for e in range(model.neq):
        if model.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
            continue
        data = model.eq_data[e]
        if np.any(np.abs(data[2:5]) > 1e-12):
            raise KinematicsError(f"{hand.name}: joint equality {e} is not linear ({data[:5].tolist()})")
        follower = name_to_index[model.joint(model.eq_obj1id[e]).name]
        leader = name_to_index[model.joint(model.eq_obj2id[e]).name]
        followers[follower] = (leader, float(data[0]), float(data[1]))
    finger_joints = sorted({j for joints in hand.finger_joints.values() for j in joints})
    free = np.array([j for j in finger_joints if j not in followers], dtype=np.int64)
    column = {int(j): c for c, j in enumerate(free)}
    n, k = hand.n_joints, len(free)
    A, b = np.zeros((n, k)), np.zeros(n)
    limits = hand.joint_limits
    u_limits = limits[free].copy()
    for j in free:
        A[j, column[int(j)]] = 1.0
    for follower, (leader, offset, multiplier) in followers.items():
        if leader not in column:
            raise KinematicsError(f"{hand.name}: {hand.joint_names[follower]} follows a joint that is not free")
        c = column[leader]
        A[follower, c], b[follower] = multiplier, offset
        if abs(multiplier) > 1e-12:  # the leader's range that keeps the follower in its own
            ends = sorted(((limits[follower, 0] - offset) / multiplier, (limits[follower, 1] - offset) / multiplier))
            u_limits[c, 0] = max(u_limits[c, 0], ends[0])
            u_limits[c, 1] = min(u_limits[c, 1], ends[1])
    return JointCoupling(free=free, A=A, b=b, u_limits=u_limits, followers=followers)


# --------------------------------------------------------------------------- knuckle frames


@dataclass(frozen=True)
class KnuckleFrame:
    """A hand's own frame for contact targets, in its palm frame.

    Attributes:
        origin: (3,) m, the mean of the index, middle and ring knuckles.
        rotation: (3, 3) columns x (along the open fingers), y (ring towards index), z = x × y.
        finger_length: m, mean knuckle-to-fingertip length of the open index, middle and ring.
        knuckles: finger -> (3,) m knuckle position (the first joint of each finger).
    """

    origin: FloatArray
    rotation: FloatArray
    finger_length: float
    knuckles: dict[Finger, FloatArray]


def open_posture(hand: HandModel) -> FloatArray:
    """(n_joints,) rad: every free joint at 0 clipped to its range, couplings applied."""
    coupling = joint_coupling(hand)
    return coupling.joints(np.clip(np.zeros(len(coupling.free)), coupling.u_limits[:, 0], coupling.u_limits[:, 1]))


def knuckle_frame(hand: HandModel) -> KnuckleFrame:
    """The :class:`KnuckleFrame` of ``hand`` measured on its open posture."""
    model = hand.model
    data = mujoco.MjData(model)
    data.qpos[: hand.n_joints] = open_posture(hand)
    mujoco.mj_kinematics(model, data)
    joint_ids = [model.joint(name).id for name in hand.joint_names]
    knuckles = {f: data.xanchor[joint_ids[hand.finger_joints[f][0]]].copy() for f in hand.fingers}
    tips = {f: data.site_xpos[hand.tip_site_ids[i]].copy() for i, f in enumerate(hand.fingers)}
    base = np.mean([knuckles[f] for f in FRAME_FINGERS], axis=0)
    x = np.mean([tips[f] for f in FRAME_FINGERS], axis=0) - base
    x /= np.linalg.norm(x)
    y = knuckles["index"] - knuckles["ring"]
    y -= x * (x @ y)
    y /= np.linalg.norm(y)
    rotation = np.stack([x, y, np.cross(x, y)], axis=1)
    length = float(np.mean([np.linalg.norm(tips[f] - knuckles[f]) for f in FRAME_FINGERS]))
    return KnuckleFrame(origin=base, rotation=rotation, finger_length=length, knuckles=knuckles)


@dataclass(frozen=True)
class PalmMap:
    """Similarity transform from one hand's palm frame to another's: ``p' = s R p + t``."""

    rotation: FloatArray
    scale: float
    translation: FloatArray

    def point(self, p: FloatArray) -> FloatArray:
        """(..., 3) m points mapped."""
        return self.scale * np.asarray(p) @ self.rotation.T + self.translation

    def placed(self, obj):  # type: ignore[no-untyped-def]
        """An object or part (``pos``, wxyz ``quat``) carried by the map; its size kept."""
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(obj.quat, dtype=float))
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (self.rotation @ rot.reshape(3, 3)).reshape(9))
        pos = self.point(np.asarray(obj.pos, dtype=float))
        return dataclasses.replace(obj, pos=tuple(float(v) for v in pos), quat=tuple(quat.tolist()))

    @classmethod
    def between(cls, source: KnuckleFrame, target: KnuckleFrame) -> PalmMap:
        rotation = target.rotation @ source.rotation.T
        scale = target.finger_length / source.finger_length
        return cls(rotation, scale, target.origin - scale * rotation @ source.origin)


def palm_pose_on(
    hand_name: str, pos: Sequence[float], quat: Sequence[float]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Scene pose (pos m, wxyz quat) of ``hand_name``'s palm that puts its knuckle frame where the
    same side's LEAP knuckle frame is when the LEAP palm is at ``pos``, ``quat`` (a LEAP hand: as given)."""
    mapping = palm_map(hand_name)
    if mapping is None:
        return tuple(pos), tuple(quat)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat, dtype=float))
    scene_r_palm = rot.reshape(3, 3) @ mapping.rotation.T
    hand = load_hand(hand_name)
    source = knuckle_frame(load_hand(f"{SOURCE_FAMILY}_{hand.spec.side}"))
    offset = knuckle_frame(hand).origin - mapping.rotation @ source.origin  # rigid: knuckle origin to origin
    out = np.zeros(4)
    mujoco.mju_mat2Quat(out, scene_r_palm.reshape(9))
    return tuple(float(v) for v in np.asarray(pos) - scene_r_palm @ offset), tuple(float(v) for v in out)


@functools.cache
def palm_map(hand_name: str) -> PalmMap | None:
    """The map from the LEAP palm frame (same side) to ``hand_name``'s; ``None`` for a LEAP hand.

    Design and test objects are stored for the LEAP hand; on another hand they sit where the
    transfer puts its fingertip targets.
    """
    hand = load_hand(hand_name)
    if hand.spec.family == SOURCE_FAMILY:
        return None
    return PalmMap.between(knuckle_frame(load_hand(f"{SOURCE_FAMILY}_{hand.spec.side}")), knuckle_frame(hand))


# --------------------------------------------------------------------------- solving


@dataclass(frozen=True)
class TransferredPosture:
    """One posture on the target hand.

    Attributes:
        q: (n_joints,) rad within the limits, couplings exact.
        targets: (n_fingers, 3) m fingertip targets in the target palm frame.
        residuals: finger -> distance, m, of the reached fingertip from its target (the IK residual).
        design_offsets: finger -> distance, m, of the reached fingertip from the LEAP design's
            mapped target (differs where a contact was closed or backed off on this hand).
    """

    q: FloatArray
    targets: FloatArray
    residuals: dict[str, float]
    design_offsets: dict[str, float] = field(default_factory=dict)


class ReducedFingertipIK:
    """Fingertip position IK over a hand's free joints (damped least squares, box-clipped)."""

    def __init__(self, hand: HandModel) -> None:
        self.hand = hand
        self.coupling = joint_coupling(hand)
        self._data = mujoco.MjData(hand.model)
        self._jac = np.zeros((3, hand.model.nv))

    def tips(self, q: FloatArray) -> FloatArray:
        """(n_fingers, 3) m fingertip positions at ``q``."""
        self._data.qpos[: self.hand.n_joints] = q
        mujoco.mj_kinematics(self.hand.model, self._data)
        return self._data.site_xpos[self.hand.tip_site_ids].copy()

    def solve(self, targets: FloatArray, q_start: FloatArray) -> FloatArray:
        """(n_joints,) rad reaching ``targets`` (n_fingers, 3) m as closely as the hand can.

        Solved from ``q_start`` and from the middle of every joint's range; each finger keeps
        the solution that brings its own tip closer (fingers are independent chains), so a
        target out of reach does not leave a finger stuck straight at a joint limit.
        """
        coupling = self.coupling
        middle = coupling.joints(coupling.u_limits.mean(axis=1))
        solutions = [self._solve_from(targets, q_start), self._solve_from(targets, middle)]
        errors = [np.linalg.norm(self.tips(q) - targets, axis=1) for q in solutions]
        q = solutions[0].copy()
        for i, finger in enumerate(self.hand.fingers):
            if errors[1][i] < errors[0][i] - 1e-4:
                joints = list(self.hand.finger_joints[finger])
                q[joints] = solutions[1][joints]
        return q

    def _solve_from(self, targets: FloatArray, q_start: FloatArray) -> FloatArray:
        model, data, coupling = self.hand.model, self._data, self.coupling
        u = coupling.free_part(np.asarray(q_start, dtype=np.float64))
        dof = np.array([model.joint(n).dofadr[0] for n in self.hand.joint_names])
        for _ in range(IK_ITERATIONS):
            q = coupling.joints(u)
            error = (targets - self.tips(q)).reshape(-1)
            if np.abs(error).reshape(-1, 3).max() < IK_TOLERANCE / np.sqrt(3):
                break
            mujoco.mj_comPos(model, data)
            rows = []
            for site in self.hand.tip_site_ids:
                mujoco.mj_jacSite(model, data, self._jac, None, int(site))
                rows.append(self._jac[:, dof] @ coupling.A)
            jac = np.vstack(rows)
            step = np.linalg.solve(jac.T @ jac + IK_DAMPING * np.eye(jac.shape[1]), jac.T @ error)
            norm = np.linalg.norm(step)
            if norm > 0.3:
                step *= 0.3 / norm
            u = np.clip(u + step, coupling.u_limits[:, 0], coupling.u_limits[:, 1])
        return coupling.joints(u)


class HandTransfer:
    """Maps postures of a LEAP hand onto ``target`` (a registered non-LEAP hand)."""

    def __init__(self, target: str) -> None:
        if target not in TRANSFER_HANDS:
            raise UnknownNameError("hand to transfer to", target, TRANSFER_HANDS)
        self.target = load_hand(target)
        side: Side = self.target.spec.side
        self.source = load_hand(f"{SOURCE_FAMILY}_{side}")
        self.palm_map = palm_map(target)
        self.ik = ReducedFingertipIK(self.target)
        self.open = open_posture(self.target)
        self._source_tips = ReducedFingertipIK(self.source).tips
        self._little_offset = None
        if "little" in self.target.fingers:  # little tip beside the ring tip, as on the open hand
            open_tips = self.ik.tips(self.open)
            fingers = self.target.fingers
            self._little_offset = open_tips[fingers.index("little")] - open_tips[fingers.index("ring")]

    def targets(self, q_source: FloatArray) -> FloatArray:
        """(n_target_fingers, 3) m targets from a LEAP joint vector (n_leap_joints,) rad."""
        source_tips = self._source_tips(np.asarray(q_source, dtype=np.float64))
        mapped = {f: self.palm_map.point(source_tips[i]) for i, f in enumerate(self.source.fingers)}
        if self._little_offset is not None:
            mapped["little"] = mapped["ring"] + self._little_offset
        missing = [f for f in self.target.fingers if f not in mapped]
        if missing:
            raise KinematicsError(f"no finger correspondence for {missing} of {self.target.name}")
        return np.array([mapped[f] for f in self.target.fingers])

    def posture(self, q_source: FloatArray, q_start: FloatArray | None = None) -> TransferredPosture:
        """One LEAP posture transferred; warm-started from ``q_start`` (default: the open hand)."""
        return self.reach(self.targets(q_source), q_start)

    def reach(self, targets: FloatArray, q_start: FloatArray | None = None) -> TransferredPosture:
        """The target hand's posture nearest to fingertip ``targets`` (n_fingers, 3) m."""
        q = self.ik.solve(targets, self.open if q_start is None else q_start)
        reached = self.ik.tips(q)
        residuals = {f: float(np.linalg.norm(reached[i] - targets[i])) for i, f in enumerate(self.target.fingers)}
        return TransferredPosture(q=q, targets=targets, residuals=residuals)

    def object(self, obj):  # type: ignore[no-untyped-def]
        """A design object (right-hand LEAP palm frame) placed in the target palm frame; size kept."""
        from typetele.library.posture_scene import object_for_hand

        return object_for_hand(obj, self.target)


# --------------------------------------------------------------------------- whole types


@dataclass
class RoleTransfer:
    """The result of transferring one role of one type to one hand."""

    type_id: str
    role: str
    hand: str
    stretch: TransferredPosture
    contract: TransferredPosture
    self_collisions: list[str] = field(default_factory=list)
    touching: dict[int, list[str]] = field(default_factory=dict)
    not_touching: dict[int, list[str]] = field(default_factory=dict)
    fit: FitResult | None = None  # when fitted in physics

    @property
    def max_residual(self) -> float:
        return max(max(self.stretch.residuals.values()), max(self.contract.residuals.values()))


def as_stored(hand: HandModel, q: FloatArray) -> FloatArray:
    """(n_joints,) rad as a type file stores it: to 0.1 mrad, inside the limits (a limit itself kept exact)."""
    return np.clip(np.round(np.asarray(q, dtype=np.float64), 4), hand.joint_limits[:, 0], hand.joint_limits[:, 1])


def stored_joints(hand: HandModel, q: FloatArray) -> dict[str, float]:
    """``{joint: rad}`` of :func:`as_stored`, as a type file holds a posture (a joint at its limit keeps it exactly)."""
    return dict(zip(hand.joint_names, as_stored(hand, q).tolist(), strict=True))


def _gap(scene, q: FloatArray, finger: str, k: int) -> tuple[float, FloatArray]:  # type: ignore[no-untyped-def]
    """Signed distance (m) from ``finger``'s links to object ``k`` and the (3,) vector closing it."""
    scene.pose(q)
    best, vector = np.inf, np.zeros(3)
    fromto = np.zeros(6)
    bodies = scene.finger_bodies(finger)
    for g in range(scene.model.ngeom):
        if int(scene.model.geom_bodyid[g]) not in bodies or scene.model.geom_contype[g] == 0:
            continue
        for o in scene.object_geoms[k]:  # an object may be several geoms (a loop, a handle with a bag)
            d = mujoco.mj_geomDistance(scene.model, scene.data, g, o, 0.2, fromto)
            if d < best:
                best, vector = d, fromto[3:] - fromto[:3]
    return float(best), vector


def _close_onto_objects(transfer: HandTransfer, role, stretch: TransferredPosture, contract: TransferredPosture):  # type: ignore[no-untyped-def]
    """Move the contract targets of fingers meant for a design object until they touch it.

    The LEAP design's contacts are targets, but fingertips differ in shape: a finger that ends
    short of its object is moved along its own closest-approach vector, a few rounds, as long
    as the hand stays free of self-collision.
    """
    from typetele.library.checks import TOUCH_DISTANCE, check_postures
    from typetele.library.posture_scene import build_posture_scene

    placed = [transfer.object(o) for o in role.objects if o.shape != "none"]
    if not placed:
        return contract
    scene = build_posture_scene(transfer.target.name, placed)
    fingers = transfer.target.fingers
    targets = contract.targets.copy()
    start = targets.copy()
    best = contract
    for _ in range(CLOSING_ROUNDS):
        moved = False
        for k, obj in enumerate(placed):
            for finger in meant_fingers(transfer, obj, role, stretch.q, best.q):
                gap, vector = _gap(scene, best.q, finger, k)
                length = np.linalg.norm(vector)
                i = fingers.index(finger)
                if gap < TOUCH_DISTANCE or gap > MAX_CLOSING or length < 1e-9:
                    continue
                step = targets[i] + vector * (gap + 0.5 * TOUCH_DISTANCE) / length - start[i]
                norm = np.linalg.norm(step)
                targets[i] = start[i] + (step if norm <= MAX_CLOSING else step * MAX_CLOSING / norm)
                moved = True
        if not moved:
            break
        trial = transfer.reach(targets, best.q)
        if check_postures(transfer.target.name, stretch.q, trial.q, (), role.finger_roles).self_collisions:
            break
        best = trial
    return best


def meant_fingers(transfer: HandTransfer, obj, role, stretch: FloatArray, contract: FloatArray) -> list[str]:  # type: ignore[no-untyped-def]
    """The target's fingers meant to touch ``obj``: its listed ones (little with ring), else the moving ones."""
    hand = transfer.target
    if obj.fingers:
        meant = [f for f in obj.fingers if f in hand.fingers]
        if "ring" in obj.fingers and "little" in hand.fingers and "little" not in meant:
            meant.append("little")
        return meant
    out = []
    for f in hand.fingers:
        driver = role.finger_roles.get(f, role.finger_roles.get("ring", f) if f == "little" else f)
        idx = list(hand.finger_joints[f])
        if driver != "fixed" and np.abs(contract[idx] - stretch[idx]).max() > 1e-6:
            out.append(f)
    return out


def _touch_report(transfer: HandTransfer, result: RoleTransfer, role) -> None:  # type: ignore[no-untyped-def]
    """Which fingers meant for each design object touch it in the transferred contract posture."""
    from typetele.library.checks import TOUCH_DISTANCE
    from typetele.library.posture_scene import build_posture_scene

    placed = [transfer.object(o) for o in role.objects if o.shape != "none"]
    if not placed:
        return
    scene = build_posture_scene(transfer.target.name, placed)  # already in the target's own frame
    q = result.contract.q
    for k, obj in enumerate(placed):
        meant = meant_fingers(transfer, obj, role, result.stretch.q, q)
        touching = [
            f for f in meant if scene.distance_to_objects(q, scene.finger_bodies(f), objects=[k]) < TOUCH_DISTANCE
        ]
        result.touching[k] = touching
        result.not_touching[k] = sorted(set(meant) - set(touching))


def _fitted_posture(transfer: HandTransfer, q: FloatArray) -> TransferredPosture:
    """A posture the physics fit chose: its own fingertips are its targets."""
    return TransferredPosture(q=q, targets=transfer.ik.tips(q), residuals=dict.fromkeys(transfer.target.fingers, 0.0))


def transfer_role(kind, role: str, transfer: HandTransfer, vectors, *, fit: bool = True,  # type: ignore[no-untyped-def]
                  refine_iterations: int | None = None) -> RoleTransfer:
    """Transfer one role of ``kind``; ``vectors`` is ``TypeLibrary.vectors``. With ``fit``, the postures
    are then fitted in physics (:func:`~typetele.library.transfer_fit.fit_contract`)."""
    from typetele.library.checks import check_postures

    v = vectors(kind.id, transfer.source.name, role)
    chosen = kind.roles[role]
    stretch = transfer.posture(v.stretch)
    # a stretch that self-collides on this hand opens towards the hand's open posture
    open_tips = transfer.ik.tips(transfer.open)
    for fraction in BACK_OFF_FRACTIONS:
        if not check_postures(transfer.target.name, stretch.q, stretch.q, (), chosen.finger_roles).self_collisions:
            break
        stretch = transfer.reach(open_tips + fraction * (stretch.targets - open_tips), transfer.open)
    contract = transfer.posture(v.contract, stretch.q)
    report = check_postures(transfer.target.name, stretch.q, contract.q, (), chosen.finger_roles)
    # A contact the LEAP design makes can overlap on a hand with thicker fingertips: close less
    # far, along the straight line between the two target sets, until the hand is free.
    full_targets = contract.targets
    for fraction in BACK_OFF_FRACTIONS:
        if not report.self_collisions:
            break
        targets = stretch.targets + fraction * (full_targets - stretch.targets)
        contract = transfer.reach(targets, stretch.q)
        report = check_postures(transfer.target.name, stretch.q, contract.q, (), chosen.finger_roles)
    if not report.self_collisions:
        contract = _close_onto_objects(transfer, chosen, stretch, contract)
        report = check_postures(transfer.target.name, stretch.q, contract.q, (), chosen.finger_roles)
    from typetele.library.transfer_fit import GEOMETRIC, fit_contract

    # judged as the type file will store them (0.1 mrad): a rounded overlap is still an overlap
    stretch = dataclasses.replace(stretch, q=as_stored(transfer.target, stretch.q))
    contract = dataclasses.replace(contract, q=as_stored(transfer.target, contract.q))
    report = check_postures(transfer.target.name, stretch.q, contract.q, (), chosen.finger_roles)
    fitted = None
    if fit and not report.self_collisions:
        fitted = fit_contract(kind, role, transfer, stretch.q, contract.q, refine_iterations=refine_iterations)
        if fitted.candidate != GEOMETRIC:
            stretch = _fitted_posture(transfer, fitted.stretch)
            contract = _fitted_posture(transfer, fitted.q)
            report = check_postures(transfer.target.name, stretch.q, contract.q, (), chosen.finger_roles)
    reached = transfer.ik.tips(contract.q)
    contract = dataclasses.replace(
        contract,
        design_offsets={
            f: float(np.linalg.norm(reached[i] - full_targets[i])) for i, f in enumerate(transfer.target.fingers)
        },
    )
    stretch = dataclasses.replace(stretch, design_offsets=dict(stretch.residuals))
    result = RoleTransfer(kind.id, role, transfer.target.name, stretch, contract, fit=fitted)
    result.self_collisions = [
        f"r={r:.1f} {b1}/{b2} {depth * 1000:.1f} mm" for r, b1, b2, depth in report.self_collisions
    ]
    _touch_report(transfer, result, chosen)
    return result


def transfer_type(kind, transfer: HandTransfer, vectors, *, fit: bool = True,  # type: ignore[no-untyped-def]
                  refine_iterations: int | None = None) -> list[RoleTransfer]:
    """Every role of ``kind`` that has LEAP postures, transferred to ``transfer.target`` (and fitted)."""
    return [
        transfer_role(kind, role, transfer, vectors, fit=fit, refine_iterations=refine_iterations)
        for role, chosen in kind.roles.items()
        if transfer.source.name in chosen.postures
    ]


def write_postures(data: dict, results: Sequence[RoleTransfer], hand: HandModel) -> dict:
    """``data`` (a type file's JSON) with the transferred postures of ``hand`` set in each role."""
    for result in results:
        role = data["roles"][result.role]
        role.setdefault("postures", {})[hand.name] = {
            "stretch": stored_joints(hand, result.stretch.q),
            "contract": stored_joints(hand, result.contract.q),
        }
    return data
