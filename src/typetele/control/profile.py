"""Velocity profiles that turn a pose error into a smooth Cartesian twist.

Translation: uniform acceleration up to a capped speed (0.2 m/s in the paper) and
uniform deceleration into the target (speed ``sqrt(2 a d)``). Rotation: the speed
grows with the orientation error (gain ``k (1 + theta / theta_ref)``), is capped, and
is also acceleration-limited. Both act on vectors, so direction changes are smooth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]


def min_jerk(s: float) -> float:
    """Minimum-jerk progress ``10 s^3 - 15 s^4 + 6 s^5`` of ``s`` clipped to [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def _accel_limit(previous: FloatArray, desired: FloatArray, max_delta: float) -> FloatArray:
    """``desired`` approached from ``previous`` by at most ``max_delta`` (vector norm)."""
    delta = desired - previous
    norm = float(np.linalg.norm(delta))
    if norm > max_delta:
        delta *= max_delta / norm
    return previous + delta


@dataclass(frozen=True, kw_only=True)
class TranslationProfile:
    """Uniformly accelerated translation towards a target.

    Attributes:
        max_speed: cap, m/s (paper: 0.2).
        max_accel: acceleration and deceleration, m/s^2.
        time_constant: below ``2 a tau^2`` of error the speed is ``d / tau`` (no chatter), s.
        tolerance: error under which the target counts as reached, m.
    """

    max_speed: float = 0.2
    max_accel: float = 0.8
    time_constant: float = 0.08
    tolerance: float = 5e-4

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_accel", "time_constant"):
            if getattr(self, name) <= 0:
                raise TypeteleError(f"TranslationProfile.{name} must be > 0, got {getattr(self, name)}")

    def desired(self, error: FloatArray) -> FloatArray:
        """Velocity (3,) m/s that the profile aims for at position error ``error`` (3,) m."""
        dist = float(np.linalg.norm(error))
        if dist < self.tolerance:
            return np.zeros(3)
        speed = min(self.max_speed, np.sqrt(2.0 * self.max_accel * dist), dist / self.time_constant)
        return error * (speed / dist)

    def step(self, error: FloatArray, previous: FloatArray, dt: float) -> FloatArray:
        """Next velocity (3,) m/s from ``previous`` (3,) m/s after ``dt`` s."""
        return _accel_limit(np.asarray(previous, dtype=np.float64), self.desired(error), self.max_accel * dt)


@dataclass(frozen=True, kw_only=True)
class RotationProfile:
    """Rotation whose speed grows with the orientation error, capped and acceleration-limited.

    Attributes:
        max_speed: cap, rad/s.
        max_accel: rad/s^2.
        gain: speed per rad of error at small errors, 1/s.
        reference_angle: error at which the gain has doubled, rad.
        tolerance: rad.
    """

    max_speed: float = 1.0
    max_accel: float = 4.0
    gain: float = 2.0
    reference_angle: float = 0.5
    tolerance: float = 2e-3

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_accel", "gain", "reference_angle"):
            if getattr(self, name) <= 0:
                raise TypeteleError(f"RotationProfile.{name} must be > 0, got {getattr(self, name)}")

    def speed(self, angle: float) -> float:
        """Desired rotational speed, rad/s, at orientation error ``angle`` rad."""
        if angle < self.tolerance:
            return 0.0
        grown = self.gain * angle * (1.0 + angle / self.reference_angle)
        return float(min(self.max_speed, grown, np.sqrt(2.0 * self.max_accel * angle)))

    def desired(self, error: FloatArray) -> FloatArray:
        """Angular velocity (3,) rad/s for the rotation-vector error ``error`` (3,) rad."""
        angle = float(np.linalg.norm(error))
        if angle < self.tolerance:
            return np.zeros(3)
        return error * (self.speed(angle) / angle)

    def step(self, error: FloatArray, previous: FloatArray, dt: float) -> FloatArray:
        """Next angular velocity (3,) rad/s from ``previous`` after ``dt`` s."""
        return _accel_limit(np.asarray(previous, dtype=np.float64), self.desired(error), self.max_accel * dt)
