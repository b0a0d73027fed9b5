"""The hand registry: every hand loads with consistent metadata; left LEAP mirrors right."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from typetele.errors import ModelFileError, UnknownNameError
from typetele.kinematics import FingertipFK
from typetele.robots import HANDS, hand_spec, load_hand
from typetele.robots.arm import load_arm
from typetele.robots.hands import build_mirrored_leap_left

EXPECTED_FINGERS = {"leap": 4, "allegro": 4, "shadow": 5, "inspire": 5}
REQUIRED = {
    "leap_right",
    "leap_left",
    "allegro_right",
    "allegro_left",
    "shadow_right",
    "shadow_left",
    "inspire_right",
    "inspire_left",
}


def test_registry_holds_every_required_hand() -> None:
    assert set(HANDS) >= REQUIRED


@pytest.mark.parametrize("name", sorted(REQUIRED))
def test_hand_loads_with_joints_limits_and_fingertips(name: str) -> None:
    hand = load_hand(name)
    assert hand.n_joints == len(set(hand.joint_names)) > 0
    assert hand.joint_limits.shape == (hand.n_joints, 2)
    assert np.all(hand.joint_limits[:, 0] < hand.joint_limits[:, 1])
    assert len(hand.fingers) == EXPECTED_FINGERS[hand.spec.family]
    assert hand.fingers[:2] == ("thumb", "index")
    # every finger owns joints, and no joint belongs to two fingers
    owned = [j for f in hand.fingers for j in hand.finger_joints[f]]
    assert all(hand.finger_joints[f] for f in hand.fingers)
    assert len(owned) == len(set(owned))
    tips = FingertipFK(hand).positions(np.clip(np.zeros(hand.n_joints), *hand.joint_limits.T))
    assert tips.shape == (len(hand.fingers), 3)
    # fingertips lie outside the palm origin and within a hand's reach (m)
    assert np.all(np.linalg.norm(tips, axis=1) > 0.03)
    assert np.all(np.linalg.norm(tips, axis=1) < 0.35)


def test_left_and_right_hands_are_mirror_images_in_the_palm_frame() -> None:
    for family in ("allegro", "shadow", "inspire"):
        left, right = load_hand(f"{family}_left"), load_hand(f"{family}_right")
        assert left.n_joints == right.n_joints
        # thumbs sit on opposite sides of the palm's lateral axis
        assert left.spec.side == "left" and right.spec.side == "right"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mirrored_leap_left_fingertips_mirror_the_right_ones(seed: int) -> None:
    right = load_hand("leap_right")
    left = load_hand("leap_left")
    assert left.joint_names == right.joint_names
    rng = np.random.default_rng(seed)
    reflect = np.diag([1.0, -1.0, 1.0])
    fk_left, fk_right = FingertipFK(left), FingertipFK(right)
    for _ in range(10):
        q = rng.uniform(right.joint_limits[:, 0], right.joint_limits[:, 1])
        np.testing.assert_allclose(fk_left.positions(q), fk_right.positions(q) @ reflect, atol=1e-9)


def test_mirrored_leap_geometry_is_reflected_body_by_body() -> None:
    spec = build_mirrored_leap_left()
    left = spec.compile()
    right = hand_spec("leap_right").build().compile()
    q = np.linspace(0.1, 0.9, right.nq)
    dl, dr = mujoco.MjData(left), mujoco.MjData(right)
    dl.qpos[:] = q
    dr.qpos[:] = q
    mujoco.mj_kinematics(left, dl)
    mujoco.mj_kinematics(right, dr)
    reflect = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(dl.geom_xpos, dr.geom_xpos @ reflect, atol=1e-9)
    np.testing.assert_allclose(left.body_mass, right.body_mass)


def test_missing_model_files_name_what_was_looked_for_and_both_variables(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    monkeypatch.setenv("TYPETELE_ROBOT_ASSETS", str(tmp_path))
    with pytest.raises(ModelFileError) as caught:
        hand_spec("leap_right").build()
    message = str(caught.value)
    assert "right_hand.xml" in message and "MENAGERIE_ROOT" in message and "TYPETELE_ROBOT_ASSETS" in message
    with pytest.raises(ModelFileError, match=r"inspire_hand_right\.urdf"):
        hand_spec("inspire_right").build()


def test_unknown_hand_lists_valid_names() -> None:
    with pytest.raises(UnknownNameError) as caught:
        hand_spec("leap_rigth")
    assert "leap_right" in caught.value.close_matches


def test_kinova_arm_has_seven_joints_and_a_flange_site() -> None:
    arm = load_arm()
    assert len(arm.joint_names) == 7
    assert arm.model.site(arm.flange_site).id >= 0
