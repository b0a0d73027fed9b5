"""Robot control: fixed-rate loops, motion profiles, the Kalman smoother and safety."""

from typetele.control.arm_controller import ArmControlConfig, ArmController
from typetele.control.hand_controller import HandController
from typetele.control.kalman import VelocityKalman
from typetele.control.loop import FixedRateLoop
from typetele.control.profile import RotationProfile, TranslationProfile
from typetele.control.safety import EmergencyStop, Watchdog, WorkspaceBox

__all__ = [
    "ArmControlConfig",
    "ArmController",
    "EmergencyStop",
    "FixedRateLoop",
    "HandController",
    "RotationProfile",
    "TranslationProfile",
    "VelocityKalman",
    "Watchdog",
    "WorkspaceBox",
]
