"""The joint-space refinement: it keeps only postures the type's own tests rank better, honours couplings,
and `typetele library refine` writes a type file only when fewer tests fail.

Real MuJoCo physics throughout (the hold and function tests); the search runs a few iterations here,
the built-in postures were refined with the command's defaults.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.library import TypeLibrary
from typetele.library.checks import TOUCH_DISTANCE, check_role
from typetele.library.function_test import function_test
from typetele.library.hold_test import hold_test
from typetele.library.library import BUILTIN_DIR
from typetele.library.refine import holding_fingers, judge, pressing_fingers, refine_contract, searched_posture
from typetele.library.transfer import joint_coupling
from typetele.robots.hands import load_hand

LIBRARY = TypeLibrary.load([])
#: the trigger grasp's stored LEAP contract fails its hold test: the spray bottle falls out along -x and -z
STORED_TRIGGER = {
    "mf_mcp": 0.3759, "mf_rot": 0.0, "mf_pip": 0.2913, "mf_dip": 1.3,
    "rf_mcp": 0.3759, "rf_rot": 0.0, "rf_pip": 0.2913, "rf_dip": 1.3,
    "th_cmc": 1.9245, "th_axl": -0.0565, "th_mcp": 1.6184, "th_ipl": -0.2888,
}
#: one the refinement found from it (middle, ring and thumb): it holds the bottle in all six directions (not
#: shipped: the spray task's operators spray less often with it, see README)
REFINED_TRIGGER = {
    "mf_mcp": 0.2955, "mf_rot": -0.0008, "mf_pip": 0.2739, "mf_dip": 1.1112,
    "rf_mcp": 0.4063, "rf_rot": 0.0601, "rf_pip": 0.2513, "rf_dip": 1.5239,
    "th_cmc": 1.8867, "th_axl": 0.0193, "th_mcp": 1.5301, "th_ipl": -0.2595,
}


def _trigger(hand_name: str, joints: dict[str, float]) -> np.ndarray:
    hand = load_hand(hand_name)
    q = LIBRARY.vectors("trigger_grasp", hand_name).contract.copy()
    for name, value in joints.items():
        q[hand.joint_names.index(name)] = value
    return q


def test_the_fingers_searched_are_those_that_hold_not_the_one_on_the_trigger() -> None:
    kind = LIBRARY.get("trigger_grasp")
    assert sorted(holding_fingers(kind, "hand", "leap_right")) == ["middle", "ring", "thumb"]
    # a type whose objects name no fingers searches every finger that is not fixed
    sphere = LIBRARY.get("power_sphere_grasp")
    assert sorted(holding_fingers(sphere, "hand", "allegro_right")) == sorted(load_hand("allegro_right").fingers)


def test_the_finger_on_a_movable_part_is_told_apart() -> None:
    assert pressing_fingers(LIBRARY.get("trigger_grasp"), "hand", "shadow_right") == ["index"]
    assert pressing_fingers(LIBRARY.get("power_sphere_grasp"), "hand", "shadow_right") == []


def test_the_static_checks_say_how_far_a_finger_falls_short() -> None:
    kind = LIBRARY.get("tip_pinch")
    v = LIBRARY.vectors("tip_pinch", "leap_right")
    assert check_role(kind, "hand", "leap_right", v.stretch, v.contract).shortfall == 0.0
    half = v.stretch + 0.5 * (v.contract - v.stretch)  # half closed: the tips stop short of the bead
    report = check_role(kind, "hand", "leap_right", v.stretch, half)
    assert any("does not reach" in p for p in report.problems)
    assert report.shortfall > TOUCH_DISTANCE


def test_the_searched_posture_is_the_one_the_function_test_uses() -> None:
    assert searched_posture(LIBRARY.get("flat_palm_press")) == "stretch"
    assert searched_posture(LIBRARY.get("hook_pull")) == "contract"
    assert searched_posture(LIBRARY.get("trigger_grasp")) == "contract"


def test_judge_ranks_the_stored_trigger_below_the_refined_one() -> None:
    kind = LIBRARY.get("trigger_grasp")
    v = LIBRARY.vectors("trigger_grasp", "leap_right")
    np.testing.assert_allclose(v.contract, _trigger("leap_right", STORED_TRIGGER))
    old = judge(kind, "hand", "leap_right", v.stretch, v.contract)
    new = judge(kind, "hand", "leap_right", v.stretch, _trigger("leap_right", REFINED_TRIGGER))
    assert any("gravity -x" in p for p in old.problems) and any("gravity -z" in p for p in old.problems)
    assert new.problems == ()
    assert new.key < old.key


def test_the_hold_test_reports_how_far_the_closing_moves_the_object() -> None:
    kind = LIBRARY.get("trigger_grasp")
    v = LIBRARY.vectors("trigger_grasp", "leap_right")
    refined = _trigger("leap_right", REFINED_TRIGGER)
    result = hold_test("leap_right", v.stretch, refined, kind.roles["hand"].holds[0])
    assert 0.0 < result.settle_shift < 0.01  # the bottle is pushed a few mm into the wrap
    assert 0.0 <= result.settle_turn < np.radians(5.0)
    assert result.as_dict()["settle_shift_mm"] == pytest.approx(result.settle_shift * 1000, abs=0.01)


def test_a_function_test_says_how_far_it_falls_short() -> None:
    kind = LIBRARY.get("hook_pull")
    v = LIBRARY.vectors("hook_pull", "leap_right")
    done = function_test(kind, "leap_right", v.stretch, v.contract)
    flat = LIBRARY.vectors("flat_palm_press", "leap_right").stretch
    missed = function_test(kind, "leap_right", flat, flat, fixture_from=v.contract)  # a flat hand pulls nothing
    assert done.ok and done.shortfall == 0.0
    opened = float(missed.measures["opened_m"])
    assert not missed.ok and missed.shortfall == pytest.approx((0.06 - opened) / 0.06)


def test_refining_keeps_the_couplings_the_limits_and_never_a_worse_posture() -> None:
    kind = LIBRARY.get("pump_press_grasp")
    hand = load_hand("inspire_right")
    v = LIBRARY.vectors("pump_press_grasp", "inspire_right")
    result = refine_contract(kind, "hand", "inspire_right", v.stretch, v.contract, iterations=4, seed=3)
    assert result.iterations == 4
    assert result.after.key <= result.before.key
    assert not result.after.self_collides
    coupling = joint_coupling(hand)
    assert np.allclose(coupling.joints(coupling.free_part(result.contract)), result.contract, atol=2e-4)
    assert np.all(result.contract >= hand.joint_limits[:, 0]) and np.all(result.contract <= hand.joint_limits[:, 1])
    np.testing.assert_array_equal(result.stretch, np.clip(np.round(v.stretch, 4), *hand.joint_limits.T))


#: a Shadow small-diameter wrap contract that holds the broom handle but whose fore and middle distal
#: phalanges sink 18.5 mm into it (the static check allows 12): a random step moves every joint of
#: every finger at once, and three passes of it did not find a way out; one joint at a time does
DEEP_WRAP = {
    "rh_FFJ4": 0.349066, "rh_FFJ3": 0.1978, "rh_FFJ2": 1.4864, "rh_FFJ1": 1.5081, "rh_MFJ4": 0.349066,
    "rh_MFJ3": 0.0878, "rh_MFJ2": 1.4277, "rh_MFJ1": 1.5164, "rh_RFJ4": -0.349066, "rh_RFJ3": -0.1613,
    "rh_RFJ2": 1.3722, "rh_RFJ1": 1.365, "rh_LFJ5": 0.0, "rh_LFJ4": -0.349066, "rh_LFJ3": 0.4486,
    "rh_LFJ2": 1.3073, "rh_LFJ1": 1.0944, "rh_THJ5": 0.7883, "rh_THJ4": 1.0191, "rh_THJ3": 0.1458,
    "rh_THJ2": 0.1697, "rh_THJ1": 0.5881,
}


def test_coordinate_sweeps_turn_one_joint_at_a_time_out_of_a_thin_handle() -> None:
    kind = LIBRARY.get("small_diameter_wrap")
    hand = load_hand("shadow_right")
    v = LIBRARY.vectors("small_diameter_wrap", "shadow_right")
    deep = v.contract.copy()
    for name, value in DEEP_WRAP.items():
        deep[hand.joint_names.index(name)] = value
    result = refine_contract(kind, "hand", "shadow_right", v.stretch, deep, iterations=0, sweeps=2)
    assert any("presses" in p for p in result.before.problems)
    assert result.after.problems == ()
    assert 0 < result.kept <= result.iterations <= 2 * 2 * 22
    assert not np.array_equal(result.contract, np.round(deep, 4))
    # without the sweeps nothing is searched
    none = refine_contract(kind, "hand", "shadow_right", v.stretch, deep, iterations=0)
    assert none.iterations == 0 and none.after == none.before


def test_a_finger_the_hand_lacks_is_refused() -> None:
    kind = LIBRARY.get("trigger_grasp")
    v = LIBRARY.vectors("trigger_grasp", "allegro_right")
    with pytest.raises(ValueError, match="little"):
        refine_contract(kind, "hand", "allegro_right", v.stretch, v.contract, fingers=["little"], iterations=1)


def test_the_refine_command_repairs_the_trigger_grasp_and_leaves_a_passing_type_alone(tmp_path) -> None:
    folder = tmp_path / "types"
    shutil.copytree(BUILTIN_DIR, folder)
    path = folder / "trigger_grasp.json"
    untouched = (folder / "hook_pull.json").read_text()
    runner = CliRunner()
    result = runner.invoke(app, ["library", "refine", "trigger_grasp", "hook_pull", "--hand", "leap_right",
                                 "--hand", "leap_left", "--iterations", "40", "--dir", str(folder), "--json"])
    report = json.loads(result.stdout.strip().splitlines()[-1])
    rows = {(r["type"], r["hand"]): r for r in report["roles"]}
    assert rows[("trigger_grasp", "leap_right")]["problems_before"]
    assert rows[("trigger_grasp", "leap_right")]["problems"] == [], rows
    # the left hand, a mirror model, takes the right hand's refined angles
    assert rows[("trigger_grasp", "leap_left")]["problems"] == []
    assert result.exit_code == 0, result.output
    written = json.loads(path.read_text())["roles"]["hand"]["postures"]
    assert written["leap_right"]["contract"] == written["leap_left"]["contract"]
    assert {k: written["leap_right"]["contract"][k] for k in STORED_TRIGGER} != STORED_TRIGGER
    assert written["leap_right"]["contract"]["if_mcp"] == LIBRARY.vectors("trigger_grasp", "leap_right").contract[0]
    assert not rows[("hook_pull", "leap_right")]["written"]
    assert json.loads((folder / "hook_pull.json").read_text()) == json.loads(untouched)


def test_the_refine_command_refuses_an_unknown_proof_task(tmp_path) -> None:
    result = CliRunner().invoke(app, ["library", "refine", "trigger_grasp", "--hand", "leap_right",
                                      "--proof", "no_such_task", "--dir", str(tmp_path)])
    assert result.exit_code != 0
    assert "no_such_task" in result.output


def test_a_written_joint_at_its_limit_stays_inside_it(tmp_path) -> None:
    """A posture refined onto a joint limit is written as the limit itself (rounding -0.349066 to -0.3491 put
    four Shadow files outside their limits)."""
    from typetele.library.library import validate_type_files
    from typetele.library.transfer import stored_joints

    hand = load_hand("shadow_right")
    q = hand.joint_limits[:, 0].copy()  # every joint at its lower limit
    stored = stored_joints(hand, q)
    assert all(hand.joint_limits[i, 0] <= stored[name] <= hand.joint_limits[i, 1]
               for i, name in enumerate(hand.joint_names))
    folder = tmp_path / "types"
    shutil.copytree(BUILTIN_DIR, folder)
    path = folder / "hook_grasp.json"
    data = json.loads(path.read_text())
    data["roles"]["hand"]["postures"]["shadow_right"]["contract"] = stored
    path.write_text(json.dumps(data))
    report = validate_type_files([path])
    assert not report.problems, report.problems


def test_a_library_error_crosses_a_process_boundary_whole() -> None:
    """`library test --jobs` runs on worker processes: a bad type file's error must reach the parent
    as itself (it could not be unpickled, and the pool hung)."""
    import pickle

    from typetele.errors import LibraryError, UnknownNameError

    error = pickle.loads(pickle.dumps(LibraryError("a.json", "roles.hand", "bad")))
    assert (error.source, error.field, error.problem) == ("a.json", "roles.hand", "bad")
    unknown = pickle.loads(pickle.dumps(UnknownNameError("hand", "alegro", ["allegro_right"])))
    assert "allegro_right" in str(unknown) and unknown.name == "alegro"


def test_a_trial_proof_runs_the_teleoperation_with_the_posture_it_is_given() -> None:
    """The posture checked reaches the session: an open hand cannot pick the ball up where the stored
    grasp does, through the scripted operator's trial on the same seed."""
    from typetele.library.authoring import trial_proof

    v = LIBRARY.vectors("power_sphere_grasp", "leap_right")
    proof = trial_proof("pick_place", LIBRARY.get("power_sphere_grasp"), "leap_right", v.stretch, v.contract,
                        "contract", (0,), "scripted")
    assert proof(v.contract)
    assert not proof(v.stretch)


def test_a_trial_proof_refuses_a_hand_the_trials_do_not_run() -> None:
    from typetele.errors import TypeteleError
    from typetele.library.authoring import trial_proof

    v = LIBRARY.vectors("power_sphere_grasp", "allegro_right")
    with pytest.raises(TypeteleError, match="LEAP"):
        trial_proof("pick_place", LIBRARY.get("power_sphere_grasp"), "allegro_right", v.stretch, v.contract,
                    "contract", (0,), "scripted")


def test_refining_the_stretch_leaves_the_contract_as_it_was() -> None:
    kind = LIBRARY.get("scissors_grasp")
    v = LIBRARY.vectors("scissors_grasp", "allegro_right")
    result = refine_contract(kind, "hand", "allegro_right", v.stretch, v.contract, which="stretch", iterations=3)
    assert result.which == "stretch"
    limits = load_hand("allegro_right").joint_limits
    np.testing.assert_array_equal(result.contract, np.clip(np.round(v.contract, 4), limits[:, 0], limits[:, 1]))
    with pytest.raises(ValueError, match="which"):
        refine_contract(kind, "hand", "allegro_right", v.stretch, v.contract, which="open", iterations=1)


DEEP_DISK = {
    "thumb_proximal_yaw_joint": 1.1907, "thumb_proximal_pitch_joint": 0.5187, "thumb_intermediate_joint": 0.6919,
    "thumb_distal_joint": 0.346, "index_proximal_joint": 0.3871, "index_intermediate_joint": 0.3664,
    "middle_proximal_joint": 0.3733, "middle_intermediate_joint": 0.3517, "ring_proximal_joint": 0.3967,
    "ring_intermediate_joint": 0.3766, "pinky_proximal_joint": 0.6265, "pinky_intermediate_joint": 0.6212,
}


def test_keep_better_writes_a_posture_that_fails_as_many_tests_by_less(tmp_path) -> None:
    from typetele.library.authoring import refine_postures

    # an Inspire contract pressing 21.5 mm into a jar lid (max 12): one sweep eases it, not yet enough
    data = json.loads((BUILTIN_DIR / "power_disk_grasp.json").read_text(encoding="utf-8"))
    data["roles"]["hand"]["postures"]["inspire_right"]["contract"] = DEEP_DISK
    (tmp_path / "power_disk_grasp.json").write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    stored = (tmp_path / "power_disk_grasp.json").read_text(encoding="utf-8")
    quiet = {"log": lambda _line: None, "directory": tmp_path, "iterations": 0, "sweeps": 1}
    (plain,) = refine_postures("power_disk_grasp", ["inspire_right"], **quiet)
    assert plain["problems"] and plain["score_mm"] < plain["score_before_mm"] and not plain["written"]
    assert (tmp_path / "power_disk_grasp.json").read_text(encoding="utf-8") == stored
    (kept,) = refine_postures("power_disk_grasp", ["inspire_right"], keep_better=True, **quiet)
    assert kept["written"] and kept["problems"] and kept["score_mm"] == plain["score_mm"]
    (again,) = refine_postures("power_disk_grasp", ["inspire_right"], **quiet)  # the next pass starts there
    assert again["score_before_mm"] == kept["score_mm"]


def test_a_posture_kept_on_one_hand_of_a_family_is_tried_on_the_other_by_joint_name() -> None:
    from typetele.library.authoring import in_joint_order

    right, left = load_hand("allegro_right"), load_hand("allegro_left")
    assert right.joint_names != left.joint_names and sorted(right.joint_names) == sorted(left.joint_names)
    q = LIBRARY.vectors("power_sphere_grasp", "allegro_right").contract
    named = dict(zip(right.joint_names, q, strict=True))
    on_left = in_joint_order(named, left)
    for j, name in enumerate(left.joint_names):
        assert on_left[j] == named[name]
    assert not np.array_equal(on_left, q)  # the vector itself would have put each angle on another joint
    with pytest.raises(ValueError, match="thj0"):
        in_joint_order({k: v for k, v in named.items() if k != "thj0"}, left)
