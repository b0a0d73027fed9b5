"""Physical checks of a type's postures on its hand model (used by tests and ``library validate --physics``).

- the contract posture closes on each design object: the fingers meant for it touch it;
- the stretch posture leaves room: no object is inside the hand before closing;
- stretch, contract and the interpolation points between them are free of self-collision;
- every design object's size agrees with its declared size class, and the hand's
  aperture around it closes from wider than the object to about its size.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.kinematics import FingertipFK
from typetele.library.posture_scene import build_posture_scene, object_for_hand
from typetele.library.schema import FIXED, ManipulationType, RepresentativeObject
from typetele.robots.hands import load_hand

FloatArray = npt.NDArray[np.float64]

# characteristic size (m): sphere/cylinder diameter, box second-largest full extent
SIZE_CLASS_BOUNDS: dict[str, tuple[float, float]] = {
    "tiny": (0.0, 0.012),
    "small": (0.001, 0.04),
    "medium": (0.03, 0.09),
    "large": (0.07, 0.16),
    "extra_large": (0.15, 1.0),
}
TOUCH_DISTANCE = 0.002  # m: a finger closer than this to the object touches it
MAX_SQUEEZE_DEPTH = 0.012  # m: contract may press into a rigid design object this deep
SELF_COLLISION_TOLERANCE = 0.0005  # m
INTERPOLATION_POINTS = 11


def characteristic_size(obj: RepresentativeObject) -> float:
    """Grasp-relevant size of an object, m."""
    if obj.shape in ("sphere", "cylinder", "capsule"):
        return 2.0 * obj.size[0]
    if obj.shape == "loop":  # the bar the fingers close on
        return 2.0 * obj.size[1]
    if obj.shape == "box":
        return float(sorted(2.0 * np.array(obj.size))[1])
    return 0.0


@dataclass
class PostureReport:
    """Findings for one role on one hand; ``problems`` is empty when all checks pass.

    ``shortfall`` (m) sums how far the failed object checks miss: a meant finger's gap past touching,
    a press past the allowed depth, a movable part's missing push, a stretch posture's overlap; it
    ranks failing postures (:mod:`typetele.library.refine`).
    """

    type_id: str
    role: str
    hand: str
    touching: dict[int, list[str]] = field(default_factory=dict)
    self_collisions: list[tuple[float, str, str, float]] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    shortfall: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems


def _moving_fingers(
    finger_roles: Mapping[str, str], hand_name: str, stretch: FloatArray, contract: FloatArray
) -> list[str]:
    hand = load_hand(hand_name)
    out = []
    for finger in hand.fingers:
        idx = list(hand.finger_joints[finger])
        if finger_roles.get(finger, finger) != FIXED and np.abs(contract[idx] - stretch[idx]).max() > 1e-6:
            out.append(finger)
    return out


def check_role(
    kind: ManipulationType, role: str, hand_name: str, stretch: FloatArray, contract: FloatArray
) -> PostureReport:
    """Run every physical check on one role of ``kind`` for ``hand_name``."""
    chosen = kind.roles[role]
    return check_postures(hand_name, stretch, contract, chosen.objects, chosen.finger_roles, type_id=kind.id, role=role)


def check_postures(
    hand_name: str,
    stretch: FloatArray,
    contract: FloatArray,
    stored_objects: Sequence[RepresentativeObject],
    finger_roles: Mapping[str, str],
    *,
    type_id: str = "",
    role: str = "",
) -> PostureReport:
    """The physical checks on a stretch/contract pair with its design objects (right palm frame)."""
    hand = load_hand(hand_name)
    report = PostureReport(type_id, role, hand_name)
    objects = [object_for_hand(o, hand) for o in stored_objects if o.shape != "none"]
    scene = build_posture_scene(hand_name, objects)  # self-collisions ignore the objects
    for i in range(INTERPOLATION_POINTS):
        r = i / (INTERPOLATION_POINTS - 1)
        q = stretch + r * (contract - stretch)
        for b1, b2, depth in scene.self_collisions(q, SELF_COLLISION_TOLERANCE):
            report.self_collisions.append((r, b1, b2, depth))
    if report.self_collisions:
        r, b1, b2, depth = report.self_collisions[0]
        report.problems.append(f"self-collision at r={r:.1f}: {b1} / {b2} ({depth * 1000:.1f} mm)")
    if not objects:
        return report
    moving = _moving_fingers(finger_roles, hand_name, stretch, contract)
    fk = FingertipFK(hand)
    tips_open, tips_closed = fk.positions(stretch), fk.positions(contract)
    for k, obj in enumerate(objects):
        size = characteristic_size(obj)
        low, high = SIZE_CLASS_BOUNDS[obj.size_class]
        if not low <= size <= high:
            report.problems.append(
                f"object {k}: size {size * 100:.1f} cm is not {obj.size_class} ({low * 100:.0f}-{high * 100:.0f} cm)"
            )
        meant = list(obj.fingers) if obj.fingers else moving
        gaps = {f: scene.distance_to_objects(contract, scene.finger_bodies(f), objects=[k]) for f in meant}
        touching = [f for f in meant if gaps[f] < TOUCH_DISTANCE]
        report.touching[k] = touching
        missing = sorted(set(meant) - set(touching))
        report.shortfall += sum(gaps[f] - TOUCH_DISTANCE for f in missing)
        if missing:
            report.problems.append(f"object {k} ({obj.shape}): contract posture does not reach it with {missing}")
        depth = scene.object_penetration(contract, objects=[k])
        if depth > MAX_SQUEEZE_DEPTH + obj.travel:
            report.shortfall += depth - MAX_SQUEEZE_DEPTH - obj.travel
            report.problems.append(
                f"object {k}: contract presses {depth * 1000:.1f} mm into it (max {MAX_SQUEEZE_DEPTH * 1000:.0f})"
            )
        if obj.travel and obj.shape != "loop" and depth < 0.5 * obj.travel:  # a loop rides on its finger
            report.shortfall += 0.5 * obj.travel - depth
            report.problems.append(
                f"object {k}: a movable part with {obj.travel * 1000:.0f} mm travel "
                f"is pushed only {depth * 1000:.1f} mm"
            )
        open_depth = scene.object_penetration(stretch, objects=[k])
        if open_depth > 0.002:
            report.shortfall += open_depth - 0.002
            report.problems.append(f"object {k}: the stretch posture already overlaps it by {open_depth * 1000:.1f} mm")
        # aperture: thumb tip to the nearest opposing fingertip among those meant for the object
        if "thumb" in meant and len(meant) > 1:
            t = hand.fingers.index("thumb")
            others = [hand.fingers.index(f) for f in meant if f != "thumb"]
            gap_open = np.linalg.norm(tips_open[others] - tips_open[t], axis=1).min()
            gap_closed = np.linalg.norm(tips_closed[others] - tips_closed[t], axis=1).min()
            if gap_open < size:
                report.problems.append(
                    f"object {k}: stretch aperture {gap_open * 100:.1f} cm is narrower than the object "
                    f"({size * 100:.1f} cm)"
                )
            if gap_closed > gap_open:
                report.problems.append(
                    f"object {k}: the hand opens instead of closing ({gap_open * 100:.1f} -> {gap_closed * 100:.1f} cm)"
                )
    return report


def check_type(kind: ManipulationType, hand_name: str, vectors) -> list[PostureReport]:
    """Reports for every role of ``kind`` on ``hand_name``; ``vectors`` is ``TypeLibrary.vectors``."""
    reports = []
    for role in kind.roles:
        if hand_name not in kind.roles[role].postures:
            continue
        v = vectors(kind.id, hand_name, role)
        reports.append(check_role(kind, role, hand_name, v.stretch, v.contract))
    return reports
