"""The robot-side Protocols and :class:`Pose`; they live in :mod:`typetele.core` (re-exported here).

``control/`` and ``devices/`` both build on :mod:`typetele.core`, so neither imports
the other for these names; older imports from this module keep working.
"""

from __future__ import annotations

from typetele.core.drivers import (
    ArmDriver,
    Camera,
    CameraIntrinsics,
    FloatArray,
    HandDriver,
    RGBDFrame,
    StoppableArmDriver,
)
from typetele.core.pose import Pose, PoseError

__all__ = [
    "ArmDriver",
    "Camera",
    "CameraIntrinsics",
    "FloatArray",
    "HandDriver",
    "Pose",
    "PoseError",
    "RGBDFrame",
    "StoppableArmDriver",
]
