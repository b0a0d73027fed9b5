"""The robot station's twist guard: caps, the ramp up from rest, immediate stops and the workspace box."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.control.safety import WorkspaceBox
from typetele.errors import TypeteleError
from typetele.station.guard import GuardConfig, TwistGuard

Z = np.zeros(3)


def test_speed_is_capped_and_ramped_up_from_rest() -> None:
    guard = TwistGuard(GuardConfig(max_linear_speed=0.3, max_linear_accel=4.0))
    first = guard.filter(np.array([1.0, 0, 0]), Z, now=0.0)
    assert first[0] == pytest.approx(0.04)  # 4 m/s^2 over the default 10 ms
    t, twist = 0.0, first
    for _ in range(20):
        t += 0.01
        twist = guard.filter(np.array([1.0, 0, 0]), Z, now=t)
    assert twist[0] == pytest.approx(0.3)  # the cap, not the 1 m/s asked for
    assert guard.limited == 21


def test_angular_speed_is_capped() -> None:
    guard = TwistGuard(GuardConfig(max_angular_speed=1.5, max_angular_accel=1e6))
    twist = guard.filter(Z, np.array([0, 0, 5.0]), now=0.0)
    assert np.linalg.norm(twist[3:]) == pytest.approx(1.5)


def test_a_twist_within_bounds_passes_unchanged() -> None:
    guard = TwistGuard()
    t = 0.0
    for _ in range(10):
        twist = guard.filter(np.array([0.05, 0, 0]), np.array([0, 0.1, 0]), now=t)
        t += 0.01
    np.testing.assert_allclose(twist, [0.05, 0, 0, 0, 0.1, 0])
    limited = guard.limited
    guard.filter(np.array([0.05, 0, 0]), np.array([0, 0.1, 0]), now=t)
    assert guard.limited == limited


def test_a_zero_twist_stops_at_once_and_motion_ramps_again() -> None:
    guard = TwistGuard()
    for i in range(30):
        guard.filter(np.array([0.2, 0, 0]), Z, now=0.01 * i)
    assert guard.applied[0] == pytest.approx(0.2)
    assert not np.any(guard.filter(Z, Z, now=0.31))
    assert not guard.moving
    assert guard.filter(np.array([0.2, 0, 0]), Z, now=0.32)[0] == pytest.approx(0.04)


def test_the_box_stops_outward_motion_only() -> None:
    box = WorkspaceBox(np.array([-0.5, -0.5, 0.1]), np.array([0.5, 0.5, 0.8]))
    guard = TwistGuard(GuardConfig(max_linear_accel=1e6), workspace=box)
    below = np.array([0.0, 0.0, 0.05])
    twist = guard.filter(np.array([0.1, 0.0, -0.1]), Z, now=0.0, position=below)
    np.testing.assert_allclose(twist[:3], [0.1, 0.0, 0.0])  # down is refused, sideways is not
    twist = guard.filter(np.array([0.1, 0.0, 0.1]), Z, now=0.01, position=below)
    np.testing.assert_allclose(twist[:3], [0.1, 0.0, 0.1])  # back up into the box is allowed


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_bounds_are_refused(bad: float) -> None:
    with pytest.raises(TypeteleError, match="max_linear_speed"):
        GuardConfig(max_linear_speed=bad)
