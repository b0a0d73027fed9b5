"""Every built-in posture is physically sound on the LEAP model (MuJoCo contacts)."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.library import TypeLibrary
from typetele.library.checks import SIZE_CLASS_BOUNDS, characteristic_size, check_postures, check_type

LIBRARY = TypeLibrary.load([])
CASES = [(t.id, hand) for t in LIBRARY for hand in ("leap_right", "leap_left")]


@pytest.mark.parametrize(("type_id", "hand"), CASES)
def test_posture_closes_on_its_object_without_self_collision(type_id: str, hand: str) -> None:
    for report in check_type(LIBRARY.get(type_id), hand, LIBRARY.vectors):
        assert report.ok, report.problems


def test_every_grasp_type_has_a_design_object_of_its_size_class() -> None:
    for kind in LIBRARY:
        if kind.category not in ("general_grasp", "robot_exclusive_grasp"):
            continue
        objects = [o for role in kind.roles.values() for o in role.objects]
        assert objects, f"{kind.id} has no representative object"
        for obj in objects:
            low, high = SIZE_CLASS_BOUNDS[obj.size_class]
            assert low <= characteristic_size(obj) <= high


def test_pinch_apertures_follow_object_size() -> None:
    """A tiny-object pinch closes tighter than a sphere grasp: the gap between the thumb's and the
    index's links (their pads meet in a tip pinch) and between their tip centres, m."""
    import mujoco

    from typetele.kinematics import FingertipFK
    from typetele.library.posture_scene import build_posture_scene
    from typetele.robots import load_hand

    fk = FingertipFK(load_hand("leap_right"))
    scene = build_posture_scene("leap_right")
    model = scene.model

    def geoms(finger: str) -> list[int]:
        return [
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] in scene.finger_bodies(finger) and model.geom_contype[g]
        ]

    def pad_gap(type_id: str) -> float:
        scene.pose(LIBRARY.vectors(type_id, "leap_right").contract)
        return min(
            mujoco.mj_geomDistance(model, scene.data, a, b, 0.2, None) for a in geoms("thumb") for b in geoms("index")
        )

    def tip_gap(type_id: str) -> float:
        tips = fk.positions(LIBRARY.vectors(type_id, "leap_right").contract)
        return float(np.linalg.norm(tips[0] - tips[1]))

    assert pad_gap("tip_pinch") < pad_gap("tripod_pinch") < pad_gap("power_sphere_grasp")
    assert pad_gap("tip_pinch") < 0.001 and tip_gap("tip_pinch") < 0.02


def test_the_checker_catches_a_posture_that_misses_its_object() -> None:
    kind = LIBRARY.get("power_sphere_grasp")
    vectors = LIBRARY.vectors(kind.id, "leap_right")
    role = kind.roles["hand"]
    report = check_postures(
        "leap_right", vectors.stretch, vectors.stretch * 0.99 + 0.0, role.objects, role.finger_roles
    )
    assert not report.ok
    assert any("does not reach" in p for p in report.problems)


def test_the_checker_catches_self_collision() -> None:
    kind = LIBRARY.get("flat_palm_press")
    from typetele.robots import load_hand

    hand = load_hand("leap_right")
    crossed = np.zeros(hand.n_joints)
    crossed[hand.joint_index("if_rot")] = 1.0  # index swings into the middle finger
    crossed[hand.joint_index("mf_rot")] = -1.0
    report = check_postures("leap_right", np.zeros(hand.n_joints), crossed, (), kind.roles["hand"].finger_roles)
    assert any("self-collision" in p for p in report.problems)


def test_trigger_and_pump_fingers_push_their_part_through_its_travel() -> None:
    """The index of trigger_grasp / pump_press_grasp moves its movable part by most of its travel."""
    for type_id in ("trigger_grasp", "pump_press_grasp"):
        kind = LIBRARY.get(type_id)
        part = next(o for o in kind.roles["hand"].objects if o.travel > 0)
        assert part.fingers == ("index",)
        report = check_type(kind, "leap_right", LIBRARY.vectors)[0]
        assert report.ok and "index" in report.touching[1]
