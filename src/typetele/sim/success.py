"""When a task counts as done: its success check, held for a moment.

The scripted proofs, the demo and the teleoperation experiment all judge a run the
same way, with a :class:`SuccessMonitor`.
"""

from __future__ import annotations

from collections.abc import Callable

HOLD_S = 0.2  # s a success check must hold


class SuccessMonitor:
    """A task's success check watched over time: achieved once it has held ``hold_s`` s.

    A spray is a pull of the trigger and a cut a close of the blades, so a success that
    held for a moment counts; ``hold_s`` only keeps a bounce through a basket from counting.
    """

    def __init__(self, check: Callable[[], bool], *, hold_s: float = HOLD_S) -> None:
        self.check, self.hold_s = check, hold_s
        self._since: float | None = None
        self.achieved_at: float | None = None

    @property
    def achieved(self) -> bool:
        return self.achieved_at is not None

    def update(self, t: float) -> bool:
        """Check now (``t`` s into the episode); whether the success has been achieved."""
        if self.achieved_at is None:
            if self.check():
                self._since = t if self._since is None else self._since
                if t - self._since >= self.hold_s - 1e-9:
                    self.achieved_at = self._since
            else:
                self._since = None
        return self.achieved
