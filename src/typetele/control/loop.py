"""A fixed-rate loop on its own thread, with precise waits and period statistics."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np

from typetele.errors import TypeteleError

# s before a deadline at which sleeping gives way to spinning. A spin holds the interpreter,
# which every other thread of the process then waits for (the glove's path among them), so
# it covers only a sleep's usual overshoot on Linux (about 0.15 ms p50, 0.25 ms p99).
SPIN_MARGIN = 3e-4


def precise_wait(deadline: float, clock: Callable[[], float] = time.perf_counter) -> None:
    """Return at ``deadline`` (clock seconds): sleep most of the way, then spin."""
    remaining = deadline - clock()
    if remaining > SPIN_MARGIN:
        time.sleep(remaining - SPIN_MARGIN)
    while clock() < deadline:
        pass


class FixedRateLoop:
    """Calls ``tick(now)`` every ``1 / rate_hz`` s on a daemon thread until ``stop()``.

    Deadlines are absolute (no drift); a late tick does not make the next one early
    by more than a period (missed deadlines are skipped). The measured periods of the
    last ``history`` ticks are kept for jitter figures.

    Args:
        tick: the work, given the loop clock's time at the start of the tick, s.
        rate_hz: loop frequency, Hz.
        clock: monotonic clock, s (injectable for tests).
        wait: blocks until the given deadline (injectable for tests).
        name: thread name.
    """

    def __init__(
        self,
        tick: Callable[[float], None],
        rate_hz: float,
        *,
        clock: Callable[[], float] = time.perf_counter,
        wait: Callable[[float], None] | None = None,
        name: str = "control-loop",
        history: int = 100_000,
    ) -> None:
        if rate_hz <= 0:
            raise TypeteleError(f"loop rate must be > 0 Hz, got {rate_hz}")
        self.tick = tick
        self.period = 1.0 / rate_hz
        self.clock = clock
        self._wait = wait or (lambda deadline: precise_wait(deadline, clock))
        self.name = name
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._starts: deque[float] = deque(maxlen=history)
        self.error: BaseException | None = None
        self.ticks = 0

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        if self.running:
            raise TypeteleError(f"{self.name} is already running")
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 1.0) -> None:
        """Ask the loop to end and join it; raise if it does not end within ``timeout`` s."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                raise TypeteleError(f"{self.name} did not stop within {timeout} s")
            self._thread = None

    def _run(self) -> None:
        deadline = self.clock()
        while not self._stop.is_set():
            now = self.clock()
            self._starts.append(now)
            try:
                self.tick(now)
            except BaseException as exc:  # surfaced to the owner through .error
                self.error = exc
                self._stop.set()
                return
            self.ticks += 1
            deadline += self.period
            late = self.clock() - deadline
            if late > self.period:  # skip missed deadlines instead of bursting
                deadline += self.period * np.floor(late / self.period)
            self._wait(deadline)

    def periods(self) -> np.ndarray:
        """Measured tick-to-tick periods, s."""
        starts = np.asarray(self._starts)
        return np.diff(starts) if starts.size > 1 else np.zeros(0)

    def jitter(self) -> dict[str, float]:
        """Period statistics: mean, and p50/p99/max of ``|period - nominal|``, all in s."""
        periods = self.periods()
        if periods.size == 0:
            return {"mean": float("nan"), "p50": float("nan"), "p99": float("nan"), "max": float("nan")}
        dev = np.abs(periods - self.period)
        return {
            "mean": float(periods.mean()),
            "p50": float(np.percentile(dev, 50)),
            "p99": float(np.percentile(dev, 99)),
            "max": float(dev.max()),
        }
