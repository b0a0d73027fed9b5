"""A file of timed operator commands: one ``SECONDS TEXT`` per line, said at that session time.

::

    # comments and blank lines are skipped
    2.0   switch right to tip pinch
    5     next step
    6.5   start recording
    20    stop recording

``SECONDS`` is a non-negative number of seconds after the session started; lines
may come in any order (they are said in time order, ties in file order). ``TEXT``
is what the operator would have said or typed; it goes through the session's one
command path (:class:`~typetele.teleop.commands.CommandQueue`), the same as voice
and the console's text box.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from typetele.errors import TypeteleError


class CommandFileError(TypeteleError):
    """A command file that cannot be read, naming the file, the line and what is wrong."""

    def __init__(self, source: str, line: int | None, problem: str) -> None:
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {problem}")
        self.source, self.line, self.problem = source, line, problem


@dataclass(frozen=True)
class TimedCommand:
    """``text`` to say ``at`` s after the session start; ``line`` is where it stands in its file."""

    at: float
    text: str
    line: int


def parse_command_lines(lines: Iterable[str], source: str = "<commands>") -> list[TimedCommand]:
    """The timed commands of ``lines``, in the order they are said.

    Raises:
        CommandFileError: a line without a time, a time that is not a finite number >= 0, or no text.
    """
    commands = []
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        head, _, text = line.partition(" ")
        try:
            at = float(head)
        except ValueError:
            raise CommandFileError(source, number, f"expected 'SECONDS TEXT', the time {head!r} is not a number") \
                from None
        if not math.isfinite(at) or at < 0:
            raise CommandFileError(source, number, f"the time must be a finite number of seconds >= 0, got {head}")
        if not text.strip():
            raise CommandFileError(source, number, f"no command after the time {head}")
        commands.append(TimedCommand(at, text.strip(), number))
    return sorted(commands, key=lambda c: (c.at, c.line))


def read_command_file(path: Path | str) -> list[TimedCommand]:
    """:func:`parse_command_lines` of a file; a missing or unreadable file is a :class:`CommandFileError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = "does not exist" if isinstance(exc, FileNotFoundError) else f"cannot be read ({exc})"
        raise CommandFileError(str(path), None, f"the command file {reason}") from None
    return parse_command_lines(text.splitlines(), str(path))


class CommandSchedule:
    """Hands out the commands whose time has come: :meth:`due` with the seconds since the session start."""

    def __init__(self, commands: Iterable[TimedCommand]) -> None:
        self.commands = sorted(commands, key=lambda c: (c.at, c.line))
        self._next = 0

    def due(self, elapsed_s: float) -> list[TimedCommand]:
        """Commands with ``at <= elapsed_s`` not handed out before, in order."""
        start = self._next
        while self._next < len(self.commands) and self.commands[self._next].at <= elapsed_s:
            self._next += 1
        return self.commands[start:self._next]

    @property
    def remaining(self) -> int:
        return len(self.commands) - self._next
