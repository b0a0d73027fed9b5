"""A Kalman filter that smooths a velocity signal (random-walk model, one filter per axis)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]


class VelocityKalman:
    """Independent scalar Kalman filters over ``dim`` velocity axes, vectorised.

    State ``v`` follows a random walk with process variance ``process_var * dt``
    per step; each measurement has variance ``measurement_var``. The ratio sets
    the smoothing: small process variance, strong smoothing.

    Args:
        dim: number of axes (6 for a twist).
        process_var: (unit/s)^2 per second.
        measurement_var: (unit/s)^2.
    """

    def __init__(self, dim: int = 6, *, process_var: float = 4.0, measurement_var: float = 0.01) -> None:
        if process_var <= 0 or measurement_var <= 0:
            raise TypeteleError(
                f"Kalman variances must be > 0, got process {process_var}, measurement {measurement_var}"
            )
        self.dim = dim
        self.process_var = process_var
        self.measurement_var = measurement_var
        self.reset()

    def reset(self, value: FloatArray | None = None) -> None:
        """Start from ``value`` (default zeros) with certainty."""
        self.x = np.zeros(self.dim) if value is None else np.asarray(value, dtype=np.float64).copy()
        self.p = np.zeros(self.dim)

    def update(self, measurement: FloatArray, dt: float) -> FloatArray:
        """Filtered estimate (dim,) after the ``measurement`` (dim,) taken ``dt`` s after the last one."""
        z = np.asarray(measurement, dtype=np.float64)
        if z.shape != (self.dim,):
            raise TypeteleError(f"Kalman measurement must have shape ({self.dim},), got {z.shape}")
        self.p = self.p + self.process_var * dt
        gain = self.p / (self.p + self.measurement_var)
        self.x = self.x + gain * (z - self.x)
        self.p = (1.0 - gain) * self.p
        return self.x.copy()
