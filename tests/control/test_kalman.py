"""The Kalman filter smooths the velocity signal and converges to a steady one."""

import numpy as np
import pytest

from typetele.control.kalman import VelocityKalman
from typetele.errors import TypeteleError


def test_noise_is_reduced_and_the_mean_is_kept():
    rng = np.random.default_rng(0)
    kf = VelocityKalman(6, process_var=0.02, measurement_var=0.0025)
    truth = np.array([0.1, -0.05, 0.0, 0.2, 0.0, -0.1])
    raw = truth + rng.normal(0.0, 0.05, size=(2000, 6))
    filtered = np.array([kf.update(z, 0.01) for z in raw])
    tail_raw, tail_f = raw[500:], filtered[500:]
    assert np.std(tail_f - truth) < 0.5 * np.std(tail_raw - truth)
    np.testing.assert_allclose(tail_f.mean(axis=0), truth, atol=0.01)


def test_a_step_is_followed_smoothly():
    kf = VelocityKalman(1, process_var=4.0, measurement_var=0.01)
    out = np.array([kf.update(np.array([1.0]), 0.01)[0] for _ in range(200)])
    assert 0.0 < out[0] < 1.0
    assert np.all(np.diff(out) >= 0)
    assert out[-1] == pytest.approx(1.0, abs=1e-3)


def test_shape_and_variance_checks():
    with pytest.raises(TypeteleError, match="shape"):
        VelocityKalman(6).update(np.zeros(3), 0.01)
    with pytest.raises(TypeteleError, match="variances"):
        VelocityKalman(6, process_var=0.0)
