"""Input devices: hand input (Rokoko glove, synthetic hand, replay) and wrist input (scripted, replay, Quest 3).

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
from typetele.devices.wrist_input import (
    Buttons,
    ReplayWristInput,
    ScriptedWristInput,
    Waypoint,
    WristFrame,
    WristInput,
    WristStatus,
)

__all__ = [
    "HUMAN_GRASPS",
    "Buttons",
    "DeviceError",
    "HandFrame",
    "HandGeometry",
    "HandInput",
    "InputStatus",
    "ReplayInput",
    "ReplayWristInput",
    "ScriptedWristInput",
    "StreamFileError",
    "StreamWriter",
    "SyntheticHand",
    "SyntheticHandInput",
    "Waypoint",
    "WristFrame",
    "WristInput",
    "WristStatus",
    "grasp_flexion",
    "read_stream",
    "synthetic_stream",
    "write_stream",
]
