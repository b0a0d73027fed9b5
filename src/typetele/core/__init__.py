"""The bottom layer: quaternions, rigid poses and the Protocols of the robot-side drivers.

``control/``, ``devices/``, ``sim/`` and everything else build on these; this package
imports nothing of TypeTele but :mod:`typetele.errors` (and numpy).
"""

from __future__ import annotations

from typetele.core.drivers import ArmDriver, Camera, CameraIntrinsics, HandDriver, RGBDFrame, StoppableArmDriver
from typetele.core.pose import Pose, PoseError

__all__ = ["ArmDriver", "Camera", "CameraIntrinsics", "HandDriver", "Pose", "PoseError", "RGBDFrame",
           "StoppableArmDriver"]
