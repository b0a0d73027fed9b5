"""Errors raised by TypeTele.

Every message names the bad value and, where there is a finite set, the valid ones.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class TypeteleError(Exception):
    """Base class of every error TypeTele raises on purpose."""


class ModelFileError(TypeteleError):
    """A robot model file could not be found or loaded."""


class UnknownNameError(TypeteleError, KeyError):
    """A name (robot, type id, finger, ...) that is not among the valid ones."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        valid = sorted(valid)
        close = difflib.get_close_matches(name, valid, n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        message = f"unknown {kind} {name!r}.{hint} Valid: {', '.join(valid)}"
        super().__init__(message)
        self.kind, self.name, self.valid, self.close_matches = kind, name, valid, close

    def __str__(self) -> str:  # KeyError would repr() the message otherwise
        return str(self.args[0])

    def __reduce__(self):  # type: ignore[no-untyped-def]
        """Picklable with its three fields (a worker process's error reaches the parent whole)."""
        return (type(self), (self.kind, self.name, self.valid))


class LibraryError(TypeteleError):
    """A type file or the type library is invalid."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        super().__init__(f"{source}: field {field!r}: {problem}")
        self.source, self.field, self.problem = source, field, problem

    def __reduce__(self):  # type: ignore[no-untyped-def]
        """Picklable with its three fields (a worker process's error reaches the parent whole)."""
        return (type(self), (self.source, self.field, self.problem))


class KinematicsError(TypeteleError):
    """A kinematics request that cannot be served (bad shape, unknown frame)."""
