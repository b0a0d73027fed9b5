"""Errors of the recording package."""

from __future__ import annotations

from typetele.errors import TypeteleError


class DatasetError(TypeteleError):
    """A dataset store is missing, malformed, or asked for something it does not hold."""

    def __init__(self, source: str, problem: str) -> None:
        super().__init__(f"{source}: {problem}")
        self.source, self.problem = source, problem


class FrameError(TypeteleError):
    """A recorded frame with a wrong shape, dtype or value."""
