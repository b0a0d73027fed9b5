"""Hold tests: does a type's contract posture, under PD control, hold its objects whatever gravity does?

The protocol, as grasp benchmarks test grasps: the hand is welded in space, its test objects
placed where the type file puts them (right palm frame, mirrored for a left hand) while the
hand is at its stretch posture, and held there (as their table or hook would hold them) while,
with gravity off, the PD targets move from stretch to contract over :data:`CLOSE_S`. Then the
objects are let go and the grasp settles for :data:`SETTLE_S` (an unbalanced grasp shows here:
it pushes the object out). From that state, gravity is switched on
along each of the six axis directions of the palm frame in turn (the state restored between
directions) for :data:`HOLD_S`; an object is held in a direction when its centre of mass stays
within :data:`MAX_DISPLACEMENT` of where it was when gravity came on. A bimanual type's pair
test does the same with both hands at their palm poses around the shared bodies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.library.physics import PALM, HandPlacement, PhysicsScene, body_in_hand, build_physics_scene
from typetele.library.schema import HoldBody, HoldTest, ManipulationType
from typetele.robots.hands import load_hand

FloatArray = npt.NDArray[np.float64]
CLOSE_S = 0.5  # s, stretch -> contract
SUPPORT_S = 0.1  # s, at the contract with the objects still supported
SETTLE_S = 0.25  # s, objects let go, before gravity comes on
HOLD_S = 1.0  # s per gravity direction
MAX_DISPLACEMENT = 0.02  # m
GRAVITY = 9.81  # m/s^2
DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


@dataclass
class HoldResult:
    """One hold test on one hand (or pair).

    Attributes:
        name: the hold test's name ("bead").
        displacement: direction -> largest displacement (m) of any of its bodies during that second.
        touching: body name -> "finger" labels in contact after closing (``hand:finger`` in a pair).
        problems: what failed, in words; empty when every direction held.
        settle_shift: m, how far the closing moved the bodies' centres from where they were placed (largest).
        settle_turn: rad, how far it turned them (largest): a part built round the design pose (a
            trigger, a pump head) is off by as much.
        hands_clash: m, a pair test's deepest overlap of the two hands, at stretch or contract.
    """

    name: str
    displacement: dict[str, float] = field(default_factory=dict)
    touching: dict[str, list[str]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    settle_shift: float = 0.0
    settle_turn: float = 0.0
    hands_clash: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def worst(self) -> float:
        return max(self.displacement.values(), default=0.0)

    def as_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "ok": self.ok,
            "displacement_mm": {k: round(v * 1000.0, 2) for k, v in self.displacement.items()},
            "touching": self.touching,
            "problems": self.problems,
            "settle_shift_mm": round(self.settle_shift * 1000.0, 2),
            "settle_turn_deg": round(float(np.degrees(self.settle_turn)), 2),
        }


def _label(scene: PhysicsScene, hand: int, finger: str) -> str:
    return finger if len(scene.hands) == 1 else f"{scene.hands[hand].model.spec.side}:{finger}"


def close_on(scene: PhysicsScene, stretch: Sequence[FloatArray], contract: Sequence[FloatArray]) -> None:
    """The closing of the protocol: objects supported while the hands close, then let go to settle."""
    scene.reset(stretch)
    scene.support(True)
    scene.ramp(stretch, contract, CLOSE_S)
    scene.step(SUPPORT_S)
    scene.support(False)
    scene.step(SETTLE_S)


def settled_bodies(scene: PhysicsScene, bodies: Sequence[HoldBody]) -> list[HoldBody]:
    """``bodies`` (as built into ``scene``, in order) moved to where the closed hand holds them now."""
    from typetele.library.physics import body_transformed

    out = []
    for body, body_id in zip(bodies, scene.bodies.values(), strict=True):
        # each test body's frame starts at the scene frame, so its pose now carries its parts along
        out.append(body_transformed(body, scene.data.xpos[body_id], scene.data.xquat[body_id]))
    return out


def run_hold(
    scene: PhysicsScene,
    stretch: Sequence[FloatArray],
    contract: Sequence[FloatArray],
    name: str,
    *,
    directions: Sequence[str] = tuple(DIRECTIONS),
    gravity_frame: FloatArray | None = None,
) -> HoldResult:
    """Close every hand of ``scene`` from ``stretch`` to ``contract``, then gravity per direction.

    Args:
        gravity_frame: (3, 3) rotation whose columns are the test axes in the scene frame
            (default: the scene axes).
    """
    axes = np.eye(3) if gravity_frame is None else np.asarray(gravity_frame)
    if not scene.bodies:
        raise ValueError(f"hold test {name!r} has no bodies")
    result = HoldResult(name)
    scene.reset(stretch)
    placed = {n: (scene.body_position(n), scene.data.xquat[b].copy()) for n, b in scene.bodies.items()}
    close_on(scene, stretch, contract)
    for body_name, body_id in scene.bodies.items():
        position, quat = placed[body_name]
        result.settle_shift = max(result.settle_shift, float(np.linalg.norm(scene.body_position(body_name) - position)))
        dot = min(1.0, abs(float(np.dot(quat, scene.data.xquat[body_id]))))
        result.settle_turn = max(result.settle_turn, 2.0 * float(np.arccos(dot)))
    for body_name, body_id in scene.bodies.items():
        result.touching[body_name] = sorted({_label(scene, i, f) for i, f in scene.touching(body_id)})
        if not result.touching[body_name]:
            result.problems.append(f"{body_name}: no part of the hand touches it after closing")
    start = {n: scene.body_position(n) for n in scene.bodies}
    state = scene.snapshot()
    for direction in directions:
        scene.restore(state)
        scene.set_gravity(GRAVITY * axes @ np.array(DIRECTIONS[direction]))
        steps = max(1, round(HOLD_S / scene.model.opt.timestep))
        worst = 0.0
        chunk = 25
        for _ in range(0, steps, chunk):
            scene.step(chunk * scene.model.opt.timestep)
            moved = max(float(np.linalg.norm(scene.body_position(n) - start[n])) for n in scene.bodies)
            worst = max(worst, moved)
            if not np.isfinite(moved) or moved > 5 * MAX_DISPLACEMENT:
                break  # fallen: no need to watch it fall further
        result.displacement[direction] = worst
        if not worst < MAX_DISPLACEMENT:
            result.problems.append(
                f"gravity {direction}: moves {worst * 1000:.0f} mm (max {MAX_DISPLACEMENT * 1000:.0f})"
            )
    scene.set_gravity(np.zeros(3))
    return result


def hold_scene(hand_name: str, hold: HoldTest) -> PhysicsScene:
    """A welded ``hand_name`` with the bodies of ``hold`` in its palm frame."""
    hand = load_hand(hand_name)
    return build_physics_scene([HandPlacement(hand_name)], [body_in_hand(b, hand) for b in hold.bodies])


def hold_test(hand_name: str, stretch: FloatArray, contract: FloatArray, hold: HoldTest) -> HoldResult:
    """Run one hold test of one hand's posture pair (rad, hand joint order)."""
    scene = hold_scene(hand_name, hold)
    return run_hold(scene, [stretch], [contract], hold.name)


def hold_tests_of_role(kind: ManipulationType, role: str, hand_name: str, vectors) -> list[HoldResult]:
    """Every hold test of ``role`` of ``kind`` on ``hand_name``; ``vectors`` is ``TypeLibrary.vectors``."""
    v = vectors(kind.id, hand_name, role)
    return [hold_test(hand_name, v.stretch, v.contract, hold) for hold in kind.roles[role].holds]


# --------------------------------------------------------------------------- pairs


def pair_hands(family: str) -> dict[str, str]:
    """side -> hand model name of a hand family (``leap`` -> leap_left, leap_right)."""
    return {"left": f"{family}_left", "right": f"{family}_right"}


def pair_test(kind: ManipulationType, family: str, vectors) -> HoldResult:
    """Both hands of a bimanual ``kind`` at their palm poses around the shared bodies, closed
    together, then gravity along the six pair-frame axes. Each role must touch a shared body."""
    if kind.pair is None:
        raise ValueError(f"{kind.id} has no pair test")
    from typetele.library.transfer import palm_pose_on

    hands = pair_hands(family)
    placements, stretch, contract = [], [], []
    for side in ("left", "right"):
        pos, quat = palm_pose_on(hands[side], kind.pair.palms[side].pos, kind.pair.palms[side].quat)
        placements.append(HandPlacement(hands[side], pos=pos, quat=quat))  # type: ignore[arg-type]
        v = vectors(kind.id, hands[side], kind.hand_roles[side])
        stretch.append(v.stretch)
        contract.append(v.contract)
    scene = build_physics_scene(placements, list(kind.pair.bodies))
    clash = {which: hands_overlap(scene, q) for which, q in (("stretch", stretch), ("contract", contract))}
    result = run_hold(scene, stretch, contract, "pair")
    result.hands_clash = max(clash.values())
    for which, depth in clash.items():
        if depth > HANDS_CLEARANCE:
            result.problems.append(f"the two hands run into each other at {which} ({depth * 1000:.1f} mm)")
    for side in ("left", "right"):
        touched = [t for labels in result.touching.values() for t in labels if t.startswith(f"{side}:")]
        if not [t for t in touched if not t.endswith(f":{PALM}")] and not touched:
            result.problems.append(f"the {side} hand ({kind.hand_roles[side]}) does not touch the shared object")
    return result


HANDS_CLEARANCE = 0.001  # m: the two hands of a pair may not overlap deeper than this


def hands_overlap(scene: PhysicsScene, postures: Sequence[FloatArray]) -> float:
    """Deepest overlap (m) between links of different hands of ``scene`` at ``postures``."""
    import mujoco

    for hand, q in zip(scene.hands, postures, strict=True):
        scene.data.qpos[hand.qpos] = q
    mujoco.mj_fwdPosition(scene.model, scene.data)
    depth = 0.0
    for c in scene.data.contact[: scene.data.ncon]:
        owners = []
        for g in (c.geom1, c.geom2):
            body = int(scene.model.geom_bodyid[g])
            owners.append(next((i for i, h in enumerate(scene.hands) if body in h.labels), -1))
        if -1 not in owners and owners[0] != owners[1]:
            depth = max(depth, -float(c.dist))
    return depth


def palm_pose_in(obj_pos: Sequence[float], obj_quat: Sequence[float]) -> tuple[FloatArray, FloatArray]:
    """Inverse of a rigid transform: given an object's pose in a palm frame, the palm's pose in the
    object's frame (pos (3,), quat (4,) wxyz)."""
    import mujoco

    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, np.asarray(obj_quat, dtype=float))
    pos = np.zeros(3)
    mujoco.mju_rotVecQuat(pos, -np.asarray(obj_pos, dtype=float), inv)
    return pos, inv


__all__ = [
    "DIRECTIONS",
    "MAX_DISPLACEMENT",
    "HoldResult",
    "hold_test",
    "hold_tests_of_role",
    "pair_test",
    "run_hold",
]
