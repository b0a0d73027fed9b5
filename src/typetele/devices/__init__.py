"""Hand-input devices: the HandInput protocol, the Rokoko glove, a synthetic hand and replay.

Submodules import their optional dependencies (``lz4``) only where needed.
"""

from __future__ import annotations

from typetele.devices.errors import DeviceError, StreamFileError
from typetele.devices.hand_input import HandFrame, HandInput, InputStatus
from typetele.devices.replay import ReplayInput, StreamWriter, read_stream, write_stream
from typetele.devices.synthetic_hand import (
    HUMAN_GRASPS,
    HandGeometry,
    SyntheticHand,
    SyntheticHandInput,
    grasp_flexion,
    synthetic_stream,
)

__all__ = [
    "HUMAN_GRASPS",
    "DeviceError",
    "HandFrame",
    "HandGeometry",
    "HandInput",
    "InputStatus",
    "ReplayInput",
    "StreamFileError",
    "StreamWriter",
    "SyntheticHand",
    "SyntheticHandInput",
    "grasp_flexion",
    "read_stream",
    "synthetic_stream",
    "write_stream",
]
