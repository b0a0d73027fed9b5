"""Refine a bimanual type's two postures together until its pair test passes.

:mod:`typetele.library.refine` judges one role on one hand; a bimanual type can pass each role's
own tests and still fail its pair test (the shared box slips out between the two hands, the two
open hands run into each other). :func:`refine_pair` runs the same local search over the joints
of both hands of a family at once, judged by :func:`judge_pair`: each role's own judgement plus
the pair test (its problems, its displacements capped at :data:`~typetele.library.refine.HOLD_CAP`,
how far the closing moves the shared bodies and how deep the two hands overlap). The contracts are
searched, or the stretches when the open hands overlap.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.library.refine import (
    HOLD_CAP,
    STEP,
    TURN_ARM,
    Judgement,
    SearchSpace,
    holding_fingers,
    judge,
    search_joints,
)
from typetele.library.schema import ManipulationType

FloatArray = npt.NDArray[np.float64]
SIDES = ("left", "right")
#: a problem of a role's own tests ranks as this many of the pair test's: a pair is not bought with a role
ROLE_WEIGHT = 10
Postures = Mapping[str, Mapping[str, FloatArray]]  # side -> {"stretch": (n,), "contract": (n,)} rad


@dataclass
class _Vectors:  # what hold_test.pair_test reads of TypeLibrary.vectors
    stretch: FloatArray
    contract: FloatArray


def judge_pair(kind: ManipulationType, family: str, postures: Postures) -> Judgement:
    """Both roles' own judgements (problems prefixed with the side) and the pair test of ``postures``;
    each role problem ranks as :data:`ROLE_WEIGHT` problems (:attr:`Judgement.penalty`)."""
    from typetele.library.hold_test import pair_hands, pair_test

    if kind.pair is None:
        raise ValueError(f"{kind.id} is not a bimanual type with a pair test")
    hands = pair_hands(family)
    problems: list[str] = []
    score = 0.0
    for side in SIDES:
        mine = judge(kind, kind.hand_roles[side], hands[side], postures[side]["stretch"], postures[side]["contract"])
        problems += [f"{side}: {p}" for p in mine.problems]
        score += mine.score
    penalty = (ROLE_WEIGHT - 1) * len(problems)
    by_hand = {hands[s]: _Vectors(postures[s]["stretch"], postures[s]["contract"]) for s in SIDES}
    result = pair_test(kind, family, lambda _type, hand, _role: by_hand[hand])
    problems += [f"pair: {p}" for p in result.problems]
    score += sum(min(d, HOLD_CAP) if np.isfinite(d) else HOLD_CAP for d in result.displacement.values())
    score += result.settle_shift + TURN_ARM * result.settle_turn + result.hands_clash
    return Judgement(tuple(problems), float(score), penalty)


@dataclass
class PairRefineResult:
    """The kept postures of both sides and the judgements before and after.

    Attributes:
        postures: side -> {"stretch", "contract"} (n_joints,) rad, as stored.
        which: the posture searched on both hands ("contract", or "stretch" when the open hands overlap).
        before, after: :func:`judge_pair` of the starting and the kept postures.
        iterations, kept: postures judged after the start; steps kept.
    """

    postures: dict[str, dict[str, FloatArray]]
    which: str
    before: Judgement
    after: Judgement
    iterations: int = 0
    kept: int = 0


def refine_pair(
    kind: ManipulationType,
    family: str,
    postures: Postures,
    *,
    iterations: int = 80,
    seed: int = 0,
    step: float = STEP,
    sweeps: int = 0,
    log: Callable[[str], None] | None = None,
) -> PairRefineResult:
    """Search the holding fingers' joints of both hands of ``family`` for postures that pass the pair
    test and both roles' own tests (:func:`judge_pair`): ``iterations`` random steps, then, while
    problems remain, ``sweeps`` coordinate sweeps; deterministic for a given seed."""
    from typetele.library.hold_test import pair_hands
    from typetele.library.transfer import as_stored, joint_coupling
    from typetele.robots.hands import load_hand

    hands = {s: load_hand(n) for s, n in pair_hands(family).items()}
    start = {s: {k: as_stored(hands[s], np.asarray(postures[s][k], dtype=np.float64)) for k in ("stretch", "contract")}
             for s in SIDES}
    before = judge_pair(kind, family, start)
    which = "stretch" if any("run into each other at stretch" in p for p in before.problems) else "contract"
    couplings = {s: joint_coupling(hands[s]) for s in SIDES}
    sizes = {s: len(couplings[s].free) for s in SIDES}
    columns, offset = [], 0
    for s in SIDES:
        fingers = holding_fingers(kind, kind.hand_roles[s], hands[s].name)
        joints = {j for f in fingers for j in hands[s].finger_joints[f]}
        columns += [offset + c for c, j in enumerate(couplings[s].free) if int(j) in joints]
        offset += sizes[s]
    limits = np.concatenate([couplings[s].u_limits for s in SIDES])

    def postures_of(u: FloatArray) -> dict[str, dict[str, FloatArray]]:
        out, at = {}, 0
        for s in SIDES:
            q = as_stored(hands[s], couplings[s].joints(u[at : at + sizes[s]]))
            out[s] = dict(start[s], **{which: q})
            at += sizes[s]
        return out

    def stored(u: FloatArray) -> FloatArray:
        kept = postures_of(u)
        return np.concatenate([couplings[s].free_part(kept[s][which]) for s in SIDES])

    u0 = np.concatenate([couplings[s].free_part(start[s][which]) for s in SIDES])

    def judged(u: FloatArray) -> Judgement:
        return judge_pair(kind, family, postures_of(u))

    space = SearchSpace(np.array(columns, dtype=np.int64), limits, judged, stored=stored, log=log)
    search = search_joints(space, u0, before, iterations=iterations, seed=seed, step=step, sweeps=sweeps)
    return PairRefineResult(postures=postures_of(search.u), which=which, before=before, after=search.after,
                            iterations=search.iterations, kept=search.kept)
