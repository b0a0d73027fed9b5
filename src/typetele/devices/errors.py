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
