"""Recorded device streams as JSON Lines: a header line, then one timestamped sample per line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from typetele.devices.errors import StreamFileError


def stream_header(format_name: str, version: int) -> dict[str, Any]:
    """The first line of a stream file."""
    return {"format": format_name, "version": version}


def read_samples(path: Path | str, *, format_name: str, version: int, kind: str) -> list[tuple[int, dict[str, Any]]]:
    """(line number, sample) pairs of a stream file, each sample a dict with a numeric ``t`` (s).

    Args:
        kind: what the stream holds, for messages ("hand", "wrist").

    Raises:
        StreamFileError: naming the file, the line and what is wrong.
    """
    source = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise StreamFileError(source, None, f"cannot be read: {exc}") from exc
    if not lines:
        raise StreamFileError(source, None, f"empty file; expected a {kind} stream header line")
    try:
        header = json.loads(lines[0])
    except json.JSONDecodeError:
        header = None
    if not isinstance(header, dict) or header.get("format") != format_name:
        expected = json.dumps(stream_header(format_name, version))
        raise StreamFileError(source, 1, f"not a {kind} stream: the first line must be {expected}")
    if header.get("version") != version:
        raise StreamFileError(source, 1, f"stream version {header.get('version')!r}; this reader knows {version}")
    samples: list[tuple[int, dict[str, Any]]] = []
    for number, text in enumerate(lines[1:], start=2):
        if not text.strip():
            continue
        try:
            entry = json.loads(text)
        except json.JSONDecodeError as exc:
            raise StreamFileError(source, number, f"not JSON: {exc.msg}") from None
        if not isinstance(entry, dict) or not isinstance(entry.get("t"), (int, float)):
            raise StreamFileError(source, number, "each sample needs a numeric 't' (s)")
        samples.append((number, entry))
    if not samples:
        raise StreamFileError(source, None, "the stream has a header but no samples")
    return samples
