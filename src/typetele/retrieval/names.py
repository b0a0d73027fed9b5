"""Tolerant mapping of a type name as an MLLM writes it to a library id.

"Three-Finger Load-Bearing Wrap Grasp (for lifting the pan by the handle)",
"thick cylinder", "THICK_CYLINDER_GRASP" and "**Tip Pinch**" all resolve; "None",
"idle" or "-" mean no type.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass

from typetele.errors import UnknownNameError
from typetele.library import TypeLibrary

NO_TYPE_WORDS = frozenset(
    {
        "none",
        "no",
        "null",
        "n/a",
        "na",
        "idle",
        "free",
        "nothing",
        "empty",
        "rest",
        "resting",
        "not used",
        "unused",
        "no type",
        "not needed",
        "no grasp",
        "-",
        "--",
        "—",
    }
)
_GENERIC = frozenset({"grasp", "grip", "type", "the", "a", "an", "hand", "manipulation", "posture", "mode"})
_REMARK = re.compile(r"\(.*?\)|\[.*?\]|\s[-–—:]\s.*$|\s(?:for|to|while|when|with)\s.*$", re.IGNORECASE)
_WORD = re.compile(r"[a-z0-9]+")
MIN_SCORE = 0.6


def _words(text: str) -> list[str]:
    return _WORD.findall(text.lower().replace("_", " "))


def _core(words: list[str]) -> frozenset[str]:
    return frozenset(w for w in words if w not in _GENERIC) or frozenset(words)


@dataclass(frozen=True)
class _Entry:
    type_id: str
    keys: tuple[str, ...]  # normalised full names: "thick cylinder grasp"
    core: frozenset[str]


class NameResolver:
    """Resolves free-form type names against one library."""

    def __init__(self, library: TypeLibrary) -> None:
        self._entries: list[_Entry] = []
        for kind in library:
            keys = tuple(dict.fromkeys([" ".join(_words(kind.name)), " ".join(_words(kind.id))]))
            self._entries.append(_Entry(kind.id, keys, _core(_words(kind.name)) | _core(_words(kind.id))))
        self._valid = [e.type_id for e in self._entries]

    def is_no_type(self, text: str) -> bool:
        cleaned = re.sub(r"[*_`'\".]", "", _REMARK.sub("", f" {text.strip()}")).strip().lower()
        return not cleaned or cleaned in NO_TYPE_WORDS

    def resolve(self, text: str) -> str | None:
        """The id named by ``text``, ``None`` for "no type".

        Raises:
            UnknownNameError: nothing in the library is close enough; lists the valid ids.
        """
        return self.resolve_noted(text)[0]

    def resolve_noted(self, text: str) -> tuple[str | None, str | None]:
        """``(id, note)``: the id named by ``text`` (``None`` for "no type") and, when ``text`` is not
        exactly a type's name or id (a near miss such as ``thick_cylinder_grip``), a note naming the
        closest valid id it was read as.

        Raises:
            UnknownNameError: nothing in the library is close enough; lists the valid ids.
        """
        if self.is_no_type(text):
            return None, None
        stripped = " ".join(_words(_REMARK.sub("", f" {text.strip()}"))) or " ".join(_words(text))
        full = " ".join(_words(text))
        for candidate in (stripped, full):
            for entry in self._entries:
                if candidate in entry.keys:
                    return entry.type_id, None
        best = self._closest(stripped, full)
        if best is None:
            raise UnknownNameError("manipulation type name", text.strip(), self._valid)
        return best, f"{text.strip()!r} is not a type name or id; read as the closest valid id {best!r}"

    def _closest(self, stripped: str, full: str) -> str | None:
        best, best_score = None, 0.0
        for candidate in dict.fromkeys([stripped, full]):
            words = _core(candidate.split())
            for entry in self._entries:
                score = self._score(candidate, words, entry)
                if score > best_score:
                    best, best_score = entry.type_id, score
        return best if best is not None and best_score >= MIN_SCORE else None

    @staticmethod
    def _score(candidate: str, words: frozenset[str], entry: _Entry) -> float:
        if not words:
            return 0.0
        covered = len(entry.core & words) / len(entry.core)  # how much of the type's name is there
        precise = len(entry.core & words) / len(words)  # how much of the text is the name
        fuzzy = max(difflib.SequenceMatcher(None, candidate, key).ratio() for key in entry.keys)
        return max(0.75 * covered + 0.25 * precise if covered == 1.0 else 0.6 * covered * precise, fuzzy)
