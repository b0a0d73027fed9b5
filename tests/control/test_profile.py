"""The paper's motion profile: acceleration limit, 0.2 m/s cap, rotational speed growth and cap."""

import numpy as np
import pytest

from typetele.control.profile import RotationProfile, TranslationProfile
from typetele.errors import TypeteleError

DT = 0.01


def _run(profile, error0, steps=400):
    """Simulate a point following the profile towards the origin; return velocities (steps, 3)."""
    pos = np.asarray(error0, dtype=float) * -1.0
    v = np.zeros(3)
    out = []
    for _ in range(steps):
        v = profile.step(-pos, v, DT)
        pos = pos + v * DT
        out.append(v.copy())
    return np.array(out), pos


def test_translation_speed_is_capped_at_0_2():
    velocities, pos = _run(TranslationProfile(), [0.5, 0.3, -0.2])
    speeds = np.linalg.norm(velocities, axis=1)
    assert speeds.max() == pytest.approx(0.2, abs=1e-9)
    assert np.linalg.norm(pos) < 2e-3  # it arrives


def test_translation_acceleration_is_limited_both_ways():
    profile = TranslationProfile(max_accel=0.8)
    velocities, _ = _run(profile, [0.4, 0.0, 0.0])
    accel = np.linalg.norm(np.diff(np.vstack([np.zeros(3), velocities]), axis=0), axis=1) / DT
    assert accel.max() <= 0.8 + 1e-6
    speeds = np.linalg.norm(velocities, axis=1)
    assert speeds[0] == pytest.approx(0.8 * DT)  # uniform acceleration from rest
    peak = int(np.argmax(speeds))
    assert np.all(np.diff(speeds[: peak + 1]) >= -1e-12)  # speeds up, then
    assert speeds[-1] < 1e-3  # decelerates to rest at the target


def test_rotation_speed_grows_with_error_and_is_capped():
    profile = RotationProfile(max_speed=1.0, gain=2.0, reference_angle=0.5)
    angles = np.array([0.01, 0.05, 0.1, 0.2, 0.3])
    speeds = np.array([profile.speed(a) for a in angles])
    assert np.all(np.diff(speeds) > 0)
    # the gain (speed per rad) itself grows with the error: faster than proportional
    assert np.all(np.diff(speeds / angles) > 0)
    assert profile.speed(3.0) == pytest.approx(1.0)
    assert profile.speed(1e-4) == 0.0


def test_rotation_step_is_acceleration_limited():
    profile = RotationProfile(max_accel=4.0)
    w = profile.step(np.array([0.0, 0.0, 2.0]), np.zeros(3), DT)
    assert np.linalg.norm(w) == pytest.approx(4.0 * DT)
    assert w[2] > 0


def test_bad_profile_settings_are_rejected():
    with pytest.raises(TypeteleError, match="max_speed"):
        TranslationProfile(max_speed=0.0)
    with pytest.raises(TypeteleError, match="gain"):
        RotationProfile(gain=-1.0)
