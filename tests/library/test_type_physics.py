"""The types do what their names say, in MuJoCo physics, on a hand given as a parameter.

Hold tests: each grasp type's contract posture, under the simulator's PD control, holds each
of its test objects while gravity points along each of the six palm-frame axes (less than
2 cm of travel in 1 s). Function tests: the non-grasp types press, poke, pull, sweep and carry.
Pair tests: both hands of a bimanual type on their shared object. Everything runs on the real
MuJoCo models; the cases are parametrised by hand model, so another hand is one more entry.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from typetele.library import TypeLibrary
from typetele.library.function_test import function_test
from typetele.library.hold_test import DIRECTIONS, MAX_DISPLACEMENT, hold_test, pair_test
from typetele.library.taxonomy import is_bimanual

LIBRARY = TypeLibrary.load([])
HANDS = ("leap_right", "leap_left")
GRASPS = [t.id for t in LIBRARY if t.category in ("general_grasp", "robot_exclusive_grasp")]
NON_GRASPS = [t.id for t in LIBRARY if t.category == "non_grasp"]
BIMANUAL = [t.id for t in LIBRARY if is_bimanual(t.category)]
HOLD_CASES = [
    (t.id, role, hand)
    for t in LIBRARY
    for role, r in t.roles.items()
    if r.holds
    for hand in HANDS
    if hand in r.postures
]


@pytest.mark.parametrize(("type_id", "role", "hand"), HOLD_CASES)
def test_contract_posture_holds_every_test_object_in_six_gravity_directions(type_id: str, role: str, hand: str) -> None:
    v = LIBRARY.vectors(type_id, hand, role)
    for hold in LIBRARY.get(type_id).roles[role].holds:
        result = hold_test(hand, v.stretch, v.contract, hold)
        assert set(result.displacement) == set(DIRECTIONS)
        assert result.ok, (hold.name, result.problems)
        assert max(result.displacement.values()) < MAX_DISPLACEMENT


def test_every_grasp_type_has_hold_tests() -> None:
    for type_id in GRASPS:
        assert LIBRARY.get(type_id).roles["hand"].holds, type_id


def test_the_test_objects_span_what_the_attributes_name() -> None:
    def bodies(type_id: str):
        return [b for h in LIBRARY.get(type_id).roles["hand"].holds for b in h.bodies]

    sizes = sorted(b.parts[0].size[0] for b in bodies("tip_pinch"))
    assert sizes[0] <= 0.004 and sizes[-1] >= 0.01  # a few-mm bead and a 2 cm ball
    assert max(b.mass for b in bodies("hook_grasp")) >= 2.0  # a bag handle carrying 2 kg
    assert max(b.mass for b in bodies("three_finger_load_bearing_wrap")) >= 1.6  # a kettle handle
    plate = bodies("wide_span_grasp")[0].parts[0]
    assert plate.shape == "cylinder" and 2 * plate.size[0] > 0.2  # a plate over 20 cm
    assert any(p.shape == "loop" for b in bodies("curved_handle_grasp") for p in b.parts)  # a loop handle
    halves = bodies("scissors_grasp")
    assert len(halves) == 2 and halves[1].hinge is not None and halves[1].hinge.to == halves[0].name
    assert all(any(p.shape == "loop" for p in half.parts) for half in halves)  # the finger loops
    assert len(LIBRARY.get("dual_object_grasp").roles["hand"].holds[0].bodies) == 2  # two objects at once


def test_the_hold_test_fails_a_posture_that_does_not_grasp() -> None:
    """The stretch posture held as the contract lets the ball fall: the test can fail."""
    v = LIBRARY.vectors("power_sphere_grasp", "leap_right")
    hold = LIBRARY.get("power_sphere_grasp").roles["hand"].holds[0]
    result = hold_test("leap_right", v.stretch, v.stretch, hold)
    assert not result.ok
    assert max(result.displacement.values()) > 5 * MAX_DISPLACEMENT


def test_a_heavier_load_than_the_type_is_for_slips_out() -> None:
    """The tip pinch holds a 5 g ball, not a 2 kg one: displacement is measured, not assumed."""
    v = LIBRARY.vectors("tip_pinch", "leap_right")
    ball = next(h for h in LIBRARY.get("tip_pinch").roles["hand"].holds if h.name == "ball")
    heavy = dataclasses.replace(ball, bodies=(dataclasses.replace(ball.bodies[0], mass=2.0),))
    assert not hold_test("leap_right", v.stretch, v.contract, heavy).ok


# --------------------------------------------------------------------------- the named redesigns


def _flexion(type_id: str, which: str, prefix: str) -> float:
    v = LIBRARY.vectors(type_id, "leap_right")
    q = getattr(v, which)
    return float(sum(q[v.joint_names.index(f"{prefix}_{j}")] for j in ("pip", "dip")))


def test_hook_bends_its_middle_and_end_joints_round_the_handle() -> None:
    for prefix in ("if", "mf", "rf"):
        assert _flexion("hook_grasp", "contract", prefix) > 2.5  # rad (0.47 before)


def test_tip_pinch_brings_the_tip_centres_together() -> None:
    from typetele.kinematics import FingertipFK
    from typetele.robots import load_hand

    tips = FingertipFK(load_hand("leap_right")).positions(LIBRARY.vectors("tip_pinch", "leap_right").contract)
    assert np.linalg.norm(tips[0] - tips[1]) < 0.02  # m (3.4 cm before)


def test_press_and_sweep_are_flat_while_the_operator_hand_is_open() -> None:
    for type_id in ("flat_palm_press", "edge_sweep", "palm_up_support"):
        v = LIBRARY.vectors(type_id, "leap_right")
        flexion = [
            v.stretch[v.joint_names.index(f"{p}_{j}")] for p in ("if", "mf", "rf") for j in ("mcp", "pip", "dip")
        ]
        assert max(abs(f) for f in flexion) < 0.05, type_id
    sweep = LIBRARY.vectors("edge_sweep", "leap_right")
    assert sweep.contract[sweep.joint_names.index("mf_pip")] > 0.2  # closing cups the fingers


def test_wide_span_presses_on_opposite_edges_of_the_plate() -> None:
    from typetele.library.posture_scene import build_posture_scene

    kind = LIBRARY.get("wide_span_grasp")
    plate = kind.roles["hand"].objects[0]
    v = LIBRARY.vectors(kind.id, "leap_right")
    scene = build_posture_scene("leap_right", [plate])
    thumb = scene.distance_to_objects(v.contract, scene.finger_bodies("thumb"))
    ring = scene.distance_to_objects(v.contract, scene.finger_bodies("ring"))
    assert thumb < 0.002 and ring < 0.002
    from typetele.kinematics import FingertipFK
    from typetele.robots import load_hand

    tips = FingertipFK(load_hand("leap_right")).positions(v.contract)
    assert np.linalg.norm(tips[0, :2] - tips[3, :2]) > 0.2  # across the plate, not on its face


# --------------------------------------------------------------------------- function and pair tests


@pytest.mark.parametrize(("type_id", "hand"), [(t, h) for t in NON_GRASPS for h in HANDS])
def test_non_grasp_type_does_its_job(type_id: str, hand: str) -> None:
    kind = LIBRARY.get(type_id)
    v = LIBRARY.vectors(type_id, hand)
    result = function_test(kind, hand, v.stretch, v.contract)
    assert result.ok, result.problems


def test_function_tests_fail_the_wrong_posture() -> None:
    """A poke with every finger straight touches the panel; a press with a fist misses with the palm;
    a flat hand where the hook would be does not open the drawer."""
    poke = LIBRARY.get("index_poke")
    flat = LIBRARY.vectors("flat_palm_press", "leap_right").stretch
    wrong = function_test(poke, "leap_right", flat, flat)
    assert not wrong.ok and set(wrong.measures["panel_touched_by"]) - {"index"}
    press = LIBRARY.get("flat_palm_press")
    fist = LIBRARY.vectors("small_diameter_wrap", "leap_right").contract
    assert not function_test(press, "leap_right", fist, fist).ok
    hook = LIBRARY.get("hook_pull")
    hooked = LIBRARY.vectors("hook_pull", "leap_right").contract
    result = function_test(hook, "leap_right", flat, flat, fixture_from=hooked)  # the hook's drawer, a flat hand
    assert not result.ok and result.measures["opened_m"] < 0.02


@pytest.mark.parametrize("type_id", BIMANUAL)
def test_bimanual_pair_holds_its_shared_object(type_id: str) -> None:
    kind = LIBRARY.get(type_id)
    assert kind.pair is not None and set(kind.pair.palms) == {"left", "right"}
    result = pair_test(kind, "leap", LIBRARY.vectors)
    assert result.ok, result.problems
    touched = {label.split(":")[0] for labels in result.touching.values() for label in labels}
    assert touched == {"left", "right"}  # both roles on the shared object(s)


# --------------------------------------------------------------------------- the designer


def test_the_designer_presses_on_until_the_hold_test_passes() -> None:
    """The wide span's plate slips at the recipe's first squeeze; the designer presses further and
    keeps the first design that holds, not the first touch."""
    from typetele.library.design import search_design
    from typetele.library.recipes_leap import RECIPES

    log: list[str] = []
    result, attempt = search_design("leap_right", RECIPES["wide_span_grasp"]["hand"], attempts=0, log=log.append)
    assert attempt == 0
    assert "hold plate" in log[0] and log[-1].endswith("ok")
    assert len(log) >= 2
    for hold in result.holds:
        assert hold_test("leap_right", result.stretch, result.contract, hold).ok


def test_every_type_says_what_the_operator_does() -> None:
    for kind in LIBRARY:
        assert set(kind.operator) == {"open", "close"}, kind.id
        assert kind.operator["open"] != kind.operator["close"]
