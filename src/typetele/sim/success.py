"""When a task counts as done: its success check, held for a moment.

The scripted proofs, the demo and the teleoperation experiment all judge a run the
same way, with a :class:`SuccessMonitor`.
"""

from __future__ import annotations

from collections.abc import Callable

HOLD_S = 0.2  # s a success check must hold


class SuccessMonitor:
    """A task's success check watched over time: achieved once it has held ``hold_s`` s.

    The tasks' checks describe a finished task (an object at rest in its goal with the
    hand released, a strip severed, water out of a held container), so a check that
    holds for ``hold_s`` means the task is done; ``achieved_at`` is when that hold
    completed (the moment the success is confirmed), ``began_at`` when it started.
    """

    def __init__(self, check: Callable[[], bool], *, hold_s: float = HOLD_S) -> None:
        self.check, self.hold_s = check, hold_s
        self._since: float | None = None
        self.began_at: float | None = None
        self.achieved_at: float | None = None

    @property
    def achieved(self) -> bool:
        return self.achieved_at is not None

    def update(self, t: float) -> bool:
        """Check now (``t`` s into the episode); whether the success has been achieved (confirmed)."""
        if self.achieved_at is None:
            if self.check():
                self._since = t if self._since is None else self._since
                if t - self._since >= self.hold_s - 1e-9:
                    self.began_at, self.achieved_at = self._since, t
            else:
                self._since = None
        return self.achieved
