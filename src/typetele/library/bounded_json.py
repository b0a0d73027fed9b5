"""JSON from untrusted bytes, within bounds: strict UTF-8, bounded size and nesting, finite numbers.

``json.loads`` alone turns hostile input into tracebacks: a non-UTF-8 byte raises
``UnicodeDecodeError``, 100,000 nested brackets exhaust the recursion limit, a
5,000-digit integer exceeds Python's digit limit, ``1e400`` becomes ``inf`` and
``NaN``/``Infinity`` are accepted although JSON has no such values. :func:`load_bounded_json`
checks all of that and raises :class:`JSONInputError` naming where the problem is (a byte
offset, or the field path of a bad number) and what would be valid.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

from typetele.errors import TypeteleError

FILE_FIELD = "<file>"
ROOT_FIELD = "<root>"
_STRUCTURE = re.compile(r'[\[\]{}"\\]')
_MAX_FLOAT_DIGITS = 308  # an integer with more digits than this overflows a 64-bit float


class JSONInputError(TypeteleError):
    """Bytes that are not bounded, finite JSON; ``field`` is ``<file>`` or the path of a bad value."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field, self.problem = field, problem


class _BadNumber:
    """A JSON number (or NaN/Infinity) that is not a finite 64-bit float; replaced by an error later."""

    def __init__(self, text: str, why: str) -> None:
        self.text, self.why = text, why

    def describe(self) -> str:
        digits = sum(c.isdigit() for c in self.text)
        shown = self.text if len(self.text) <= 24 else f"a {digits}-digit number"
        return f"{shown} {self.why}"


def _parse_int(text: str) -> int | _BadNumber:
    if len(text.lstrip("-")) > _MAX_FLOAT_DIGITS:
        return _BadNumber(text, "does not fit a 64-bit float")
    return int(text)


def _parse_float(text: str) -> float | _BadNumber:
    value = float(text)
    return value if math.isfinite(value) else _BadNumber(text, "does not fit a 64-bit float")


def _parse_constant(text: str) -> _BadNumber:
    return _BadNumber(text, "is not a JSON number")


def decode_utf8(raw: bytes) -> str:
    """``raw`` as strict UTF-8 text (a leading byte-order mark is dropped)."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise JSONInputError(
            FILE_FIELD,
            f"not UTF-8 text: byte 0x{raw[exc.start]:02x} at offset {exc.start} is invalid; valid: UTF-8 text",
        ) from None
    return text.removeprefix("\ufeff")


def check_nesting(text: str, max_depth: int) -> None:
    """Raise :class:`JSONInputError` if objects and lists nest deeper than ``max_depth``.

    Brackets inside strings do not count; the scan is linear in ``len(text)``.
    """
    depth = 0
    in_string = False
    escaped_until = -1
    for match in _STRUCTURE.finditer(text):
        i, char = match.start(), match.group()
        if i < escaped_until:
            continue
        if in_string:
            if char == "\\":
                escaped_until = i + 2
            elif char == '"':
                in_string = False
        elif char == '"':
            in_string = True
        elif char in "[{":
            depth += 1
            if depth > max_depth:
                raise JSONInputError(
                    FILE_FIELD,
                    f"nested deeper than {max_depth} levels (at character {i}); "
                    f"valid: objects and lists nested at most {max_depth} deep",
                )
        elif char in "]}":
            depth -= 1


def _first_bad_number(value: Any, path: str) -> tuple[str, _BadNumber] | None:
    if isinstance(value, _BadNumber):
        return path or ROOT_FIELD, value
    if isinstance(value, dict):
        for key, item in value.items():
            found = _first_bad_number(item, f"{path}.{key}" if path else str(key))
            if found:
                return found
    elif isinstance(value, list):
        for i, item in enumerate(value):
            found = _first_bad_number(item, f"{path}[{i}]")
            if found:
                return found
    return None


def load_bounded_json(raw: bytes, *, max_bytes: int, max_depth: int) -> Any:
    """Parse ``raw`` (UTF-8 JSON) whose numbers are all finite 64-bit floats or integers.

    Raises:
        JSONInputError: oversized, not UTF-8, nested deeper than ``max_depth``, not JSON,
            or holding a number that is not finite (its field path is named).
    """
    if len(raw) > max_bytes:
        raise JSONInputError(FILE_FIELD, f"{len(raw)} bytes is too large; valid: at most {max_bytes} bytes")
    text = decode_utf8(raw)
    check_nesting(text, max_depth)
    try:
        data = json.loads(text, parse_int=_parse_int, parse_float=_parse_float, parse_constant=_parse_constant)
    except json.JSONDecodeError as exc:
        raise JSONInputError(
            FILE_FIELD, f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}; valid: a JSON document"
        ) from None
    except (RecursionError, ValueError) as exc:  # a bound above missed something: still one line
        raise JSONInputError(FILE_FIELD, f"not valid JSON: {exc}; valid: a JSON document") from None
    found = _first_bad_number(data, "")
    if found:
        field, number = found
        raise JSONInputError(field, f"{number.describe()}; valid: a finite number")
    return data
