"""Re-run the posture design of built-in types and write the results into their files."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from typetele.errors import UnknownNameError
from typetele.library.checks import check_postures
from typetele.library.design import search_design
from typetele.library.hold_test import hold_test
from typetele.library.library import BUILTIN_DIR
from typetele.robots.hands import load_hand

DESIGN_HAND = "leap_right"
MIRROR_HANDS = ("leap_left",)  # mirror models: the same joint angles give the mirrored posture


def _rounded(names: tuple[str, ...], values: Any) -> dict[str, float]:
    return {name: round(float(v), 4) for name, v in zip(names, values, strict=True)}


def redesign(type_id: str, *, directory: Path = BUILTIN_DIR, log: Callable[[str], None] = print) -> Path:
    """Design every role of built-in type ``type_id`` on the LEAP hands and rewrite its file.

    Attributes, names, descriptions and operator notes in the file are kept; ``objects``,
    ``holds`` and ``postures`` of each role are replaced. Each mirror hand must pass the same
    checks and hold tests. Returns the file written.
    """
    from typetele.library.recipes_leap import RECIPES

    if type_id not in RECIPES:
        raise UnknownNameError("type id with a LEAP design recipe", type_id, RECIPES)
    path = directory / f"{type_id}.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    hand = load_hand(DESIGN_HAND)
    for role_name, recipe in RECIPES[type_id].items():
        result, attempt = search_design(DESIGN_HAND, recipe)
        pair = {
            "stretch": _rounded(hand.joint_names, result.stretch),
            "contract": _rounded(hand.joint_names, result.contract),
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
                "stretch": _rounded(mirror_hand.joint_names, result.stretch),
                "contract": _rounded(mirror_hand.joint_names, result.contract),
            }
        role = data.setdefault("roles", {}).setdefault(role_name, {})
        role["finger_roles"] = dict(recipe.finger_roles)
        role.pop("objects", None)
        role.pop("holds", None)
        if result.objects:
            role["objects"] = [o.as_dict() for o in result.objects]
        if result.holds:
            role["holds"] = [h.as_dict() for h in result.holds]
        role["postures"] = postures
        log(f"{type_id}/{role_name}: designed (variant {attempt}): checks and {len(result.holds)} hold tests pass")
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return path
