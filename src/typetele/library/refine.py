"""Refine a type's posture in joint space until the type's own tests pass (a seeded local search).

Closing fingers onto an object and pressing on (:mod:`typetele.library.design`,
:mod:`typetele.library.transfer_fit`) moves every joint of a finger along one line; a grasp that
still lets its object slip may need a joint turned the other way: a thumb rolled further round a
handle, a distal joint opened so the pad and not the tip rests on it. :func:`refine_contract`
searches for that: a (1+1) evolution strategy over the free joints of the fingers that hold
(those meant for a rigid object; a finger on a trigger or a pump head joins them only when that
part is not pushed far enough), judged by the same tests ``typetele library test`` runs. A step is
kept when it has fewer problems, or as many and a lower :attr:`Judgement.score`: how far the failed
static checks miss, how far the objects move under gravity (each direction capped at
:data:`HOLD_CAP`), how far the closing moves and turns them from where the design put them (a part
built round the design pose, a trigger, would be off by as much), and how far a function test falls
short. The contract is searched, or the stretch of a type whose function test is done open (a palm
press, an edge sweep). The step size grows by :data:`GROW` after a kept step and shrinks by
:data:`SHRINK` after a refused one. Where problems remain, :func:`coordinate_search` turns one
joint at a time by the same rule (:func:`search_joints` runs both over one :class:`SearchSpace`).
A posture that self-collides is never kept. Deterministic for a given seed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.library.schema import FIXED, ManipulationType
from typetele.robots.hands import load_hand

FloatArray = npt.NDArray[np.float64]
ITERATIONS = 80
STEP = 0.05  # rad, initial standard deviation of a step on each free joint
MIN_STEP = 0.01  # rad
GROW, SHRINK = 1.2, 0.95
SWEEPS = 3  # coordinate sweeps after the random search (see coordinate_search)
SWEEP_STEP = 0.1  # rad, a joint's turn in the first sweep (halved each sweep)
HOLD_CAP = 0.1  # m, a direction's displacement counts at most this much (a fallen object falls no further)
TURN_ARM = 0.03  # m per rad: a settling turn weighs as a shift of a point this far from the centre
FUNCTION_WEIGHT = 0.1  # m per unit of a function test's shortfall (1: nothing of what it needs was done)


@dataclass(frozen=True)
class Judgement:
    """What the type's tests say of one posture pair.

    Attributes:
        problems: every problem ``typetele library test`` reports for the role (no pair test).
        penalty: a count added to ``len(problems)`` where :attr:`key` ranks postures.
        score: m, the static checks' shortfall (:class:`~typetele.library.checks.PostureReport`), plus
            the sum over hold tests and directions of the displacement (capped at :data:`HOLD_CAP`),
            each hold's settling shift and :data:`TURN_ARM` times its turn, plus
            :data:`FUNCTION_WEIGHT` times the function test's shortfall.
    """

    problems: tuple[str, ...]
    score: float
    penalty: int = 0  # problems counted on top of ``problems`` in the ranking (a pair's role problems weigh more)

    @property
    def key(self) -> tuple[int, float]:
        return len(self.problems) + self.penalty, self.score

    @property
    def self_collides(self) -> bool:
        # a pair's judgement prefixes each hand's problems with its side ("left: self-collision ...")
        return any(p.split(": ", 1)[-1].startswith("self-collision") or p.startswith("self-collision")
                   for p in self.problems)


@dataclass
class RefineResult:
    """The kept contract posture and what the search saw.

    Attributes:
        stretch, contract: (n_joints,) rad, couplings exact, inside the limits, rounded as stored.
        which: the posture searched ("contract", or "stretch" for a function test done open).
        before, after: the starting and the kept postures' judgements.
        fingers: the fingers whose joints were searched.
        iterations: postures judged after the start.
        kept: steps kept.
    """

    stretch: FloatArray
    contract: FloatArray
    which: str
    before: Judgement
    after: Judgement
    fingers: list[str] = field(default_factory=list)
    iterations: int = 0
    kept: int = 0


def judge(kind: ManipulationType, role: str, hand_name: str, stretch: FloatArray, contract: FloatArray) -> Judgement:
    """Static checks, hold tests and function test of one role on one hand, with a score to rank failures."""
    from typetele.library.checks import check_role
    from typetele.library.function_test import function_test
    from typetele.library.hold_test import hold_test

    report = check_role(kind, role, hand_name, stretch, contract)
    problems = list(report.problems)
    score = report.shortfall
    for hold in kind.roles[role].holds:
        result = hold_test(hand_name, stretch, contract, hold)
        problems += [f"hold {hold.name}: {p}" for p in result.problems]
        score += sum(min(d, HOLD_CAP) if np.isfinite(d) else HOLD_CAP for d in result.displacement.values())
        score += result.settle_shift + TURN_ARM * result.settle_turn
    if kind.function is not None:
        function = function_test(kind, hand_name, stretch, contract)
        problems += [f"function: {p}" for p in function.problems]
        score += FUNCTION_WEIGHT * function.shortfall
    return Judgement(tuple(problems), float(score))


def holding_fingers(kind: ManipulationType, role: str, hand_name: str) -> list[str]:
    """The fingers of ``hand_name`` meant for the role's rigid objects (all moving ones when an object names
    none), never a fixed finger nor one meant only for a movable part; the little finger goes with the ring."""
    hand = load_hand(hand_name)
    chosen = kind.roles[role]
    roles = chosen.finger_roles

    def driver(finger: str) -> str:
        return roles.get(finger, roles.get("ring", finger) if finger == "little" else finger)

    free = [f for f in hand.fingers if driver(f) != FIXED]
    named: list[str] = []
    for obj in chosen.objects:
        if obj.shape == "none" or obj.travel > 0.0:
            continue
        if not obj.fingers:
            return free
        named += [f for f in free if (f in obj.fingers or (f == "little" and "ring" in obj.fingers)) and f not in named]
    return named or free


def pressing_fingers(kind: ManipulationType, role: str, hand_name: str) -> list[str]:
    """The fingers of ``hand_name`` meant for the role's movable parts (a trigger, a pump head)."""
    hand = load_hand(hand_name)
    out: list[str] = []
    for obj in kind.roles[role].objects:
        if obj.travel > 0.0:
            out += [f for f in hand.fingers if f in obj.fingers and f not in out]
    return out


def searched_posture(kind: ManipulationType) -> str:
    """The posture a search changes: the one the function test uses, else the contract."""
    return kind.function.posture if kind.function is not None else "contract"


def refine_contract(
    kind: ManipulationType,
    role: str,
    hand_name: str,
    stretch: FloatArray,
    contract: FloatArray,
    *,
    fingers: Sequence[str] | None = None,
    iterations: int = ITERATIONS,
    seed: int = 0,
    step: float = STEP,
    accept: Callable[[FloatArray], bool] | None = None,
    which: str | None = None,
    sweeps: int = 0,
    log: Callable[[str], None] | None = None,
) -> RefineResult:
    """Search the joints of ``fingers`` (default :func:`holding_fingers`) for postures that pass the
    role's tests, starting from ``stretch`` and ``contract``; only ``which`` changes (default
    :func:`searched_posture`: the contract, or the stretch of a type whose function test is done
    open). ``accept``, when given, is a further check (a task's scripted proof) of the searched
    posture that one passing every test must pass to be kept; it is asked only of those. When
    problems remain after ``iterations`` random steps, ``sweeps`` coordinate sweeps
    (:func:`coordinate_search`) go on from the kept posture."""
    from typetele.library.transfer import as_stored, joint_coupling

    hand = load_hand(hand_name)
    coupling = joint_coupling(hand)
    which = which or searched_posture(kind)
    if which not in ("stretch", "contract"):
        raise ValueError(f"which must be 'stretch' or 'contract', not {which!r}")
    pair = {"stretch": as_stored(hand, np.asarray(stretch, dtype=np.float64)),
            "contract": as_stored(hand, np.asarray(contract, dtype=np.float64))}
    before = judge(kind, role, hand_name, pair["stretch"], pair["contract"])
    chosen = list(fingers) if fingers is not None else holding_fingers(kind, role, hand_name)
    if fingers is None and any("movable part" in p for p in before.problems):
        chosen += [f for f in pressing_fingers(kind, role, hand_name) if f not in chosen]
    unknown = [f for f in chosen if f not in hand.fingers]
    if unknown:
        raise ValueError(f"{hand_name} has no finger {unknown} (it has {list(hand.fingers)})")
    joints = {j for f in chosen for j in hand.finger_joints[f]}
    columns = np.array([c for c, j in enumerate(coupling.free) if int(j) in joints], dtype=np.int64)
    result = RefineResult(stretch=pair["stretch"], contract=pair["contract"], which=which, before=before,
                          after=before, fingers=chosen)
    if columns.size == 0:
        return result

    def trial_of(u: FloatArray) -> dict[str, FloatArray]:
        return dict(pair, **{which: as_stored(hand, coupling.joints(u))})

    def judged(u: FloatArray) -> Judgement:
        trial = trial_of(u)
        return judge(kind, role, hand_name, trial["stretch"], trial["contract"])

    def stored(u: FloatArray) -> FloatArray:
        return coupling.free_part(trial_of(u)[which])

    space = SearchSpace(columns, coupling.u_limits, judged, stored=stored, log=log,
                        accept=None if accept is None else (lambda u: accept(trial_of(u)[which])))
    search = search_joints(space, coupling.free_part(pair[which]), before, iterations=iterations, seed=seed,
                           step=step, sweeps=sweeps)
    kept = trial_of(search.u)
    result.stretch, result.contract, result.after = kept["stretch"], kept["contract"], search.after
    result.iterations, result.kept = search.iterations, search.kept
    return result


@dataclass
class SearchResult:
    """What a search kept: the free joint vector ``u`` (rad), its judgement, the counts."""

    u: FloatArray
    after: Judgement
    iterations: int = 0
    kept: int = 0


@dataclass(frozen=True)
class SearchSpace:
    """What a search moves and how it judges.

    Attributes:
        columns: (k,) indices of the entries of a free joint vector ``u`` the search may turn.
        limits: (n, 2) rad bounds of every entry of ``u``.
        judged: ``u`` -> its :class:`Judgement`.
        accept: a further check of a ``u`` that passes every test (a task's proof); ``None``: none.
        stored: maps a kept ``u`` to the one its stored (rounded) posture has, the next steps' start.
        log: where a kept step is told.
    """

    columns: npt.NDArray[np.int64]
    limits: FloatArray
    judged: Callable[[FloatArray], Judgement]
    accept: Callable[[FloatArray], bool] | None = None
    stored: Callable[[FloatArray], FloatArray] | None = None
    log: Callable[[str], None] | None = None

    def clipped(self, u: FloatArray) -> FloatArray:
        return np.clip(u, self.limits[:, 0], self.limits[:, 1])

    def keeps(self, seen: Judgement, best: Judgement, trial: FloatArray) -> bool:
        """A step is kept when it ranks better, does not self-collide and, passing every test, ``accept`` takes it."""
        return not seen.self_collides and seen.key < best.key and (
            bool(seen.problems) or self.accept is None or self.accept(trial)
        )

    def kept(self, out: SearchResult, trial: FloatArray, seen: Judgement, what: str) -> None:
        out.u, out.after = (trial if self.stored is None else self.stored(trial)), seen
        out.kept += 1
        if self.log is not None:
            self.log(f"  {what}: {len(seen.problems)} problems, score {seen.score * 1000:.1f} mm")


def search_joints(space: SearchSpace, u: FloatArray, before: Judgement, *, iterations: int = ITERATIONS,
                  seed: int = 0, step: float = STEP, sweeps: int = 0) -> SearchResult:
    """:func:`local_search` from ``u``, then, where problems remain, ``sweeps`` of :func:`coordinate_search`."""
    search = local_search(space, u, before, iterations=iterations, seed=seed, step=step)
    if search.after.problems and sweeps > 0:
        more = coordinate_search(space, search.u, search.after, sweeps=sweeps)
        search = SearchResult(u=more.u, after=more.after, iterations=search.iterations + more.iterations,
                              kept=search.kept + more.kept)
    return search


def local_search(space: SearchSpace, u: FloatArray, before: Judgement, *, iterations: int = ITERATIONS,
                 seed: int = 0, step: float = STEP) -> SearchResult:
    """The (1+1) evolution strategy of the module over ``u[space.columns]``, from ``u`` judged ``before``."""
    rng = np.random.default_rng(seed)
    out = SearchResult(u=np.asarray(u, dtype=np.float64).copy(), after=before)
    sigma = step
    for i in range(iterations):
        trial = out.u.copy()
        trial[space.columns] += rng.normal(0.0, sigma, space.columns.size)
        trial = space.clipped(trial)
        seen = space.judged(trial)
        out.iterations += 1
        if space.keeps(seen, out.after, trial):
            space.kept(out, trial, seen, f"step {i}")
            sigma *= GROW
        else:
            sigma = max(MIN_STEP, sigma * SHRINK)
    return out


def coordinate_search(space: SearchSpace, u: FloatArray, before: Judgement, *, sweeps: int = SWEEPS,
                      step: float = SWEEP_STEP) -> SearchResult:
    """Joint by joint: each of ``u[space.columns]`` turned by +``step``, else by -``step`` (rad), the turn
    kept as :func:`local_search` keeps a step; ``step`` halves each sweep. Stops after a sweep that
    leaves no problem. A finger a random step moves as a whole can need one joint turned alone (a
    distal joint opened out of a thin handle): this finds that in a few dozen judgements."""
    out = SearchResult(u=np.asarray(u, dtype=np.float64).copy(), after=before)
    for sweep in range(sweeps):
        delta = step / 2**sweep
        for c in space.columns:
            for sign in (1.0, -1.0):
                trial = out.u.copy()
                trial[c] = trial[c] + sign * delta
                trial = space.clipped(trial)
                seen = space.judged(trial)
                out.iterations += 1
                if space.keeps(seen, out.after, trial):
                    space.kept(out, trial, seen, f"sweep {sweep}, joint column {int(c)} {sign * delta:+.3f} rad")
                    break
        if not out.after.problems:
            break
    return out
