"""Smooth type switches and optional smoothing of the mapping.

* :class:`TypeBlend` cross-fades from the old type's joint targets to the new
  type's over ``duration_s`` (weight 0 to 1, linear in time).
* :class:`StepLimiter` bounds how far any joint target moves in one tick.
* :class:`RatioSmoother` low-passes the per-finger projection ratios.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]


class TypeBlend:
    """Linear cross-fade weight after a type switch."""

    def __init__(self, duration_s: float) -> None:
        if not duration_s >= 0.0:
            raise TypeteleError(f"blend duration must be >= 0 s, got {duration_s!r}")
        self.duration_s = float(duration_s)
        self._start: float | None = None

    def begin(self, now: float) -> None:
        self._start = now

    @property
    def active(self) -> bool:
        return self._start is not None

    def weight(self, now: float) -> float:
        """Weight of the new type in [0, 1]; 1 (and inactive) once the blend is over."""
        if self._start is None:
            return 1.0
        if self.duration_s == 0.0 or now - self._start >= self.duration_s:
            self._start = None
            return 1.0
        return max(now - self._start, 0.0) / self.duration_s

    def cancel(self) -> None:
        self._start = None


class StepLimiter:
    """Moves a target at most ``max_step`` rad per call towards where it is asked to go."""

    def __init__(self, max_step: float | FloatArray) -> None:
        step = np.asarray(max_step, dtype=np.float64)
        if not np.all(step > 0):
            raise TypeteleError(f"max step per tick must be > 0 rad, got {max_step!r}")
        self.max_step = step
        self.previous: FloatArray | None = None

    def __call__(self, target: FloatArray) -> FloatArray:
        """The limited target; the first call passes ``target`` through."""
        if self.previous is None:
            out = target.copy()
        else:
            out = self.previous + np.clip(target - self.previous, -self.max_step, self.max_step)
        self.previous = out
        return out

    def settled(self, target: FloatArray) -> bool:
        """Whether the last output is within one step of ``target``."""
        return self.previous is not None and bool(np.all(np.abs(target - self.previous) <= self.max_step))

    def reset(self) -> None:
        self.previous = None


class RatioSmoother:
    """Exponential smoothing of (2, 5) ratios, ``alpha`` per finger (1 = none, smaller = smoother)."""

    def __init__(self, alpha: float | FloatArray) -> None:
        a = np.asarray(alpha, dtype=np.float64)
        if not np.all((a > 0) & (a <= 1)):
            raise TypeteleError(f"smoothing alpha must be in (0, 1] per finger, got {alpha!r}")
        self.alpha = np.broadcast_to(a, (5,)).copy()
        self._state: FloatArray | None = None

    def __call__(self, ratios: FloatArray) -> FloatArray:
        if self._state is None:
            self._state = ratios.copy()
        else:
            self._state += self.alpha * (ratios - self._state)
        return self._state

    def reset(self) -> None:
        self._state = None
