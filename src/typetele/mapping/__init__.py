"""Human calibration, the interpolation mapping, type-switch blending and the retargeting baseline.

``typetele.mapping.retargeting`` (dex-retargeting, pinocchio, torch) is imported on demand.
"""

from __future__ import annotations

from typetele.mapping.base import HandMapper, JointTargets
from typetele.mapping.calibration import (
    Calibration,
    CalibrationSchedule,
    HandCalibration,
    calibrate_frames,
    record_calibration,
    still_mean,
)
from typetele.mapping.errors import CalibrationError, MappingError
from typetele.mapping.interpolation import InterpolationMapper, TypePlan, compile_type, projection_ratios

__all__ = [
    "Calibration",
    "CalibrationError",
    "CalibrationSchedule",
    "HandCalibration",
    "HandMapper",
    "InterpolationMapper",
    "JointTargets",
    "MappingError",
    "TypePlan",
    "calibrate_frames",
    "compile_type",
    "projection_ratios",
    "record_calibration",
    "still_mean",
]
