"""Errors of hand-input devices."""

from __future__ import annotations

from typetele.errors import TypeteleError


class DeviceError(TypeteleError):
    """A hand-input device could not be opened or read."""


class StreamFileError(DeviceError):
    """A recorded hand-input stream file is missing or malformed."""

    def __init__(self, source: str, line: int | None, problem: str) -> None:
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {problem}")
        self.source, self.line, self.problem = source, line, problem


class FileFieldError(DeviceError):
    """A configuration file with a bad field: names the file, the field and what is valid."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        super().__init__(f"{source}: field {field!r}: {problem}")
        self.source, self.field, self.problem = source, field, problem


class CalibrationTableError(FileFieldError):
    """A hand's motor calibration table (joint map) is missing or malformed."""


class RigFileError(FileFieldError):
    """A rig file (TOML) is missing or malformed."""


class MissingPackageError(DeviceError):
    """An optional package a hardware driver needs is not installed; the message says how to install it."""
