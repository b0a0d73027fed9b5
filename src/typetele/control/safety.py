"""Safety pieces shared by the controllers: a workspace box, an input watchdog and an emergency stop."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.core.pose import PoseError
from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class WorkspaceBox:
    """An axis-aligned box (in the controller's frame) that wrist targets are clamped into, m.

    ``lower`` and ``upper`` are (3,) finite corners with ``lower < upper`` on every axis.
    """

    lower: FloatArray
    upper: FloatArray

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=np.float64).reshape(3)
        upper = np.array(self.upper, dtype=np.float64).reshape(3)
        if not (np.isfinite(lower).all() and np.isfinite(upper).all()):
            raise TypeteleError(f"workspace box corners must be finite (m), got {lower} and {upper}")
        if np.any(lower >= upper):
            raise TypeteleError(f"workspace box needs lower < upper on every axis, got {lower} and {upper}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    def clamp(self, position: FloatArray) -> FloatArray:
        """The nearest point of the box to ``position`` (3,) m; :class:`PoseError` if it is not finite.

        A NaN has no nearest point (``np.clip`` would pass it through), and an infinite
        coordinate means the input is broken, not that the target is at the wall.
        """
        p = np.asarray(position, dtype=np.float64).reshape(3)
        if not np.isfinite(p).all():
            raise PoseError(f"workspace box: position {p.tolist()} m is not finite (NaN/inf); nothing to clamp")
        return np.clip(p, self.lower, self.upper)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, WorkspaceBox):
            return NotImplemented
        return bool(np.array_equal(self.lower, other.lower) and np.array_equal(self.upper, other.upper))

    def __hash__(self) -> int:
        return hash((tuple(self.lower.tolist()), tuple(self.upper.tolist())))

    def contains(self, position: FloatArray) -> bool:
        return bool(np.all(position >= self.lower) and np.all(position <= self.upper))


class Watchdog:
    """Says whether the input feeding a controller has gone stale.

    Args:
        timeout: input older than this is stale, s (default 0.2).
        clock: monotonic time source, s.
    """

    def __init__(self, timeout: float = 0.2, clock: Callable[[], float] = time.monotonic) -> None:
        if timeout <= 0:
            raise TypeteleError(f"watchdog timeout must be > 0 s, got {timeout}")
        self.timeout = timeout
        self.clock = clock
        self._last: float | None = None
        self._lock = threading.Lock()

    def feed(self, stamp: float | None = None) -> None:
        """Record fresh input (at ``stamp``, default now)."""
        with self._lock:
            self._last = self.clock() if stamp is None else stamp

    def age(self, now: float | None = None) -> float:
        """Seconds since the last input (inf before any)."""
        with self._lock:
            last = self._last
        if last is None:
            return float("inf")
        return (self.clock() if now is None else now) - last

    def stale(self, now: float | None = None) -> bool:
        return self.age(now) > self.timeout


class EmergencyStop:
    """A latched stop shared by every controller; it stays engaged until ``release()``."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.reason = ""

    def engage(self, reason: str = "emergency stop") -> None:
        self.reason = reason
        self._event.set()

    def release(self) -> None:
        self.reason = ""
        self._event.clear()

    @property
    def engaged(self) -> bool:
        return self._event.is_set()
