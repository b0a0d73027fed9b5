"""The spoken command grammar.

- "switch left to <type name>" (also "change"/"set", "right", "both hands")
- "next step", "previous step" (also "next", "back", "go back")
- "stop" (also "halt", "freeze", "emergency stop")
- anything else is a new task, to be sent to retrieval.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

from typetele.library import TypeLibrary
from typetele.retrieval.errors import RetrievalError
from typetele.retrieval.names import NameResolver
from typetele.retrieval.spoken import normalise_words

Action = Literal["switch", "next", "previous", "stop", "task"]
_SWITCH = re.compile(
    r"^(?:please\s+)?(?:switch|change|set|put)\s+(?:the\s+)?(?P<side>left|right|both)(?:\s+hands?)?\s+"
    r"(?:to|into|in|on)\s+(?:the\s+|a\s+)?(?P<name>.+)$"
)
_NEXT = re.compile(r"^(?:please\s+)?(?:go\s+to\s+(?:the\s+)?)?next(?:\s+step)?(?:\s+please)?$")
_PREVIOUS = re.compile(
    r"^(?:please\s+)?(?:(?:go\s+)?back(?:\s+one\s+step)?|(?:go\s+to\s+(?:the\s+)?)?previous(?:\s+step)?|last\s+step)"
    r"(?:\s+please)?$"
)
_STOP = re.compile(r"^(?:please\s+)?(?:emergency\s+)?(?:stop|halt|freeze|abort)(?:\s+(?:now|it|everything|please))*$")


@dataclass(frozen=True, kw_only=True)
class VoiceCommand:
    """One understood utterance. ``side``/``type_id`` only for ``switch``; ``text`` is what was said."""

    action: Action
    text: str
    side: str | None = None
    type_id: str | None = None


def normalise(text: str) -> str:
    """Lower case, no punctuation, single spaces, no fillers ("um, next step"), texting forms expanded:
    the normalisation retrieval reads commands with (:func:`typetele.retrieval.spoken.normalise_words`)."""
    return normalise_words(text)


class CommandGrammar:
    """Parses transcribed text into a :class:`VoiceCommand`, resolving type names against a library."""

    def __init__(self, library: TypeLibrary | None = None) -> None:
        self.library = library if library is not None else TypeLibrary.load()
        self.resolver = NameResolver(self.library)

    def parse(self, text: str) -> VoiceCommand:
        """Raises :class:`RetrievalError` for silence and ``UnknownNameError`` for an unknown type name."""
        said = normalise(text or "")
        if not said:
            raise RetrievalError("nothing was said (empty transcript)")
        if _STOP.match(said):
            return VoiceCommand(action="stop", text=text)
        if _NEXT.match(said):
            return VoiceCommand(action="next", text=text)
        if _PREVIOUS.match(said):
            return VoiceCommand(action="previous", text=text)
        switch = _SWITCH.match(said)
        if switch:
            type_id = self.resolver.resolve(switch.group("name"))
            side = switch.group("side")
            if type_id is not None:
                bimanual = self.library.get(type_id).bimanual
                if bimanual and side != "both":
                    side = "both"  # a bimanual type takes both hands
                elif not bimanual and side == "both":
                    raise RetrievalError(f"{type_id!r} is a one-hand type: say 'switch left' or 'switch right'")
            return VoiceCommand(action="switch", text=text, side=side, type_id=type_id)
        return VoiceCommand(action="task", text=text.strip())
