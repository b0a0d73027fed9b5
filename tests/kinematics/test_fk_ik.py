"""Fingertip FK and warm-started IK round trips on every hand."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.errors import KinematicsError
from typetele.kinematics import BimanualFingertipFK, FingertipFK, FingertipIK
from typetele.robots import load_hand

HANDS = ["leap_right", "leap_left", "allegro_right", "shadow_left", "inspire_right"]


@pytest.mark.parametrize("name", HANDS)
def test_ik_recovers_fingertips_from_a_perturbed_start(name: str) -> None:
    hand = load_hand(name)
    fk, ik = FingertipFK(hand), FingertipIK(hand)
    rng = np.random.default_rng(7)
    low, high = hand.joint_limits.T
    for _ in range(6):
        q = rng.uniform(low + 0.05 * (high - low), high - 0.05 * (high - low))
        targets = fk.positions(q)
        start = hand.clip(q + rng.normal(0.0, 0.15, q.shape))
        result = ik.solve(targets, start)
        assert result.converged
        assert result.residual < 1e-3
        assert np.all(result.q >= low - 1e-9) and np.all(result.q <= high + 1e-9)
        assert np.abs(fk.positions(result.q) - targets).max() < 1e-3


def test_ik_reports_not_converged_for_an_unreachable_target() -> None:
    hand = load_hand("leap_right")
    ik = FingertipIK(hand, max_iterations=40)
    result = ik.solve(np.array([[1.0, 1.0, 1.0]]), np.zeros(hand.n_joints), fingers=["index"])
    assert not result.converged
    assert result.residual > 0.5


def test_ik_with_frames_matches_orientation_too() -> None:
    hand = load_hand("leap_right")
    fk, ik = FingertipFK(hand), FingertipIK(hand)
    q = np.full(hand.n_joints, 0.4)
    positions, rotations = fk.frames(q)
    result = ik.solve(positions, hand.clip(q + 0.1), rotations=rotations)
    assert result.converged and result.orientation_residual < 5e-3


def test_fk_rejects_a_joint_vector_of_the_wrong_length() -> None:
    fk = FingertipFK(load_hand("leap_right"))
    with pytest.raises(KinematicsError, match=r"expected \(16,\)"):
        fk.positions(np.zeros(15))


def test_bimanual_fk_returns_each_hand_in_its_palm_frame() -> None:
    left, right = load_hand("leap_left"), load_hand("leap_right")
    fk = BimanualFingertipFK(left, right)
    q = np.full(16, 0.3)
    tips_left, tips_right = fk.positions(q, q)
    np.testing.assert_allclose(tips_left, tips_right * np.array([1.0, -1.0, 1.0]), atol=1e-9)
