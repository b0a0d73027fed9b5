"""Fit a transferred contract posture in physics, as the LEAP designer does: close onto the objects until they hold.

The geometric transfer (:mod:`typetele.library.transfer`) lands each fingertip where the LEAP
design put it, but other fingers are thicker, longer or shaped otherwise: a tip that the LEAP
hand rested on a ball may sink 2 cm into it on an Allegro, or stop short of it on a Shadow.
:func:`fit_contract` tries, besides the geometric posture, contract postures made the designer's
way on the target hand: each finger meant for an object closes from the stretch posture towards
a closure (the geometric contract, that contract carried further, or its fingertip aimed at the
object's centre), link by link, stops where it first touches
(:func:`typetele.library.design.close_finger`), then presses :data:`FIT_SQUEEZES` further.
A candidate with a finger pressing deeper into an object than :data:`EASED_DEPTH` (the static check
allows 12 mm) is also tried eased (:func:`_eased`): each such finger opened back towards the stretch
posture, by bisection, until it presses no deeper than that (a thicker finger, placed where the LEAP
one was, sinks deeper into the object).
A type whose function test meets the palm's front (press, support, sweep) also tries its tested
posture flattened (:func:`typetele.library.flat_hand.flattened`): each finger turned back
behind the palm's front. Every candidate is judged by the same tests ``typetele library test``
runs (static checks, hold tests, function test); the first with no problem is kept, else the one
with the fewest, the geometric posture winning ties. A candidate that self-collides is never kept.
A meant finger still short of its object is also closed alone, its tip aimed at the object, the
others kept (``completed``); a posture still failing is last refined in joint space
(:func:`typetele.library.refine.refine_contract`).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.library.schema import FIXED, ManipulationType
from typetele.library.transfer import as_stored

FloatArray = npt.NDArray[np.float64]
FIT_SQUEEZES = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4)  # rad pressed past first touch, in turn
CLOSURE_GAINS = (1.0, 1.6)  # closure = stretch + gain * (geometric contract - stretch), for meant fingers
STRETCH_OPENINGS = (0.8, 0.6, 0.4)  # stretch = open + f * (stretch - open), tried when the stretch overlaps an object
EASED_DEPTH = 0.010  # m: an eased finger presses at most this deep past an object's travel (the check allows 0.012)
EASE_BISECTIONS = 8
GEOMETRIC = "geometric"


@dataclass
class FitResult:
    """What fitting one role's contract posture on one hand found.

    Attributes:
        q: (n_joints,) rad, the kept contract posture (couplings exact, within limits).
        stretch: (n_joints,) rad, the kept stretch posture (the geometric one unless it overlapped an object).
        candidate: which candidate it is ("geometric", "closed x1.6 +0.10 rad", "aimed +0.05 rad",
            "closed x1 +0.20 rad eased", "flattened stretch").
        problems_before: the geometric posture's problems (static checks, holds, function).
        problems: the kept posture's problems; empty when every test passes.
        tried: how many candidates were judged.
    """

    q: FloatArray
    stretch: FloatArray
    candidate: str
    problems_before: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    tried: int = 1


def role_problems(kind: ManipulationType, role: str, hand_name: str, stretch: FloatArray,
                  contract: FloatArray) -> list[str]:
    """Every problem ``typetele library test`` would report for one role on one hand (no pair test)."""
    from typetele.library.refine import judge

    return list(judge(kind, role, hand_name, stretch, contract).problems)


def _self_collides(problems: list[str]) -> bool:
    return any(p.startswith("self-collision") for p in problems)


def _meant_fingers(transfer, objects, role, stretch: FloatArray, contract: FloatArray) -> list[str]:  # type: ignore[no-untyped-def]
    """Fingers of the target hand meant to touch any of ``objects`` (:func:`~typetele.library.transfer.meant_fingers`),
    never a fixed one."""
    from typetele.library.transfer import meant_fingers

    hand = transfer.target
    out: list[str] = []
    for obj in objects:
        out += [f for f in meant_fingers(transfer, obj, role, stretch, contract) if f not in out]
    roles = role.finger_roles
    driver = {f: roles.get(f, roles.get("ring", f) if f == "little" else f) for f in hand.fingers}
    return [f for f in out if driver[f] != FIXED]


def _aimed_closure(transfer, placed, meant: list[str], stretch: FloatArray, contract: FloatArray) -> FloatArray:  # type: ignore[no-untyped-def]
    """The geometric contract with each meant finger's tip aimed at its object's centre (IK)."""
    hand = transfer.target
    targets = transfer.ik.tips(contract).copy()
    for finger in meant:
        own = [o for o in placed
               if not o.fingers or finger in o.fingers or (finger == "little" and "ring" in o.fingers)]
        if own:
            targets[hand.fingers.index(finger)] = np.asarray(own[0].pos, dtype=np.float64)
    aimed = transfer.reach(targets, stretch).q
    closure = contract.copy()
    for finger in meant:
        idx = list(hand.finger_joints[finger])
        closure[idx] = aimed[idx]
    return closure


def _closed(transfer, scene, placed, meant: list[str], stretch: FloatArray, contract: FloatArray,  # type: ignore[no-untyped-def]
            closure: FloatArray, squeeze: float) -> FloatArray:
    """Each meant finger closed from stretch towards ``closure`` until it touches, then ``squeeze`` rad on;
    the other fingers keep the geometric contract. Couplings are restored afterwards."""
    from typetele.library.design import close_finger

    hand = transfer.target
    q = contract.copy()
    for finger in meant:
        q[list(hand.finger_joints[finger])] = stretch[list(hand.finger_joints[finger])]
    travels = [o.travel for o in placed]
    for finger in sorted(meant, key=lambda f: f == "thumb"):  # long fingers first, the thumb onto them
        idx = list(hand.finger_joints[finger])
        end = q.copy()
        end[idx] = closure[idx]
        if np.abs(end[idx] - q[idx]).max() < 1e-9:
            continue
        q[idx], _ = close_finger(scene, finger, q.copy(), end, squeeze, travels)
    coupling = transfer.ik.coupling
    return as_stored(hand, coupling.joints(coupling.free_part(hand.clip(q))))


def _excess(scene, placed, q: FloatArray, bodies: set[int]) -> float:  # type: ignore[no-untyped-def]
    """How deep (m) the geoms of ``bodies`` press into any object at ``q``, past that object's travel."""
    return max(scene.object_penetration(q, bodies=bodies, objects=[k]) - o.travel for k, o in enumerate(placed))


def _eased(transfer, scene, placed, stretch: FloatArray, q: FloatArray) -> FloatArray | None:  # type: ignore[no-untyped-def]
    """``q`` with each finger that presses deeper than :data:`EASED_DEPTH` into an object opened back along
    its line to ``stretch`` until it does not (bisection); ``None`` when no finger presses that deep."""
    hand = transfer.target
    out = q.copy()
    eased = False
    for finger in hand.fingers:
        bodies = scene.finger_bodies(finger)
        if _excess(scene, placed, out, bodies) <= EASED_DEPTH:
            continue
        idx = list(hand.finger_joints[finger])
        low, high = 0.0, 1.0  # fraction of the way from stretch to q
        for _ in range(EASE_BISECTIONS):
            mid = 0.5 * (low + high)
            out[idx] = stretch[idx] + mid * (q[idx] - stretch[idx])
            low, high = (mid, high) if _excess(scene, placed, out, bodies) <= EASED_DEPTH else (low, mid)
        out[idx] = stretch[idx] + low * (q[idx] - stretch[idx])
        eased = True
    if not eased:
        return None
    coupling = transfer.ik.coupling
    return as_stored(hand, coupling.joints(coupling.free_part(hand.clip(out))))


def _short_fingers(transfer, scene, placed, role, stretch: FloatArray, contract: FloatArray) -> list[str]:  # type: ignore[no-untyped-def]
    """Meant fingers that end short of their object in ``contract`` (farther than the touch distance)."""
    from typetele.library.checks import TOUCH_DISTANCE

    out: list[str] = []
    for k, obj in enumerate(placed):
        for finger in _meant_fingers(transfer, [obj], role, stretch, contract):
            gap = scene.distance_to_objects(contract, scene.finger_bodies(finger), objects=[k])
            if gap >= TOUCH_DISTANCE and finger not in out:
                out.append(finger)
    return out


def _completed(transfer, scene, placed, short: list[str], stretch: FloatArray, contract: FloatArray,  # type: ignore[no-untyped-def]
               squeeze: float) -> FloatArray:
    """The geometric contract with only the ``short`` fingers closed anew, from stretch towards their tips
    aimed at their objects, to first touch and ``squeeze`` rad on; every other finger as it was."""
    closure = _aimed_closure(transfer, placed, short, stretch, contract)
    return _closed(transfer, scene, placed, short, stretch, contract, closure, squeeze)


def _candidates(transfer, kind: ManipulationType, role: str, stretch: FloatArray,  # type: ignore[no-untyped-def]
                contract: FloatArray) -> Iterator[tuple[str, FloatArray]]:
    """The closed candidates, each followed by its eased form where it presses too deep; the geometric
    contract's eased form first."""
    from typetele.library.posture_scene import build_posture_scene

    chosen = kind.roles[role]
    placed = [transfer.object(o) for o in chosen.objects if o.shape != "none"]
    if not placed:
        return
    meant = _meant_fingers(transfer, placed, chosen, stretch, contract)
    if not meant:
        return
    scene = build_posture_scene(transfer.target.name, placed)
    eased = _eased(transfer, scene, placed, stretch, contract)
    if eased is not None:
        yield f"{GEOMETRIC} eased", eased
    closures = [(f"closed x{g:g}", transfer.target.clip(stretch + g * (contract - stretch))) for g in CLOSURE_GAINS]
    closures.append(("aimed", _aimed_closure(transfer, placed, meant, stretch, contract)))
    for name, closure in closures:
        for squeeze in FIT_SQUEEZES:
            q = _closed(transfer, scene, placed, meant, stretch, contract, closure, squeeze)
            yield f"{name} +{squeeze:.2f} rad", q
            eased = _eased(transfer, scene, placed, stretch, q)
            if eased is not None:
                yield f"{name} +{squeeze:.2f} rad eased", eased
    short = _short_fingers(transfer, scene, placed, chosen, stretch, contract)
    if short:
        for squeeze in FIT_SQUEEZES:
            yield f"completed {'+'.join(short)} +{squeeze:.2f} rad", _completed(
                transfer, scene, placed, short, stretch, contract, squeeze)


def _stretches(transfer, stretch: FloatArray, problems: list[str]) -> list[tuple[str, FloatArray]]:  # type: ignore[no-untyped-def]
    """The geometric stretch, and (when it already overlaps an object) the same opened towards the open hand."""
    out = [("", stretch)]
    if any("stretch posture already overlaps" in p for p in problems):
        coupling = transfer.ik.coupling
        for f in STRETCH_OPENINGS:
            opened = transfer.open + f * (stretch - transfer.open)
            out.append((f"stretch x{f:g}, ", as_stored(transfer.target, coupling.joints(coupling.free_part(opened)))))
    return out


def _flat_candidates(kind: ManipulationType, hand_name: str, stretch: FloatArray,
                     contract: FloatArray) -> Iterator[tuple[str, FloatArray, FloatArray]]:
    """(name, stretch, contract) with the function test's posture flattened, for palm-facing tests."""
    from typetele.library.flat_hand import FLAT_TESTS, flattened

    if kind.function is None or kind.function.test not in FLAT_TESTS:
        return
    if kind.function.posture == "contract":
        yield "flattened contract", stretch, flattened(hand_name, contract)
        return
    flat = flattened(hand_name, stretch)
    yield "flattened stretch", flat, contract
    yield "flattened stretch and contract", flat, flattened(hand_name, contract)


def fit_contract(kind: ManipulationType, role: str, transfer, stretch: FloatArray,  # type: ignore[no-untyped-def]
                 contract: FloatArray, *, refine_iterations: int | None = None) -> FitResult:
    """The stretch and contract postures of ``role`` on ``transfer.target`` that pass the most of its tests;
    ``refine_iterations`` postures judged by the last, joint-space stage (default
    :data:`typetele.library.refine.ITERATIONS`; 0 skips it)."""
    hand_name = transfer.target.name
    before = role_problems(kind, role, hand_name, stretch, contract)
    best = FitResult(q=contract, stretch=stretch, candidate=GEOMETRIC, problems_before=before, problems=before)
    if not before:
        return best
    for prefix, open_q in _stretches(transfer, stretch, before):
        for name, q in _candidates(transfer, kind, role, open_q, contract):
            best.tried += 1
            problems = role_problems(kind, role, hand_name, open_q, q)
            if _self_collides(problems) or len(problems) >= len(best.problems):
                continue
            best.q, best.stretch, best.candidate, best.problems = q, open_q, prefix + name, problems
            if not problems:
                return best
    for name, flat_stretch, flat_contract in _flat_candidates(kind, hand_name, stretch, contract):
        best.tried += 1
        problems = role_problems(kind, role, hand_name, flat_stretch, flat_contract)
        if _self_collides(problems) or len(problems) >= len(best.problems):
            continue
        best.q, best.stretch, best.candidate, best.problems = flat_contract, flat_stretch, name, problems
        if not problems:
            return best
    return _refined(kind, role, hand_name, best, refine_iterations)


def _refined(kind: ManipulationType, role: str, hand_name: str, best: FitResult,
             iterations: int | None) -> FitResult:
    """``best`` searched further in joint space (:func:`~typetele.library.refine.refine_contract`) when
    it still fails a test; the refined posture is kept only when it has fewer problems."""
    from typetele.library.refine import ITERATIONS, refine_contract

    iterations = ITERATIONS if iterations is None else iterations
    if iterations <= 0:
        return best
    refined = refine_contract(kind, role, hand_name, best.stretch, best.q, iterations=iterations)
    best.tried += refined.iterations
    if len(refined.after.problems) < len(best.problems):
        best.q, best.stretch, best.problems = refined.contract, refined.stretch, list(refined.after.problems)
        best.candidate = f"{best.candidate}, refined"
    return best
