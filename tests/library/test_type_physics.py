"""The types do what their names say, in MuJoCo physics, on a hand given as a parameter.

Hold tests: a grasp type's contract posture, under the simulator's PD control, holds each of its
test objects while gravity points along each of the six palm-frame axes (less than 2 cm of travel
in 1 s). Function tests: the non-grasp types press, poke, pull, sweep and carry. Pair tests: both
hands of a bimanual type on their shared object. Everything runs on the real MuJoCo models.

The suite runs a representative few (a grasp per category on LEAP, the mirror hand, other hands);
every type on every hand is the command ``typetele library test`` (its table: docs/type_tests.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from typetele.library import TypeLibrary
from typetele.library.function_test import function_test
from typetele.library.hold_test import DIRECTIONS, MAX_DISPLACEMENT, hold_test, pair_test

LIBRARY = TypeLibrary.load([])
GRASPS = [t.id for t in LIBRARY if t.category in ("general_grasp", "robot_exclusive_grasp")]
#: (type, role, hand): a general grasp with two objects (bead, ball), a robot-exclusive one on the
#: mirror hand (a hinged pair), a load-bearing wrap, and grasps on other hands than LEAP
HOLD_CASES = [
    ("tip_pinch", "hand", "leap_right"),
    ("scissors_grasp", "hand", "leap_left"),
    ("three_finger_load_bearing_wrap", "hand", "leap_right"),
    ("power_sphere_grasp", "hand", "allegro_right"),
]
#: (type, hand): a palm function and a hook function, on either LEAP hand
FUNCTION_CASES = [("flat_palm_press", "leap_right"), ("hook_pull", "leap_left")]
#: one symmetric and one asymmetric bimanual type
PAIR_CASES = ["bimanual_squeeze", "handover"]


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


@pytest.mark.parametrize(("type_id", "hand"), FUNCTION_CASES)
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


def test_a_tilted_plate_resting_on_its_rim_is_carried_from_below_not_held_from_above() -> None:
    """The Shadow's forearm stands beside its palm, so the left hand's plate settles 13 degrees tilted
    with its rim on the forearm; that contact is under the rim, not on the top face."""
    from typetele.library.function_test import on_top_face

    normal = np.array([0.0, 0.0, 1.0])
    tilt = np.radians(13.0)
    axis = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    centre, half = np.zeros(3), 0.006
    raised_rim = 0.1 * np.array([-np.cos(tilt), 0.0, np.sin(tilt)])  # 10 cm out in the plate's plane, uphill
    rim_below = raised_rim - half * axis  # the underside there
    assert rim_below @ normal > half  # higher than the centre along the palm's normal ...
    assert not on_top_face(rim_below, centre, axis, half, normal)  # ... yet underneath the plate
    assert on_top_face(rim_below + 2 * half * axis, centre, axis, half, normal)  # its top face
    assert on_top_face(half * axis, centre, -axis, half, normal)  # the axis's sign does not matter
    assert not on_top_face(-half * axis, centre, -axis, half, normal)
    kind = LIBRARY.get("palm_up_support")
    v = LIBRARY.vectors(kind.id, "shadow_left")
    result = function_test(kind, "shadow_left", v.stretch, v.contract)
    assert result.ok and result.measures["touched_from_above_by"] == [], result.problems


@pytest.mark.parametrize("type_id", PAIR_CASES)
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


# --------------------------------------------------------------------------- other hands


def test_test_objects_sit_where_the_transfer_puts_its_targets_on_another_hand() -> None:
    """Objects are stored for LEAP; on another hand they are carried by the same palm map as the
    fingertip targets (the hand's own palm frame differs from LEAP's)."""
    from typetele.library.physics import body_in_hand
    from typetele.library.transfer import HandTransfer, palm_map
    from typetele.robots import load_hand

    ball = LIBRARY.get("power_sphere_grasp").roles["hand"].holds[0].bodies[0]
    design = LIBRARY.get("power_sphere_grasp").roles["hand"].objects[0]
    for hand_name in ("shadow_right", "inspire_left"):
        placed = body_in_hand(ball, load_hand(hand_name)).parts[0]
        assert np.allclose(placed.pos, HandTransfer(hand_name).object(design).pos, atol=0.01)
        assert np.linalg.norm(np.subtract(placed.pos, ball.parts[0].pos)) > 0.05  # not LEAP's place
    assert palm_map("leap_right") is None
    assert body_in_hand(ball, load_hand("leap_right")) is ball


def test_a_hand_with_its_palm_fused_into_the_world_builds_as_one_hand() -> None:
    """The Inspire model's palm is its world body: in a scene the palm's geoms ride on a body of
    their own, labelled palm, and the open hand does not collide with itself."""
    import mujoco

    from typetele.library.hold_test import hold_scene
    from typetele.library.physics import PALM

    hold = LIBRARY.get("power_sphere_grasp").roles["hand"].holds[0]
    scene = hold_scene("inspire_right", hold)
    hand = scene.hands[0]
    assert hand.labels[hand.palm_body] == PALM and hand.palm_body != 0
    assert np.any(scene.model.geom_bodyid == hand.palm_body)  # the palm's geoms came along
    assert {"thumb", "index", "little"} <= set(hand.labels.values())
    mujoco.mj_forward(scene.model, scene.data)
    own = [
        c
        for c in scene.data.contact[: scene.data.ncon]
        if scene.model.geom_bodyid[c.geom1] in hand.labels and scene.model.geom_bodyid[c.geom2] in hand.labels
    ]
    assert own == []


@pytest.mark.parametrize("hand_name", ["shadow_right", "shadow_left", "inspire_right", "inspire_left", "allegro_right"])
def test_every_joint_reaches_its_target_in_a_physics_scene(hand_name: str) -> None:
    """Hands are servoed as in the bimanual world: one servo a joint, a mimic joint following its
    leader. The Shadow model's own tendon actuators, left in, held each finger's two distal joints
    0.2-0.6 rad short of every posture; the Inspire's phalanges rang without a rotor inertia. (LEAP
    keeps its own servos and zero rotor inertia, and its thumb tip rings past -0.2 rad: not tested.)"""
    from typetele.library.physics import HandPlacement, build_physics_scene
    from typetele.library.transfer import joint_coupling, open_posture
    from typetele.robots import load_hand

    hand = load_hand(hand_name)
    coupling = joint_coupling(hand)
    bent = coupling.joints(coupling.u_limits[:, 0] + 0.35 * (coupling.u_limits[:, 1] - coupling.u_limits[:, 0]))
    scene = build_physics_scene([HandPlacement(hand_name)])
    placed = scene.hands[0]
    assert len(placed.actuated) == len(coupling.free) + sum(1 for j in range(hand.n_joints)
                                                            if j not in coupling.free and j not in coupling.followers)
    scene.reset([open_posture(hand)])
    scene.command(0, bent)
    scene.step(1.0)
    error = np.abs(scene.data.qpos[placed.qpos] - bent)
    assert error.max() < 0.05, dict(zip(hand.joint_names, np.round(error, 3), strict=True))
