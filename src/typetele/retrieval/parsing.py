"""Parse an MLLM answer into plan steps: the paper's text format or a JSON plan.

Text format (the paper's supplement)::

    The task is divided into 3 steps:
    Step 1: Pick up the pan ...
    The types in each step are:
    Step 1:
    Left type: Thick Cylinder Grasp (for squeezing the sauce bottle)
    Right type: Three-Finger Load-Bearing Wrap Grasp (for lifting the pan by the handle)

JSON format: ``{"steps": [{"description": ..., "left": name or null, "right": name or null}]}``,
bare or inside a fenced code block.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from typetele.errors import UnknownNameError
from typetele.retrieval.errors import ParseError
from typetele.retrieval.names import NameResolver

_MARKUP = re.compile(r"[*`#>]+|(?<![A-Za-z0-9])_+|_+(?![A-Za-z0-9])")  # markdown, not the _ inside an id
_TYPES_HEADER = re.compile(r"the\s+types?\s+(?:in|for|of)\s+each\s+step\s+(?:are|is)\s*:?", re.IGNORECASE)
_COUNT = re.compile(r"divided\s+into\s+(\d+)\s+steps?", re.IGNORECASE)
_STEP = re.compile(r"^\s*[-•]?\s*step\s*(\d+)\s*[:.)\-–]\s*", re.IGNORECASE | re.MULTILINE)
_SIDE = re.compile(
    r"(?P<side>left|right|both)(?:\s+hands?)?(?:\s+(?:grasp\s+)?type)?\s*[:=]\s*(?P<name>.*?)"
    r"(?=(?:\s|^)(?:left|right|both)(?:\s+hands?)?(?:\s+(?:grasp\s+)?type)?\s*[:=]|\n|$)",
    re.IGNORECASE | re.DOTALL,
)
_CONTINUE = re.compile(r"\b(same|continue|continues|continuing|keep|keeps|still|as before|unchanged)\b", re.IGNORECASE)
_DESCRIPTION_KEYS = ("description", "subtask", "step", "desc", "task", "action")
_SIDE_KEYS = {
    "left": ("left", "left_type", "left_hand", "lefttype", "left hand", "left type"),
    "right": ("right", "right_type", "right_hand", "righttype", "right hand", "right type"),
}


@dataclass(frozen=True)
class ParsedAnswer:
    """Steps as ``(description, left id, right id)`` and the format they came in (``text``/``json``)."""

    steps: list[tuple[str, str | None, str | None]]
    format: str
    warnings: list[str]


def _clean(text: str) -> str:
    return _MARKUP.sub("", text).strip(" \t-:")


def _split_steps(section: str) -> dict[int, str]:
    """``{step number: text}`` of every ``Step k:`` block in ``section``."""
    marks = list(_STEP.finditer(section))
    out: dict[int, str] = {}
    for i, mark in enumerate(marks):
        end = marks[i + 1].start() if i + 1 < len(marks) else len(section)
        out.setdefault(int(mark.group(1)), section[mark.end() : end].strip())
    return out


class AnswerParser:
    """Turns answers into checked ids with a :class:`NameResolver`."""

    def __init__(self, resolver: NameResolver) -> None:
        self.resolver = resolver

    def parse(self, answer: str) -> ParsedAnswer:
        """Parse ``answer`` in whichever format it is.

        Raises:
            ParseError: no steps, or a type name that matches nothing in the library.
        """
        if not isinstance(answer, str) or not answer.strip():
            raise ParseError("the answer is empty")
        self._notes: list[str] = []
        data = _find_json(answer)
        parsed = self._from_json(data) if data is not None else self._from_text(answer)
        return ParsedAnswer(parsed.steps, parsed.format, [*self._notes, *parsed.warnings])

    # ------------------------------------------------------------------ text
    def _from_text(self, answer: str) -> ParsedAnswer:
        text = _MARKUP.sub("", answer)
        header = _TYPES_HEADER.search(text)
        warnings: list[str] = []
        if header:
            descriptions = _split_steps(text[: header.start()])
            typed = _split_steps(text[header.end() :])
        else:  # one block per step with both the subtask and the types
            typed = _split_steps(text)
            descriptions = {k: _SIDE.split(v, maxsplit=1)[0] for k, v in typed.items()}
        rows: list[tuple[str, str | None, str | None]] = []
        previous: dict[str, str | None] = {"left": None, "right": None}
        for number in sorted(typed):
            sides = self._sides(typed[number], previous, number)
            if sides is None:
                continue
            description = _clean(descriptions.get(number, "")) or f"Step {number}"
            rows.append((" ".join(description.split()), sides["left"], sides["right"]))
            previous = sides
        if not rows:
            raise ParseError(
                "no 'Step k: Left type: ... Right type: ...' lines and no JSON plan in the answer: "
                f"{answer.strip()[:200]!r}"
            )
        count = _COUNT.search(text)
        if count and int(count.group(1)) != len(rows):
            warnings.append(f"the answer announces {count.group(1)} steps but types {len(rows)}")
        return ParsedAnswer(rows, "text", warnings)

    def _sides(self, block: str, previous: Mapping[str, str | None], number: int) -> dict[str, str | None] | None:
        found: dict[str, str] = {}
        for match in _SIDE.finditer(block):
            side = match.group("side").lower()
            for s in ("left", "right") if side == "both" else (side,):
                found.setdefault(s, match.group("name"))
        if not found:
            return None
        return {
            side: self._resolve(found.get(side, "none"), previous[side], f"step {number} {side}")
            for side in ("left", "right")
        }

    # ------------------------------------------------------------------ json
    def _from_json(self, data: Any) -> ParsedAnswer:
        steps = data.get("steps") if isinstance(data, Mapping) else data
        if not isinstance(steps, list) or not steps:
            raise ParseError(f"the JSON answer has no 'steps' list: {json.dumps(data)[:200]}")
        rows: list[tuple[str, str | None, str | None]] = []
        previous: dict[str, str | None] = {"left": None, "right": None}
        for i, step in enumerate(steps, start=1):
            if not isinstance(step, Mapping):
                raise ParseError(f"JSON step {i} is not an object: {step!r}")
            lowered = {str(k).lower().strip(): v for k, v in step.items()}
            description = next((str(lowered[k]) for k in _DESCRIPTION_KEYS if isinstance(lowered.get(k), str)), "")
            sides: dict[str, str | None] = {}
            both = lowered.get("both") or lowered.get("both_hands")
            for side, keys in _SIDE_KEYS.items():
                value = next((lowered[k] for k in keys if k in lowered), both)
                if isinstance(value, Mapping):
                    value = value.get("type") or value.get("name") or value.get("id")
                if value is not None and not isinstance(value, str):
                    raise ParseError(f"JSON step {i} {side}: expected a type name or null, got {value!r}")
                sides[side] = self._resolve(value or "none", previous[side], f"step {i} {side}")
            rows.append((" ".join(description.split()) or f"Step {i}", sides["left"], sides["right"]))
            previous = sides
        return ParsedAnswer(rows, "json", [])

    # ------------------------------------------------------------------ names
    def _resolve(self, name: str, previous: str | None, where: str) -> str | None:
        name = _clean(name)
        try:
            type_id, note = self.resolver.resolve_noted(name)
        except UnknownNameError as exc:
            if previous is not None and _CONTINUE.search(name):
                return previous
            raise ParseError(f"{where}: {exc}") from exc
        if note:
            getattr(self, "_notes", []).append(f"{where}: {note}")
        return type_id


def _find_json(answer: str) -> Any | None:
    """The JSON document in ``answer`` (bare, fenced, or the outermost braces), else ``None``."""
    fenced = re.search(r"```(?:json)?\s*(.*?)```", answer, re.DOTALL | re.IGNORECASE)
    candidates = [fenced.group(1)] if fenced else []
    stripped = answer.strip()
    candidates.append(stripped)
    start, end = stripped.find("{"), stripped.rfind("}")
    if 0 <= start < end:
        candidates.append(stripped[start : end + 1])
    for candidate in candidates:
        try:
            data = json.loads(candidate)
        except (json.JSONDecodeError, ValueError):
            continue
        if isinstance(data, (Mapping, list)):
            return data
    return None
