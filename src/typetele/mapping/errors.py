"""Errors of calibration and mapping."""

from __future__ import annotations

from typetele.errors import TypeteleError


class CalibrationError(TypeteleError):
    """A calibration that cannot be used: degenerate, incomplete, or a bad file."""


class MappingError(TypeteleError):
    """A mapper asked for something it cannot do (a hand without calibration, bad shapes)."""
