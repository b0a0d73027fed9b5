"""Design postures on the hand model: close each finger on a representative object until it holds.

A :class:`RoleRecipe` gives a stretch posture, a closure posture (joint angles, or
fingertip targets solved by IK from the stretch posture), the objects a type is
meant for and its hold tests. :func:`design_role` moves each moving finger from
stretch towards closure and stops each link where it first touches an object (MuJoCo
contacts), then presses the stopped joints further (``squeeze``) so that the PD
controller holds the object with force. Fingers with no object in their way close
fully. Fingers marked ``"fixed"`` keep their stretch angles.

First touch is not a grasp: :func:`search_design` presses further, step by step
(:data:`SQUEEZE_STEPS`), until the physical checks pass *and* every hold test of the
role holds its objects in all six gravity directions
(:mod:`typetele.library.hold_test`); only then is the result the type's contract posture.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError
from typetele.kinematics import FingertipFK, FingertipIK
from typetele.library.posture_scene import PostureScene, build_posture_scene, object_for_hand
from typetele.library.schema import FIXED, Hinge, HoldBody, HoldTest, Part, RepresentativeObject
from typetele.robots.hands import HandModel, load_hand

FloatArray = npt.NDArray[np.float64]
CONTACT_DEPTH = 5e-4  # m of penetration that counts as touching
SQUEEZE_STEPS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3)  # rad added to the recipe's squeeze, tried in turn


@dataclass(frozen=True, kw_only=True)
class ObjectRecipe:
    """A design object. ``pos`` is explicit (right palm frame, m), or ``None`` to centre
    the object between the closure fingertips of ``fingers``."""

    shape: str
    size: tuple[float, ...]
    size_class: str
    fingers: tuple[str, ...] = ()
    pos: tuple[float, float, float] | None = None
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    travel: float = 0.0


@dataclass(frozen=True, kw_only=True)
class BodyRecipe:
    """A test object of a hold test: parts posed in the right palm frame, or (``at`` = k) in the
    frame of design object k as placed (so the test object follows where the design put it)."""

    name: str
    mass: float
    parts: Sequence[Part]
    at: int | None = None
    hinge: Hinge | None = None  # (right palm frame) where it turns on an earlier body of the test


@dataclass(frozen=True, kw_only=True)
class HoldRecipe:
    """A hold test: the bodies the contract posture must hold at once."""

    name: str
    bodies: Sequence[BodyRecipe]


#: (hand, stretch, contract) -> (objects, holds) of a recipe whose objects follow its fingers
Derive = Callable[[HandModel, FloatArray, FloatArray], tuple[Sequence[ObjectRecipe], Sequence[HoldRecipe]]]


@dataclass(frozen=True, kw_only=True)
class RoleRecipe:
    """How to design one role's postures.

    Attributes:
        stretch: joint -> rad of the open posture (unlisted joints: 0).
        closure: joint -> rad of the fully closed posture (unlisted: the stretch value).
        closure_tips: finger -> palm-frame point (m) the fingertip reaches at full closure,
            solved by IK from the stretch posture; overrides ``closure`` for that finger.
        objects: design objects.
        reach: finger -> index of an object the finger reaches for, or (index, offset m):
            its closure is solved by IK towards the object's centre plus the offset, so the
            finger closes onto the object.
        finger_roles: robot finger -> human finger or ``"fixed"``.
        squeeze: rad the stopped joints of a finger press past first contact (the first try).
        order: the order fingers close in (default: long fingers, then the thumb).
        holds: hold tests the contract posture must pass.
        fingers_stop_each_other: with no object in the way, a link still stops where it meets another
            finger (a pinch closes until the pads meet).
        derive: (hand, stretch, contract) -> (objects, holds), called after closing, for a type whose
            objects follow where its fingers end up (a bead where the pads meet, scissors built around
            the fingertip paths); replaces ``objects`` and ``holds``. Derived objects need a ``pos``.
    """

    stretch: Mapping[str, float] = field(default_factory=dict)
    closure: Mapping[str, float] = field(default_factory=dict)
    closure_tips: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    objects: Sequence[ObjectRecipe] = ()
    reach: Mapping[str, int | tuple[int, tuple[float, float, float]]] = field(default_factory=dict)
    finger_roles: Mapping[str, str] = field(default_factory=dict)
    squeeze: float = 0.05
    order: tuple[str, ...] = ()
    holds: Sequence[HoldRecipe] = ()
    fingers_stop_each_other: bool = False
    derive: Derive | None = None


@dataclass(frozen=True)
class DesignResult:
    """Designed postures of one role on one hand.

    Attributes:
        stretch, contract: (n_joints,) rad.
        objects: the placed objects (right palm frame, as stored in the type file).
        contact_fraction: finger -> fraction of the way to closure its last moving joint travelled.
        holds: the hold tests with their bodies placed (right palm frame).
    """

    stretch: FloatArray
    contract: FloatArray
    objects: tuple[RepresentativeObject, ...]
    contact_fraction: dict[str, float]
    holds: tuple[HoldTest, ...] = ()


def meeting_point(hand: HandModel, q: FloatArray, finger_a: str, finger_b: str) -> FloatArray:
    """Where two fingers come closest at posture ``q``: the midpoint of the nearest points of their
    links' collision geoms, (3,) m in the right palm frame (mirrored back for a left hand)."""
    import mujoco

    scene = build_posture_scene(hand.name)
    scene.pose(q)
    model = scene.model
    geoms = {
        f: [g for g in range(model.ngeom) if model.geom_bodyid[g] in scene.finger_bodies(f) and model.geom_contype[g]]
        for f in (finger_a, finger_b)
    }
    best, point = np.inf, np.zeros(3)
    fromto = np.zeros(6)
    for ga in geoms[finger_a]:
        for gb in geoms[finger_b]:
            dist = mujoco.mj_geomDistance(model, scene.data, ga, gb, 0.1, fromto)
            if dist < best:
                best, point = dist, 0.5 * (fromto[:3] + fromto[3:])
    mirror = np.array([1.0, -1.0, 1.0]) if hand.spec.side == "left" else np.ones(3)
    return point * mirror


def place_holds(recipe: RoleRecipe, objects: Sequence[RepresentativeObject]) -> tuple[HoldTest, ...]:
    """The recipe's hold tests with every body posed in the right palm frame."""
    from typetele.library.physics import transformed

    placed = []
    for hold in recipe.holds:
        bodies = []
        for body in hold.bodies:
            parts = list(body.parts)
            if body.at is not None:
                anchor = objects[body.at]
                parts = [transformed(p, anchor.pos, anchor.quat) for p in parts]
            rounded = [
                Part(
                    shape=p.shape,
                    size=tuple(float(round(v, 5)) for v in p.size),
                    pos=tuple(float(round(v, 5)) for v in p.pos),  # type: ignore[arg-type]
                    quat=tuple(float(round(v, 6)) for v in p.quat),  # type: ignore[arg-type]
                )
                for p in parts
            ]
            hinge = body.hinge
            if hinge is not None:
                hinge = Hinge(
                    to=hinge.to,
                    pos=tuple(float(round(v, 5)) for v in hinge.pos),  # type: ignore[arg-type]
                    axis=tuple(float(round(v, 5)) for v in hinge.axis),  # type: ignore[arg-type]
                    range=tuple(float(round(v, 4)) for v in hinge.range),  # type: ignore[arg-type]
                )
            bodies.append(HoldBody(name=body.name, mass=body.mass, parts=tuple(rounded), hinge=hinge))
        placed.append(HoldTest(name=hold.name, bodies=tuple(bodies)))
    return tuple(placed)


def _vector(hand: HandModel, joints: Mapping[str, float], base: FloatArray) -> FloatArray:
    q = base.copy()
    for joint, value in joints.items():
        q[hand.joint_index(joint)] = value
    return hand.clip(q)


def _closure(hand: HandModel, recipe: RoleRecipe, stretch: FloatArray) -> FloatArray:
    closure = _vector(hand, recipe.closure, stretch)
    if recipe.closure_tips:
        fingers = tuple(recipe.closure_tips)
        mirror = np.array([1.0, -1.0, 1.0]) if hand.spec.side == "left" else np.ones(3)
        targets = np.array([recipe.closure_tips[f] for f in fingers]) * mirror
        result = FingertipIK(hand, max_iterations=400).solve(targets, closure, fingers=fingers)
        for finger in fingers:
            idx = list(hand.finger_joints[finger])
            closure[idx] = result.q[idx]
    return closure


def _place_objects(hand: HandModel, recipe: RoleRecipe, closure: FloatArray) -> tuple[RepresentativeObject, ...]:
    """Objects in the right hand's palm frame (the stored convention)."""
    placed = []
    tips = FingertipFK(hand).positions(closure)
    mirror = np.array([1.0, -1.0, 1.0]) if hand.spec.side == "left" else np.ones(3)
    for obj in recipe.objects:
        if obj.pos is not None:
            pos = np.array(obj.pos)
        else:
            if not obj.fingers:
                raise TypeteleError("an object without an explicit pos must name the fingers it sits between")
            placing = [f for f in obj.fingers if f not in recipe.reach] or list(obj.fingers)
            idx = [hand.fingers.index(f) for f in placing]
            pos = tips[idx].mean(axis=0) * mirror  # back to the right-hand frame
        pos = pos + np.array(obj.offset)
        placed.append(
            RepresentativeObject(
                shape=obj.shape,
                size=obj.size,
                size_class=obj.size_class,
                pos=tuple(float(round(v, 5)) for v in pos),  # type: ignore[arg-type]
                quat=obj.quat,
                fingers=obj.fingers,
                travel=obj.travel,
            )
        )
    return tuple(placed)


def _reach(
    hand: HandModel,
    recipe: RoleRecipe,
    stretch: FloatArray,
    closure: FloatArray,
    objects: Sequence[RepresentativeObject],
) -> FloatArray:
    """Closure of the ``reach`` fingers: IK from the stretch posture towards their object's centre."""
    if not recipe.reach:
        return closure
    fingers = tuple(recipe.reach)
    mirror = np.array([1.0, -1.0, 1.0]) if hand.spec.side == "left" else np.ones(3)
    targets = []
    for finger in fingers:
        spec = recipe.reach[finger]
        index, offset = (spec, (0.0, 0.0, 0.0)) if isinstance(spec, int) else spec
        targets.append(np.array(object_for_hand(objects[index], hand).pos) + mirror * np.array(offset))
    result = FingertipIK(hand, max_iterations=300).solve(np.array(targets), stretch, fingers=fingers)
    closure = closure.copy()
    for finger in fingers:
        idx = list(hand.finger_joints[finger])
        closure[idx] = result.q[idx]
    return closure


def close_finger(
    scene: PostureScene,
    finger: str,
    start: FloatArray,
    end: FloatArray,
    squeeze: float,
    travels: Sequence[float],
    steps: int = 240,
) -> tuple[FloatArray, float]:
    """Close ``finger`` from ``start`` towards ``end`` link by link ("autograsp").

    Every joint of the finger moves towards its closure value; when a link touches
    an object, that link's joint and the joints before it stop, and the joints after
    it go on closing until they touch too or reach closure. Stopped joints then press
    ``squeeze`` rad further. Returns the finger's joint values (n_finger_joints,) and
    the fraction of the way travelled by the last joint that moved.
    """
    model = scene.model
    idx = np.array(scene.hand.finger_joints[finger])
    joint_body = np.array([model.jnt_bodyid[j] for j in idx])
    # joints are ordered from the palm outwards; a link's contact freezes joints up to it
    moving = np.ones(len(idx), dtype=bool)
    pressed = np.zeros(len(idx), dtype=bool)  # stopped by an object: these squeeze
    q = start.copy()
    travel = end[idx] - start[idx]
    fraction = np.zeros(len(idx))
    objects = scene.all_object_geoms
    # a movable part (trigger, pump head) is pushed through its travel; rigid objects stop the link
    depth_limit = {
        g: max(CONTACT_DEPTH, travel) for group, travel in zip(scene.object_geoms, travels, strict=True) for g in group
    }
    own = scene.finger_bodies(finger)
    touched_any = False
    for step in range(1, steps + 1):
        s = step / steps
        trial = q.copy()
        trial[idx[moving]] = start[idx[moving]] + s * travel[moving]
        scene.pose(trial)
        hit_bodies: set[int] = set()
        object_hit = False
        for c in scene.data.contact[: scene.data.ncon]:
            if c.dist >= -CONTACT_DEPTH:
                continue
            b1, b2 = int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])
            if (c.geom1 in objects) != (c.geom2 in objects):  # finger on an object
                obj = c.geom1 if c.geom1 in objects else c.geom2
                if c.dist >= -depth_limit[obj]:
                    continue
                body = b2 if c.geom1 in objects else b1
                hit_bodies.add(scene.jointed_body(body))
                object_hit = object_hit or (body in own and depth_limit[obj] <= CONTACT_DEPTH)
            elif c.geom1 not in objects and (b1 in own) != (b2 in own):  # finger on another finger
                hit_bodies.add(scene.jointed_body(b1 if b1 in own else b2))
        hits = [k for k, body in enumerate(joint_body) if body in hit_bodies and moving[k]]
        if hits:
            last = max(hits)
            if object_hit:
                touched_any = True
                pressed[: last + 1] |= moving[: last + 1]
            moving[: last + 1] = False
        else:
            q = trial
            fraction[moving] = s
        if not moving.any():
            break
    if touched_any:
        q[idx[pressed]] += np.sign(travel[pressed]) * squeeze
    return q[idx], float(fraction.max()) if fraction.size else 1.0


def design_role(hand_name: str, recipe: RoleRecipe) -> DesignResult:
    """Stretch and contract postures of ``recipe`` on hand ``hand_name``."""
    hand = load_hand(hand_name)
    stretch = _vector(hand, recipe.stretch, np.zeros(hand.n_joints))
    closure = _closure(hand, recipe, stretch)
    objects = _place_objects(hand, recipe, closure)
    closure = _reach(hand, recipe, stretch, closure, objects)
    scene = build_posture_scene(hand_name, [object_for_hand(o, hand) for o in objects])
    contract = stretch.copy()
    fractions: dict[str, float] = {}
    # long fingers first, the thumb last: it closes onto what the others already hold
    order = list(recipe.order) + [f for f in sorted(hand.fingers, key=lambda f: f == "thumb") if f not in recipe.order]
    for finger in order:
        idx = list(hand.finger_joints[finger])
        if recipe.finger_roles.get(finger, finger) == FIXED:
            fractions[finger] = 0.0
            continue
        travel = closure[idx] - stretch[idx]
        if not np.any(np.abs(travel) > 1e-9):
            fractions[finger] = 0.0
            continue
        if objects or recipe.fingers_stop_each_other:
            start = contract.copy()
            start[idx] = stretch[idx]
            end = contract.copy()
            end[idx] = closure[idx]
            travels = [o.travel for o in objects]
            contract[idx], fractions[finger] = close_finger(scene, finger, start, end, recipe.squeeze, travels)
        else:
            contract[idx], fractions[finger] = closure[idx], 1.0
    contract = hand.clip(contract)
    if recipe.derive is not None:
        import dataclasses

        derived_objects, derived_holds = recipe.derive(hand, stretch, contract)
        recipe = dataclasses.replace(recipe, objects=tuple(derived_objects), holds=tuple(derived_holds), derive=None)
        objects = _place_objects(hand, recipe, contract)
    return DesignResult(
        stretch=stretch,
        contract=contract,
        objects=objects,
        contact_fraction=fractions,
        holds=place_holds(recipe, objects),
    )


def search_design(
    hand_name: str, recipe: RoleRecipe, *, attempts: int = 80, seed: int = 0, log=None
) -> tuple[DesignResult, int]:
    """Design ``recipe`` so that its contract posture passes the physical checks and holds.

    Each variant (the recipe as written first, then with the design inputs jittered: object
    positions by up to 1 cm, reach offsets, squeeze) is closed onto its objects and then
    pressed further in :data:`SQUEEZE_STEPS` until the checks pass and every hold test of
    the recipe holds; the first such design is kept. Deterministic for a given ``seed``.

    Returns the result and the attempt that produced it (0: the recipe as written).
    Raises :class:`TypeteleError` listing the problems of the recipe as written when no
    variant passes.
    """
    import dataclasses

    from typetele.library.checks import check_postures
    from typetele.library.hold_test import hold_test

    rng = np.random.default_rng(seed)
    first_problems: list[str] = []
    candidate = recipe
    for attempt in range(attempts + 1):
        for extra in SQUEEZE_STEPS:
            pressed = dataclasses.replace(candidate, squeeze=candidate.squeeze + extra)
            result = design_role(hand_name, pressed)
            report = check_postures(hand_name, result.stretch, result.contract, result.objects, pressed.finger_roles)
            problems = list(report.problems)
            if not problems:
                for hold in result.holds:
                    held = hold_test(hand_name, result.stretch, result.contract, hold)
                    problems += [f"hold {hold.name}: {p}" for p in held.problems]
                    if problems:
                        break
            if log is not None:
                log(f"  attempt {attempt} squeeze {pressed.squeeze:.2f}: {'ok' if not problems else problems[:2]}")
            if not problems:
                return result, attempt
            if attempt == 0 and extra == 0.0:
                first_problems = problems
            if report.problems and any("presses" in p or "self-collision" in p for p in report.problems):
                break  # pressing further only makes these worse
        objects = [
            dataclasses.replace(o, offset=tuple(np.array(o.offset) + rng.uniform(-0.01, 0.01, 3)))
            for o in recipe.objects
        ]
        reach = {}
        for finger, spec in recipe.reach.items():
            index, offset = (spec, (0.0, 0.0, 0.0)) if isinstance(spec, int) else spec
            reach[finger] = (index, tuple(np.array(offset) + rng.uniform(-0.008, 0.008, 3)))
        candidate = dataclasses.replace(
            recipe, objects=objects, reach=reach, squeeze=float(rng.uniform(0.02, recipe.squeeze))
        )
    raise TypeteleError(f"no design variant passes the checks and hold tests on {hand_name}: {first_problems}")


# --------------------------------------------------------------------------- pairs


@dataclass(frozen=True, kw_only=True)
class PairPlacement:
    """Where one hand's role object sits in the pair frame of a bimanual type.

    Attributes:
        object: index of the role's design object the hand holds.
        pos, quat: that object's pose in the pair frame (m, wxyz); the palm follows from it.
    """

    object: int = 0
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, kw_only=True)
class PairRecipe:
    """A bimanual type's pair test: each side's placement and the shared bodies (pair frame)."""

    placements: Mapping[str, PairPlacement]
    bodies: Sequence[BodyRecipe]
    carried: Mapping[str, int] = field(default_factory=dict)  # side -> a hold test of its role it brings along


def design_pair(
    role_objects: Mapping[str, Sequence[RepresentativeObject]],
    recipe: PairRecipe,
    family: str = "leap",
    role_holds: Mapping[str, Sequence[HoldTest]] | None = None,
):
    """The :class:`~typetele.library.schema.PairSpec` of a pair recipe: each palm's pose in the pair
    frame, from where its role object (stored in the right palm frame, mirrored for the left hand)
    must sit, and the shared bodies (plus any a side carries: the bodies of one of its role's hold
    tests, moved along with its palm). ``role_objects`` / ``role_holds`` map side -> that side's."""
    import mujoco

    from typetele.library.physics import body_in_hand, body_transformed
    from typetele.library.schema import PairSpec, PalmPose

    palms = {}
    for side, place in recipe.placements.items():
        hand = load_hand(f"{family}_{side}")
        obj = object_for_hand(role_objects[side][place.object], hand)
        inv_quat = np.zeros(4)
        mujoco.mju_negQuat(inv_quat, np.asarray(obj.quat, dtype=float))
        inv_pos = np.zeros(3)
        mujoco.mju_rotVecQuat(inv_pos, -np.asarray(obj.pos, dtype=float), inv_quat)  # palm in the object frame
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, np.asarray(place.quat, dtype=float), inv_quat)
        pos = np.zeros(3)
        mujoco.mju_rotVecQuat(pos, inv_pos, np.asarray(place.quat, dtype=float))
        pos += np.asarray(place.pos, dtype=float)
        palms[side] = PalmPose(
            pos=tuple(float(round(v, 5)) for v in pos),  # type: ignore[arg-type]
            quat=tuple(float(round(v, 6)) for v in quat / np.linalg.norm(quat)),  # type: ignore[arg-type]
        )
    bodies = [HoldBody(name=b.name, mass=b.mass, parts=tuple(b.parts), hinge=b.hinge) for b in recipe.bodies]
    for side, index in recipe.carried.items():
        hand = load_hand(f"{family}_{side}")
        for body in (role_holds or {})[side][index].bodies:
            moved = body_transformed(body_in_hand(body, hand), palms[side].pos, palms[side].quat)
            bodies.append(_rounded_body(moved))
    return PairSpec(palms=palms, bodies=tuple(bodies))


def _rounded_body(body: HoldBody) -> HoldBody:
    def r(values, digits=5):
        return tuple(float(round(v, digits)) for v in values)

    parts = tuple(Part(shape=p.shape, size=r(p.size), pos=r(p.pos), quat=r(p.quat, 6)) for p in body.parts)
    hinge = body.hinge
    if hinge is not None:
        hinge = Hinge(to=hinge.to, pos=r(hinge.pos), axis=r(hinge.axis), range=r(hinge.range, 4))  # type: ignore[arg-type]
    return HoldBody(name=body.name, mass=body.mass, parts=parts, hinge=hinge)
