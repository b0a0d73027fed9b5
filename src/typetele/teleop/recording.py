"""What the session needs of a recorder, and the 44-value packing it records.

The recorders live in :mod:`typetele.record`: :class:`~typetele.record.SimTimeRecorder`
(no thread; the session polls it every tick with its simulated clock, on the thread
that owns the simulation's GL context) and :class:`~typetele.record.Recorder` (its
own thread at a fixed wall-clock rate). Both sample the session through
:meth:`typetele.teleop.session.Session.frame_sources`.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from typetele.devices.robot import Pose

F32Array = npt.NDArray[np.float32]


@runtime_checkable
class RecorderLike(Protocol):
    """Episode control of a recorder. A simulated-time recorder also has ``poll(t) -> bool``."""

    def start_episode(self) -> None: ...

    def end_episode(self) -> int | None: ...

    def discard_episode(self) -> int: ...

    def status(self) -> Any: ...


def pack(left_arm: Pose, right_arm: Pose, left_hand: npt.ArrayLike, right_hand: npt.ArrayLike) -> F32Array:
    """(44,) float32, :func:`typetele.record.frame.pack_state`."""
    from typetele.record.frame import pack_state

    return pack_state(left_arm, right_arm, left_hand, right_hand)
