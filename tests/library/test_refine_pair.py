"""The pair refinement: both hands of a bimanual type judged and searched together, by the pair test.

Real MuJoCo physics (the pair test with both hand models); the searches run a few iterations here.
"""

from __future__ import annotations

import json
import shutil

import numpy as np

from typetele.library import TypeLibrary
from typetele.library.authoring import refine_postures
from typetele.library.library import BUILTIN_DIR
from typetele.library.refine import Judgement
from typetele.library.refine_pair import ROLE_WEIGHT, judge_pair, refine_pair
from typetele.library.transfer import joint_coupling
from typetele.robots.hands import load_hand

LIBRARY = TypeLibrary.load([])


def _stored(type_id: str, family: str) -> dict[str, dict[str, np.ndarray]]:
    kind = LIBRARY.get(type_id)
    out = {}
    for side in ("left", "right"):
        v = LIBRARY.vectors(type_id, f"{family}_{side}", kind.hand_roles[side])
        out[side] = {"stretch": v.stretch.copy(), "contract": v.contract.copy()}
    return out


def test_a_pair_that_holds_has_no_problems_and_one_left_open_drops_the_box() -> None:
    kind = LIBRARY.get("bimanual_squeeze")
    held = judge_pair(kind, "leap", _stored("bimanual_squeeze", "leap"))
    assert held.problems == ()
    opened = _stored("bimanual_squeeze", "leap")
    opened["left"]["contract"] = opened["left"]["stretch"].copy()
    opened["right"]["contract"] = opened["right"]["stretch"].copy()
    dropped = judge_pair(kind, "leap", opened)
    assert any(p.startswith("pair: gravity") for p in dropped.problems)
    assert dropped.key > held.key


def test_a_role_problem_ranks_above_any_number_of_pair_problems() -> None:
    kind = LIBRARY.get("bimanual_squeeze")
    hand = load_hand("leap_left")
    deep = _stored("bimanual_squeeze", "leap")
    s, c = deep["left"]["stretch"], deep["left"]["contract"]
    deep["left"]["contract"] = np.clip(s + 1.6 * (c - s), *hand.joint_limits.T)  # presses through the box
    judged = judge_pair(kind, "leap", deep)
    role_problems = [p for p in judged.problems if p.startswith(("left: ", "right: "))]
    assert role_problems
    assert judged.penalty == (ROLE_WEIGHT - 1) * len(role_problems)
    six_pair_problems = Judgement(tuple(f"pair: gravity {d}: moves 50 mm (max 20)" for d in "123456"), 0.0)
    assert Judgement(("left: one",), 0.0, ROLE_WEIGHT - 1).key > six_pair_problems.key


def test_a_side_prefixed_self_collision_is_still_a_self_collision() -> None:
    assert Judgement(("left: self-collision at r=1.0: a / b (2.0 mm)",), 0.0).self_collides
    assert Judgement(("self-collision at r=1.0: a / b (2.0 mm)",), 0.0).self_collides
    assert not Judgement(("pair: gravity +x: moves 30 mm (max 20)",), 0.0).self_collides


#: the Allegro handover's stretches before the pair refinement: the giver's (left) ring tip ran 11.7 mm into
#: the receiver's (right) thumb
OVERLAPPING_STRETCH = {
    "left": {"rfj0": -0.2598, "rfj1": 0.3561, "rfj2": -0.1444, "rfj3": -0.227},
    "right": {"thj0": 0.6228, "thj1": 1.163, "thj2": -0.189, "thj3": 1.0215},
}


def test_open_hands_that_overlap_have_their_stretches_searched() -> None:
    kind = LIBRARY.get("handover")
    start = _stored("handover", "allegro")
    for side, joints in OVERLAPPING_STRETCH.items():
        hand = load_hand(f"allegro_{side}")
        for name, value in joints.items():
            start[side]["stretch"][hand.joint_names.index(name)] = value
    result = refine_pair(kind, "allegro", start, iterations=0)
    assert any("run into each other at stretch" in p for p in result.before.problems)
    assert result.which == "stretch"
    assert result.after == result.before


def test_refining_a_pair_never_keeps_a_worse_one_and_keeps_limits_and_couplings() -> None:
    kind = LIBRARY.get("bimanual_squeeze")
    start = _stored("bimanual_squeeze", "leap")
    for side in ("left", "right"):  # half closed: the box slips
        start[side]["contract"] = start[side]["stretch"] + 0.3 * (start[side]["contract"] - start[side]["stretch"])
    result = refine_pair(kind, "leap", start, iterations=4, seed=1)
    assert result.which == "contract"
    assert result.after.key <= result.before.key
    for side in ("left", "right"):
        hand = load_hand(f"leap_{side}")
        kept = result.postures[side]
        np.testing.assert_allclose(kept["stretch"], start[side]["stretch"], atol=1e-4)
        limits = hand.joint_limits
        assert np.all(kept["contract"] >= limits[:, 0] - 1e-9) and np.all(kept["contract"] <= limits[:, 1] + 1e-9)
        coupling = joint_coupling(hand)
        np.testing.assert_allclose(coupling.joints(coupling.free_part(kept["contract"])), kept["contract"], atol=1e-4)
    again = refine_pair(kind, "leap", start, iterations=4, seed=1)
    for side in ("left", "right"):
        np.testing.assert_array_equal(again.postures[side]["contract"], result.postures[side]["contract"])


def test_refine_postures_adds_a_pair_row_for_a_family_given_both_hands(tmp_path) -> None:
    shutil.copy(BUILTIN_DIR / "bimanual_squeeze.json", tmp_path / "bimanual_squeeze.json")
    before = (tmp_path / "bimanual_squeeze.json").read_text(encoding="utf-8")
    rows = refine_postures("bimanual_squeeze", ["leap_right", "leap_left"], directory=tmp_path, iterations=2,
                           log=lambda _line: None)
    pair = [r for r in rows if r["role"] == "pair"]
    assert [(r["hand"], r["problems"], r["written"]) for r in pair] == [("leap", [], False)]
    assert (tmp_path / "bimanual_squeeze.json").read_text(encoding="utf-8") == before
    # one hand of the family only: no pair row
    rows = refine_postures("bimanual_squeeze", ["leap_right"], directory=tmp_path, iterations=2,
                           log=lambda _line: None)
    assert all(r["role"] != "pair" for r in rows)
    assert json.loads((tmp_path / "bimanual_squeeze.json").read_text(encoding="utf-8"))["id"] == "bimanual_squeeze"


def test_the_refine_command_reports_the_pair_and_bounds_its_sweeps(tmp_path) -> None:
    from typer.testing import CliRunner

    from typetele.cli.main import app

    shutil.copy(BUILTIN_DIR / "bimanual_squeeze.json", tmp_path / "bimanual_squeeze.json")
    runner = CliRunner()
    args = ["library", "refine", "bimanual_squeeze", "--hand", "leap_right", "--hand", "leap_left",
            "--iterations", "0", "--dir", str(tmp_path), "--json"]  # 0: the sweeps alone
    done = runner.invoke(app, [*args, "--sweeps", "0"])
    assert done.exit_code == 0, done.output
    report = json.loads(done.stdout[done.stdout.index("{"):])
    pairs = [(r["hand"], r["problems"]) for r in report["roles"] if r["role"] == "pair"]
    assert pairs == [("leap", [])]
    refused = runner.invoke(app, [*args, "--sweeps", "11"])
    assert refused.exit_code != 0 and "sweeps" in refused.output
