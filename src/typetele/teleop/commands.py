"""Operator commands: text and voice (through :mod:`typetele.voice.grammar`) and keys, in one queue.

Producers (a transcriber thread, a key reader, the scripted operator) push; the
session's main loop drains the queue once per tick. Text is parsed when pushed, so
a command the grammar cannot understand is rejected at once and reported, never
raised into the loop.
"""

from __future__ import annotations

import re
import threading
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, Protocol

from typetele.errors import TypeteleError, UnknownNameError
from typetele.voice.grammar import CommandGrammar, normalise

Kind = Literal["switch", "next", "previous", "stop", "resume", "task", "record_start", "record_stop", "record_toggle",
               "record_discard"]
KINDS: tuple[str, ...] = ("switch", "next", "previous", "stop", "resume", "task", "record_start", "record_stop",
                          "record_toggle", "record_discard")

#: Keys of the operator's console and the command text each one stands for.
KEY_BINDINGS: Mapping[str, str] = {
    "n": "next step",
    "p": "previous step",
    "r": "toggle recording",
    " ": "stop",
    "s": "stop",
    "c": "resume",
}

_SESSION_WORDS: dict[str, Kind] = {
    "start recording": "record_start",
    "record": "record_start",
    "begin recording": "record_start",
    "stop recording": "record_stop",
    "end recording": "record_stop",
    "toggle recording": "record_toggle",
    "discard": "record_discard",
    "discard recording": "record_discard",
    "discard episode": "record_discard",
    "discard the episode": "record_discard",
    "resume": "resume",
    "release stop": "resume",
    "release emergency stop": "resume",
}
_PLEASE = re.compile(r"^(?:please\s+)|(?:\s+please)$")


@dataclass(frozen=True, kw_only=True)
class Command:
    """One understood command.

    Attributes:
        kind: what to do.
        text: what was said or typed.
        source: who sent it (``"voice"``, ``"text"``, ``"key"``, ``"operator"``).
        side: ``"left"``, ``"right"`` or ``"both"`` (``switch`` only).
        type_id: the type to switch to (``switch`` only).
    """

    kind: Kind
    text: str
    source: str = "text"
    side: str | None = None
    type_id: str | None = None


class CommandSource(Protocol):
    """Something that produces command text now and then (the scripted operator, a transcriber)."""

    def poll_commands(self) -> list[str]:
        """Text said since the last call (non-blocking)."""
        ...


class CommandParser:
    """Text to :class:`Command`: the session's own words first, then the voice grammar."""

    def __init__(self, grammar: CommandGrammar) -> None:
        self.grammar = grammar

    def parse(self, text: str, source: str = "text") -> Command:
        """Raises :class:`TypeteleError` (or ``UnknownNameError`` for a type name) when not understood."""
        said = _PLEASE.sub("", normalise(text or ""))
        if said in _SESSION_WORDS:
            return Command(kind=_SESSION_WORDS[said], text=text, source=source)
        voice = self.grammar.parse(text)
        if voice.action == "switch" and voice.type_id is None:
            raise TypeteleError(f"{text!r}: 'none' is not a type to switch to; name a type from the library")
        return Command(kind=voice.action, text=text, source=source, side=voice.side, type_id=voice.type_id)


@dataclass(frozen=True)
class Rejected:
    """A command that was not understood, and why."""

    text: str
    source: str
    reason: str


class CommandQueue:
    """Thread-safe FIFO of :class:`Command` with text and key entry points."""

    def __init__(self, parser: CommandParser, *, keys: Mapping[str, str] = KEY_BINDINGS) -> None:
        self.parser = parser
        self.keys = dict(keys)
        self._lock = threading.Lock()
        self._queue: deque[Command] = deque()
        self.rejected: list[Rejected] = []

    def push(self, command: Command) -> None:
        with self._lock:
            self._queue.append(command)

    def push_text(self, text: str, source: str = "text") -> Command | None:
        """Parse and queue ``text``; a text that is not understood is kept in :attr:`rejected` and gives ``None``."""
        try:
            command = self.parser.parse(text, source)
        except (TypeteleError, UnknownNameError) as exc:
            with self._lock:
                self.rejected.append(Rejected(text, source, str(exc)))
            return None
        self.push(command)
        return command

    def push_key(self, key: str) -> Command | None:
        """Queue the command bound to ``key``; unbound keys raise, listing the bindings."""
        if key not in self.keys:
            raise UnknownNameError("key", key, self.keys)
        return self.push_text(self.keys[key], source="key")

    def drain(self) -> list[Command]:
        """Every queued command, oldest first; the queue is empty afterwards."""
        with self._lock:
            commands = list(self._queue)
            self._queue.clear()
        return commands
