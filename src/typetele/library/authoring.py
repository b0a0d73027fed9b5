"""Re-run the posture design of built-in types and write the results into their files."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from typetele.errors import TypeteleError, UnknownNameError
from typetele.library.checks import check_postures
from typetele.library.design import design_pair, search_design
from typetele.library.hold_test import hold_test
from typetele.library.library import BUILTIN_DIR
from typetele.library.transfer import stored_joints
from typetele.robots.hands import load_hand

DESIGN_HAND = "leap_right"
MIRROR_HANDS = ("leap_left",)  # mirror models: the same joint angles give the mirrored posture


def redesign(type_id: str, *, directory: Path = BUILTIN_DIR, log: Callable[[str], None] = print) -> Path:
    """Design every role of built-in type ``type_id`` on the LEAP hands and rewrite its file.

    Attributes, names, descriptions, operator notes and other hands' postures in the file are
    kept; ``objects``, ``holds`` and the LEAP ``postures`` of each role are replaced. Each mirror
    hand must pass the same checks and hold tests. Returns the file written.
    """
    from typetele.library.recipes_leap import PAIRS, RECIPES

    if type_id not in RECIPES:
        raise UnknownNameError("type id with a LEAP design recipe", type_id, RECIPES)
    path = directory / f"{type_id}.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    hand = load_hand(DESIGN_HAND)
    designed = {}
    for role_name, recipe in RECIPES[type_id].items():
        result, attempt = search_design(DESIGN_HAND, recipe)
        designed[role_name] = result
        pair = {
            "stretch": stored_joints(hand, result.stretch),
            "contract": stored_joints(hand, result.contract),
        }
        postures = {DESIGN_HAND: pair}
        for mirror in MIRROR_HANDS:
            mirror_hand = load_hand(mirror)
            report = check_postures(mirror, result.stretch, result.contract, result.objects, recipe.finger_roles)
            problems = list(report.problems)
            for hold in result.holds:
                problems += hold_test(mirror, result.stretch, result.contract, hold).problems
            if problems:
                raise RuntimeError(f"{type_id}/{role_name} fails on {mirror}: {problems}")
            postures[mirror] = {
                "stretch": stored_joints(mirror_hand, result.stretch),
                "contract": stored_joints(mirror_hand, result.contract),
            }
        role = data.setdefault("roles", {}).setdefault(role_name, {})
        role["finger_roles"] = dict(recipe.finger_roles)
        role.pop("objects", None)
        role.pop("holds", None)
        if result.objects:
            role["objects"] = [o.as_dict() for o in result.objects]
        if result.holds:
            role["holds"] = [h.as_dict() for h in result.holds]
        # other hands' postures (derived by ``library transfer``) are kept; re-run the transfer after a redesign
        role["postures"] = {**role.get("postures", {}), **postures}
        log(f"{type_id}/{role_name}: designed (variant {attempt}): checks and {len(result.holds)} hold tests pass")
    if type_id in PAIRS:
        sides = data["hand_roles"]
        pair = design_pair(
            {side: designed[role].objects for side, role in sides.items()},
            PAIRS[type_id],
            role_holds={side: designed[role].holds for side, role in sides.items()},
        )
        data["pair"] = pair.as_dict()
        log(f"{type_id}: pair placed (palms {', '.join(sorted(pair.palms))}, {len(pair.bodies)} shared bodies)")
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return path


def task_proof(task: str, type_id: str, hand_name: str, stretch, contract, which: str,  # type: ignore[no-untyped-def]
               seeds: tuple[int, ...]) -> Callable[[Any], bool]:
    """A check for :func:`~typetele.library.refine.refine_contract`: the scripted solution of ``task``
    succeeds on every seed in ``seeds`` with ``type_id``'s ``which`` posture ("stretch" or "contract",
    rad) on ``hand_name`` replaced by the one checked (the other as given)."""
    from typetele.sim.scripted import ScriptedRunner
    from typetele.sim.tasks import make_task

    family, side = hand_name.rsplit("_", 1)
    runner = ScriptedRunner(make_task(task), hand=family)

    def passes(q) -> bool:  # type: ignore[no-untyped-def]
        pair = {"stretch": stretch, "contract": contract, which: q}
        runner.postures.override(type_id, side, pair["stretch"], pair["contract"])  # type: ignore[arg-type]
        return all(runner.run(seed).success for seed in seeds)

    return passes


def trial_proof(task: str, kind, hand_name: str, stretch, contract, which: str,  # type: ignore[no-untyped-def]
                seeds: tuple[int, ...], operator: str) -> Callable[[Any], bool]:
    """A check for :func:`~typetele.library.refine.refine_contract` through the whole teleoperation
    pipeline: ``operator`` (``scripted`` or ``practised``) runs type-guided trials of ``task`` on
    ``seeds`` (tuning seeds, not an evaluation split) with type ``kind`` in the library, and a posture
    passes when at least as many succeed as with the postures given (``which`` replaced by the one
    checked)."""
    from typetele.experiment.runner import retrieve_plans
    from typetele.experiment.trial import TrialContext, TrialSpec, run_trial
    from typetele.library.schema import parse_type

    if hand_name.rsplit("_", 1)[0] != "leap":
        raise TypeteleError(f"teleoperation trials run LEAP hands, not {hand_name}")
    context = TrialContext(retrieve_plans([task]))
    library = context.library
    data = kind.as_dict()

    def successes(pair: dict[str, Any]) -> int:
        changed = json.loads(json.dumps(data))
        for role in changed["roles"].values():
            for key in ("stretch", "contract"):
                if hand_name in role.get("postures", {}):
                    role["postures"][hand_name][key] = stored_joints(load_hand(hand_name), pair[key])
        context.library = library.with_type(parse_type(changed, f"<{kind.id} on trial>"))
        context._plans.clear()  # plans hold their types: rebuild them on the changed library
        return sum(run_trial(context, TrialSpec(task, "type_guided", seed, operator))[0].success for seed in seeds)

    given = successes({"stretch": stretch, "contract": contract})

    def passes(q) -> bool:  # type: ignore[no-untyped-def]
        return successes({"stretch": stretch, "contract": contract, which: q}) >= given

    return passes


def in_joint_order(named: dict[str, float], hand) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``{joint name: rad}`` as a (n_joints,) vector in ``hand``'s joint order: the two hands of a family
    share joint names, not always their order (Allegro's left model lists the ring finger first)."""
    missing = [j for j in hand.joint_names if j not in named]
    if missing:
        raise ValueError(f"{hand.name} joints {missing} are not among {sorted(named)}")
    return np.array([named[j] for j in hand.joint_names], dtype=np.float64)


def _store(data: dict[str, Any], role: str, hand_name: str, pair: dict[str, Any]) -> None:
    """Write ``pair`` ({"stretch"|"contract": (n_joints,) rad}) as ``hand_name``'s postures of ``role`` into
    ``data`` (a type file's JSON)."""
    stored = data["roles"][role]["postures"][hand_name]
    for key, q in pair.items():
        stored[key] = stored_joints(load_hand(hand_name), q)


def _row(type_id: str, role: str, hand: str, written: bool, before, after) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """One row of :func:`refine_postures` from the judgements ``before`` and ``after``."""
    return {"type": type_id, "role": role, "hand": hand, "written": written,
            "problems_before": list(before.problems), "problems": list(after.problems),
            "score_before_mm": round(before.score * 1000, 1), "score_mm": round(after.score * 1000, 1)}


def _refine_pair_stage(kind, family: str, data: dict[str, Any], iterations: int, seed: int,  # type: ignore[no-untyped-def]
                       sweeps: int, log: Callable[[str], None]) -> dict[str, Any]:
    """Refine both hands of ``family`` together when ``kind``'s pair test fails; write them into ``data``
    (the type file's JSON) when fewer problems remain. Returns the row of ``refine_postures``."""
    from typetele.library.library import TypeLibrary
    from typetele.library.refine_pair import judge_pair, refine_pair

    library = TypeLibrary([kind])
    hands = {side: f"{family}_{side}" for side in ("left", "right")}
    postures = {}
    for side, hand_name in hands.items():
        v = library.vectors(kind.id, hand_name, kind.hand_roles[side])
        postures[side] = {"stretch": v.stretch, "contract": v.contract}
    before = after = judge_pair(kind, family, postures)
    if any(p.startswith("pair: ") for p in before.problems):
        log(f"{kind.id} pair on {family}: {len(before.problems)} problems, refining both hands")
        result = refine_pair(kind, family, postures, iterations=iterations, seed=seed, sweeps=sweeps, log=log)
        postures, after = result.postures, result.after
    written = after.key[0] < before.key[0]  # fewer failures, a role's own counted as ROLE_WEIGHT
    if written:
        for side, hand_name in hands.items():
            _store(data, kind.hand_roles[side], hand_name, postures[side])
    log(f"{kind.id} pair on {family}: {len(before.problems)} -> {len(after.problems)} problems"
        f"{' (written)' if written else ''}")
    return _row(kind.id, "pair", family, written, before, after)


def refine_postures(
    type_id: str,
    hands: list[str],
    *,
    role: str | None = None,
    directory: Path = BUILTIN_DIR,
    iterations: int = 80,
    seed: int = 0,
    fingers: list[str] | None = None,
    proof: str | None = None,
    proof_seeds: tuple[int, ...] = (0,),
    proof_operator: str | None = None,
    sweeps: int = 0,
    keep_better: bool = False,
    log: Callable[[str], None] = print,
) -> list[dict[str, Any]]:
    """Refine the stored contract postures of ``type_id`` on ``hands`` and write the improved ones into its file.

    :func:`~typetele.library.refine.refine_contract` searches each role and hand that fails a test; a
    posture kept on one hand of a family is tried first on the family's other hands (a mirror model
    takes the same angles). With ``proof``, a posture passing every test must also let that task's
    scripted solution succeed on ``proof_seeds``, or with ``proof_operator`` succeed in as many of
    that operator's teleoperation trials on those seeds as the stored posture (:func:`trial_proof`).
    ``sweeps`` coordinate sweeps follow the random search where problems remain. A posture is written
    when fewer tests fail, or with ``keep_better`` when as many fail by less (so a next pass starts there).
    A stretch posture still overlapping an object is then searched too. A bimanual type given both
    hands of a family (and no ``role``) whose pair test still fails then has both hands searched
    together (:func:`~typetele.library.refine_pair.refine_pair`). Returns one row per role and hand
    (and per pair, role ``"pair"``, hand the family): problems before and after, the score (mm) and
    whether it was written."""
    from typetele.library.library import TypeLibrary, load_type_file
    from typetele.library.refine import judge, refine_contract, searched_posture
    from typetele.library.transfer import as_stored

    path = directory / f"{type_id}.json"
    if not path.is_file():
        raise UnknownNameError("type file", str(path), sorted(p.stem for p in directory.glob("*.json")))
    kind = load_type_file(path)
    library = TypeLibrary([kind])
    data = json.loads(path.read_text(encoding="utf-8"))
    roles = [role] if role is not None else [r for r in kind.roles if any(h in kind.roles[r].postures for h in hands)]
    rows: list[dict[str, Any]] = []
    for role_name in roles:
        if role_name not in kind.roles:
            raise UnknownNameError(f"role of {type_id}", role_name, list(kind.roles))
        kept: dict[str, Any] = {}  # family -> {joint name: rad} of the postures passing on one of its hands
        for hand_name in hands:
            hand = load_hand(hand_name)
            v = library.vectors(type_id, hand_name, role_name)
            accept = None
            if proof is not None:
                which = searched_posture(kind)
                accept = (task_proof(proof, type_id, hand_name, v.stretch, v.contract, which, proof_seeds)
                          if proof_operator is None else
                          trial_proof(proof, kind, hand_name, v.stretch, v.contract, which, proof_seeds,
                                      proof_operator))
            before = judge(kind, role_name, hand_name, v.stretch, v.contract)
            pair, after = {"stretch": v.stretch, "contract": v.contract}, before
            family = hand_name.rsplit("_", 1)[0]
            if before.problems and family in kept:
                tried = {k: as_stored(hand, in_joint_order(named, hand)) for k, named in kept[family].items()}
                seen = judge(kind, role_name, hand_name, tried["stretch"], tried["contract"])
                if not seen.problems and (accept is None or accept(tried[searched_posture(kind)])):
                    pair, after = tried, seen
            if after.problems:
                log(f"{type_id}/{role_name} on {hand_name}: {len(before.problems)} problems, refining")
                result = refine_contract(kind, role_name, hand_name, v.stretch, v.contract, fingers=fingers,
                                         iterations=iterations, seed=seed, accept=accept, sweeps=sweeps, log=log)
                if any("stretch posture already overlaps" in p for p in result.after.problems) and accept is None:
                    log(f"{type_id}/{role_name} on {hand_name}: the stretch overlaps an object, refining it")
                    result = refine_contract(kind, role_name, hand_name, result.stretch, result.contract,
                                             fingers=fingers, iterations=iterations, seed=seed, which="stretch",
                                             sweeps=sweeps, log=log)
                pair, after = {"stretch": result.stretch, "contract": result.contract}, result.after
            # fewer failures; with keep_better also as many that miss by less (a start for the next pass)
            written = len(after.problems) < len(before.problems) or (keep_better and after.key < before.key)
            if written:
                _store(data, role_name, hand_name, pair)
            if not after.problems:
                kept.setdefault(family, {k: dict(zip(hand.joint_names, q, strict=True)) for k, q in pair.items()})
            rows.append(_row(type_id, role_name, hand_name, written, before, after))
            log(f"{type_id}/{role_name} on {hand_name}: {len(before.problems)} -> {len(after.problems)} problems"
                f"{' (written)' if written else ''}")
    from typetele.library.schema import parse_type

    if kind.pair is not None and role is None:
        for family in dict.fromkeys(h.rsplit("_", 1)[0] for h in hands):
            if all(f"{family}_{side}" in hands for side in ("left", "right")):
                rows.append(_refine_pair_stage(parse_type(data, str(path)), family, data, iterations, seed, sweeps,
                                               log))
    if any(row["written"] for row in rows):
        parse_type(data, str(path))  # the same validation as any type file
        path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return rows
