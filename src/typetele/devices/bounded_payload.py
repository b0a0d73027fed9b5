"""Decoding untrusted datagrams (LZ4 frames, JSON) within fixed bounds.

Every function here either returns a value or raises :class:`PayloadError` with a
``reason``; none allocates more than its limits allow, recurses without bound or lets
a hostile number escape as ``OverflowError``/``ValueError``:

- a datagram longer than ``max_datagram_bytes`` is refused (``oversize``);
- an LZ4 frame whose header claims more than ``max_bytes`` is refused before any
  allocation, and decompression stops at ``max_bytes`` whatever the header says;
- JSON nested deeper than ``max_depth`` is refused before it is parsed;
- an integer literal longer than ``max_int_digits`` is refused (Python would build it,
  or refuse it with ``ValueError`` past 4,300 digits); floats too large become
  ``inf``, which callers reject with their own finiteness checks.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from typetele.devices.errors import DeviceError

LZ4_FRAME_MAGIC = b"\x04\x22\x4d\x18"
PAYLOAD_REASONS = ("empty", "oversize", "truncated", "malformed")
_BRACKETS = bytes.maketrans(b"[{]}", b"\x01\x01\xff\xff")
_NOT_BRACKET_OR_QUOTE = bytes(c for c in range(256) if c not in b'[{]}"')


class PayloadError(DeviceError):
    """A datagram that cannot be decoded; ``reason`` is one of :data:`PAYLOAD_REASONS`."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"payload refused ({reason}): {detail}")
        self.reason, self.detail = reason, detail


@dataclass(frozen=True)
class PayloadLimits:
    """Bounds on one datagram.

    Attributes:
        max_datagram_bytes: bytes on the wire (a UDP datagram is at most 65,535).
        max_bytes: bytes of decompressed payload.
        max_depth: nesting of JSON arrays and objects.
        max_int_digits: characters of one JSON integer literal (sign included).
    """

    max_datagram_bytes: int = 65535
    max_bytes: int = 1 << 20
    max_depth: int = 32
    max_int_digits: int = 20


def is_lz4_frame(data: bytes) -> bool:
    """Whether ``data`` starts with the LZ4 frame magic number."""
    return data[:4] == LZ4_FRAME_MAGIC


def decompress_lz4_frame(data: bytes, max_bytes: int) -> bytes:
    """The content of one LZ4 frame, never more than ``max_bytes`` long.

    The header's content size (when present) is checked first; decompression is
    capped at ``max_bytes + 1`` output bytes, so a header that lies cannot allocate.

    Raises:
        PayloadError: ``truncated`` (the frame ends early), ``oversize`` or ``malformed``.
    """
    import lz4.frame

    try:
        info = lz4.frame.get_frame_info(data)
    except RuntimeError as exc:
        reason = "truncated" if "incomplete" in str(exc) else "malformed"
        raise PayloadError(reason, f"LZ4 frame header: {exc}") from None
    claimed = int(info.get("content_size") or 0)
    if claimed > max_bytes:
        raise PayloadError("oversize", f"LZ4 frame claims {claimed} bytes, limit {max_bytes}")
    decompressor = lz4.frame.LZ4FrameDecompressor()
    try:
        out = decompressor.decompress(data, max_length=max_bytes + 1)
    except RuntimeError as exc:
        raise PayloadError("malformed", f"LZ4 frame: {exc}") from None
    if len(out) > max_bytes:
        raise PayloadError("oversize", f"LZ4 frame content exceeds {max_bytes} bytes")
    if not decompressor.eof:
        raise PayloadError("truncated", f"LZ4 frame ends early after {len(data)} bytes ({len(out)} decoded)")
    return out


def json_depth(data: bytes) -> int:
    """Deepest nesting of arrays and objects in JSON text ``data``, brackets in strings ignored.

    Linear time, no recursion: escaped backslashes and quotes are dropped, then what
    lies between unescaped quotes (string contents) is skipped.
    """
    if b"\\" in data:
        data = data.replace(b"\\\\", b"").replace(b'\\"', b"")
    stripped = data.translate(None, _NOT_BRACKET_OR_QUOTE)
    brackets = b"".join(stripped.split(b'"')[::2]).translate(_BRACKETS)
    if not brackets:
        return 0
    return int(np.frombuffer(brackets, dtype=np.int8).cumsum(dtype=np.int64).max())


def loads_bounded(data: bytes, limits: PayloadLimits = PayloadLimits()) -> Any:
    """The JSON value of UTF-8 ``data`` (bytes already decompressed), within ``limits``.

    Raises:
        PayloadError: ``oversize``, ``truncated`` or ``malformed``.
    """
    if len(data) > limits.max_bytes:
        raise PayloadError("oversize", f"{len(data)} bytes of JSON, limit {limits.max_bytes}")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise PayloadError("malformed", f"not UTF-8 JSON ({exc.reason} at byte {exc.start})") from None
    depth = json_depth(data)
    if depth > limits.max_depth:
        raise PayloadError("malformed", f"JSON nested {depth} deep, limit {limits.max_depth}")

    def bounded_int(literal: str) -> int:
        if len(literal) > limits.max_int_digits:
            raise PayloadError("malformed", f"integer literal of {len(literal)} characters")
        return int(literal)

    try:
        return json.loads(text, parse_int=bounded_int)
    except json.JSONDecodeError as exc:
        cut = exc.pos >= len(text.rstrip()) or exc.msg.startswith("Unterminated string")
        reason = "truncated" if cut else "malformed"
        raise PayloadError(reason, f"JSON: {exc.msg} at {exc.pos} of {len(text)}") from None
    except RecursionError:  # unreachable within max_depth; kept as a last guard
        raise PayloadError("malformed", "JSON nested too deep") from None


def decode_json_datagram(data: bytes, limits: PayloadLimits = PayloadLimits()) -> Any:
    """The JSON value of one datagram: plain UTF-8 JSON or an LZ4 frame of it.

    Raises:
        PayloadError: ``empty``, ``oversize``, ``truncated`` or ``malformed``.
    """
    if not data:
        raise PayloadError("empty", "zero-length datagram")
    if len(data) > limits.max_datagram_bytes:
        raise PayloadError("oversize", f"{len(data)}-byte datagram, limit {limits.max_datagram_bytes}")
    if is_lz4_frame(data):
        data = decompress_lz4_frame(data, limits.max_bytes)
    return loads_bounded(data, limits)


__all__ = [
    "LZ4_FRAME_MAGIC",
    "PAYLOAD_REASONS",
    "PayloadError",
    "PayloadLimits",
    "decode_json_datagram",
    "decompress_lz4_frame",
    "is_lz4_frame",
    "json_depth",
    "loads_bounded",
]
