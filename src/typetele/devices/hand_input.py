"""What every hand-input source delivers: wrist-frame fingertips of both hands.

The human wrist frame (both hands) has its origin at the wrist joint, +x pointing
from the wrist to the middle finger's knuckle (MCP), +z out of the back of the hand
(dorsal), and +y = z cross x: towards the thumb on a right hand, towards the little
finger on a left hand. Fingers are in :data:`typetele.robots.FINGERS` order
(thumb, index, middle, ring, little).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from typetele.errors import UnknownNameError
from typetele.robots.fingers import FINGERS, SIDES, Side

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
N_FINGERS = len(FINGERS)
SIDE_INDEX: dict[str, int] = {side: i for i, side in enumerate(SIDES)}
WAKE_MARGIN_S = 5e-5  # a timed source sleeps this past a sample's due time, so the sample is there on waking


def side_index(side: str) -> int:
    """0 for ``"left"``, 1 for ``"right"``; anything else lists the valid sides."""
    try:
        return SIDE_INDEX[side]
    except KeyError:
        raise UnknownNameError("side", side, SIDES) from None


@dataclass(frozen=True, eq=False)
class HandFrame:
    """One sample of both hands.

    Attributes:
        tips: (2, 5, 3) m fingertip positions, ``[left, right]``, each in its own wrist
            frame; rows of a missing hand are NaN.
        valid: (2,) whether each hand was seen in this sample.
        timestamp: s, on the source's clock (monotonic for live sources).
    """

    tips: FloatArray
    valid: BoolArray
    timestamp: float

    def hand(self, side: Side) -> FloatArray | None:
        """(5, 3) m fingertips of ``side``, or ``None`` when that hand is missing."""
        i = side_index(side)
        return self.tips[i] if self.valid[i] else None

    @classmethod
    def from_hands(
        cls, timestamp: float, *, left: FloatArray | None = None, right: FloatArray | None = None
    ) -> HandFrame:
        """A frame from per-hand (5, 3) arrays; ``None`` marks a hand as missing."""
        tips = np.full((2, N_FINGERS, 3), np.nan)
        valid = np.zeros(2, dtype=bool)
        for i, hand in enumerate((left, right)):
            if hand is not None:
                tips[i] = np.asarray(hand, dtype=np.float64).reshape(N_FINGERS, 3)
                valid[i] = True
        return cls(tips=tips, valid=valid, timestamp=float(timestamp))


@dataclass(frozen=True)
class InputStatus:
    """Health of a hand-input source.

    Attributes:
        frames: samples delivered so far.
        dropped: packets or lines counted and skipped (malformed, truncated, foreign).
        age_s: seconds since the newest sample, ``None`` before the first one.
        stale: no sample, or the newest is older than the source's timeout.
    """

    frames: int
    dropped: int
    age_s: float | None
    stale: bool


@runtime_checkable
class HandInput(Protocol):
    """A source of :class:`HandFrame` samples (glove, synthetic hand, replay).

    Sources own their threads: ``start()`` begins delivery, ``stop()`` ends it and
    joins with a timeout. ``latest()`` never blocks.
    """

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def latest(self) -> HandFrame | None:
        """The newest sample, or ``None`` before the first one."""
        ...

    def status(self) -> InputStatus: ...


@runtime_checkable
class PushingInput(Protocol):
    """A source that can say when a new sample is there, so its reader need not poll.

    ``wait_new(timeout_s)`` blocks until a sample newer than the one ``latest()`` last
    gave may be there (True) or ``timeout_s`` passed (False). One reader waits.
    """

    def wait_new(self, timeout_s: float) -> bool: ...
