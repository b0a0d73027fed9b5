"""The robot station's last word on each arm's twist: speed and acceleration caps and the workspace box.

The operator's arm controller already shapes its twists (capped, accelerated
uniformly, Kalman-smoothed); :class:`TwistGuard` holds the robot to bounds a little
wider than that whatever arrives over the link, so a wild, replayed or resumed
command cannot jerk the arm: after a stop, motion ramps up again from rest. A zero
twist stops the arm at once (a stop is never slowed down).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.control.safety import WorkspaceBox
from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class GuardConfig:
    """Bounds of one arm's twist on the robot station.

    Attributes:
        max_linear_speed: m/s (the arm controller's profile caps at 0.2).
        max_angular_speed: rad/s (the profile caps at 1.0).
        max_linear_accel: m/s^2 (the profile accelerates at 0.8).
        max_angular_accel: rad/s^2 (the profile: 4.0).
    """

    max_linear_speed: float = 0.3
    max_angular_speed: float = 1.5
    max_linear_accel: float = 4.0
    max_angular_accel: float = 20.0

    def __post_init__(self) -> None:
        for name in ("max_linear_speed", "max_angular_speed", "max_linear_accel", "max_angular_accel"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise TypeteleError(f"GuardConfig.{name} must be a finite number > 0, got {value!r}")


def _cap(vector: FloatArray, bound: float) -> FloatArray:
    norm = float(np.linalg.norm(vector))
    return vector * (bound / norm) if norm > bound else vector


class TwistGuard:
    """Filters the twists of one arm; keeps what was last applied and when a command last came.

    Args:
        config: the bounds.
        workspace: box of the palm in the arm's base frame (m); a linear component that would
            carry a palm outside it further out is zeroed. ``None``: no box.
    """

    def __init__(self, config: GuardConfig | None = None, workspace: WorkspaceBox | None = None) -> None:
        self.config = config or GuardConfig()
        self.workspace = workspace
        self.applied = np.zeros(6)
        self.last_command: float | None = None
        self._last_apply: float | None = None
        self.limited = 0  # twists changed by a cap, the ramp or the box

    @property
    def moving(self) -> bool:
        return bool(np.any(self.applied))

    def filter(self, linear: FloatArray, angular: FloatArray, now: float, position: FloatArray | None = None
               ) -> FloatArray:
        """The twist (6,) [m/s, rad/s] to send for a command of ``linear``/``angular`` received at ``now`` s.

        ``position``: the palm's measured position (3,) m in the base frame, for the box.
        """
        c = self.config
        self.last_command = now
        if not (np.any(linear) or np.any(angular)):  # a stop is never slowed down
            self.zero()
            return self.applied.copy()
        wanted = np.concatenate([_cap(np.asarray(linear, dtype=np.float64), c.max_linear_speed),
                                 _cap(np.asarray(angular, dtype=np.float64), c.max_angular_speed)])
        if self.workspace is not None and position is not None:
            outward = ((position < self.workspace.lower) & (wanted[:3] < 0)) | (
                (position > self.workspace.upper) & (wanted[:3] > 0))
            wanted[:3][outward] = 0.0
        dt = 0.01 if self._last_apply is None else min(max(now - self._last_apply, 1e-3), 0.05)
        delta = wanted - self.applied
        twist = self.applied + np.concatenate([_cap(delta[:3], c.max_linear_accel * dt),
                                               _cap(delta[3:], c.max_angular_accel * dt)])
        if not np.allclose(twist, np.concatenate([linear, angular]), rtol=0.0, atol=1e-9):
            self.limited += 1
        self.applied = twist
        self._last_apply = now
        return twist

    def zero(self) -> None:
        """The arm was stopped: what follows ramps up from rest."""
        self.applied = np.zeros(6)
        self._last_apply = None
