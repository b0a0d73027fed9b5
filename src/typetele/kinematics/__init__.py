"""Fingertip forward kinematics and warm-started fingertip inverse kinematics."""

from __future__ import annotations

from typetele.kinematics.fingertips import BimanualFingertipFK, FingertipFK
from typetele.kinematics.ik import FingertipIK, IKResult

__all__ = ["BimanualFingertipFK", "FingertipFK", "FingertipIK", "IKResult"]
