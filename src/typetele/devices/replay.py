"""Recording and replaying hand-input streams (JSON Lines).

A stream file starts with a header line, then one line per sample::

    {"format": "typetele.hand_stream", "version": 1, "fingers": ["thumb", ...]}
    {"t": 0.01, "left": [[x, y, z] | null x 5] | null, "right": [[x, y, z] | null x 5] | null}

Positions are metres in each hand's wrist frame; ``t`` is seconds on the
recording clock. A hand is ``null`` when it was not seen; a finger is ``null``
when the hand was seen without it (a lost fingertip: NaN in a :class:`HandFrame`).
Every line is strict JSON (no ``NaN``/``Infinity``); bare ``NaN`` in a finger of
older files also reads as a missing finger.
"""

from __future__ import annotations

import bisect
import json
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from typetele.devices.errors import StreamFileError
from typetele.devices.hand_input import N_FINGERS, WAKE_MARGIN_S, HandFrame, InputStatus
from typetele.devices.jsonl_stream import read_samples
from typetele.robots.fingers import FINGERS, SIDES

STREAM_FORMAT = "typetele.hand_stream"
STREAM_VERSION = 1


def _header() -> dict[str, Any]:
    return {"format": STREAM_FORMAT, "version": STREAM_VERSION, "fingers": list(FINGERS)}


def _finger(row: np.ndarray) -> list[float] | None:
    """[x, y, z] m rounded to 0.1 um, or ``None`` for a finger with a non-finite coordinate (missing)."""
    return np.round(row, 7).tolist() if np.all(np.isfinite(row)) else None


def _line(frame: HandFrame) -> str:
    """One sample as a strict-JSON line; a NaN finger becomes ``null``."""
    entry: dict[str, Any] = {"t": float(frame.timestamp)}
    for i, side in enumerate(SIDES):
        entry[side] = [_finger(row) for row in np.asarray(frame.tips[i], dtype=np.float64)] if frame.valid[i] else None
    return json.dumps(entry, allow_nan=False)


class StreamWriter:
    """Appends :class:`HandFrame` samples to a stream file (flushes every line)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[str] | None = self.path.open("w", encoding="utf-8")
        self._file.write(json.dumps(_header()) + "\n")

    def write(self, frame: HandFrame) -> None:
        """Append one sample.

        Raises:
            StreamFileError: the writer is closed, or the sample's timestamp is not finite.
        """
        if self._file is None:
            raise StreamFileError(str(self.path), None, "writer already closed")
        if not np.isfinite(frame.timestamp):
            raise StreamFileError(str(self.path), None, f"sample time t must be finite (s), got {frame.timestamp!r}")
        self._file.write(_line(frame) + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> StreamWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_stream(path: Path | str, frames: Iterable[HandFrame]) -> Path:
    """Write ``frames`` to a new stream file; returns its path."""
    with StreamWriter(path) as writer:
        for frame in frames:
            writer.write(frame)
    return Path(path)


def _hand(value: Any, source: str, line: int, side: str) -> np.ndarray | None:
    """(5, 3) m from a hand entry; a ``null`` (or legacy ``NaN``) finger is a NaN row."""
    if value is None:
        return None
    problem = f"{side!r} must be null or {N_FINGERS} fingers, each null or a finite [x, y, z] (m)"
    if not isinstance(value, list) or len(value) != N_FINGERS:
        raise StreamFileError(source, line, problem)
    hand = np.full((N_FINGERS, 3), np.nan)
    for i, finger in enumerate(value):
        if finger is None:
            continue
        if not (isinstance(finger, list) and len(finger) == 3
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in finger)):
            raise StreamFileError(source, line, problem)
        try:
            row = np.array([float(v) for v in finger])
        except OverflowError:  # an integer too large for a float
            raise StreamFileError(source, line, problem) from None
        if np.any(np.isinf(row)):
            raise StreamFileError(source, line, problem)
        if not np.any(np.isnan(row)):
            hand[i] = row
    return hand


def read_stream(path: Path | str) -> list[HandFrame]:
    """All samples of a stream file.

    Raises:
        StreamFileError: naming the file, the line and what is wrong.
    """
    source = str(path)
    samples = read_samples(path, format_name=STREAM_FORMAT, version=STREAM_VERSION, kind="hand")
    return [
        HandFrame.from_hands(
            float(entry["t"]),
            left=_hand(entry.get("left"), source, number, "left"),
            right=_hand(entry.get("right"), source, number, "right"),
        )
        for number, entry in samples
    ]


class ReplayInput:
    """A :class:`HandInput` that plays a recorded stream back in real time.

    Timestamps are shifted so the first sample plays at ``start()``; with ``loop`` the
    stream repeats, otherwise the last sample stays and turns stale after
    ``stale_after_s``.
    """

    def __init__(
        self,
        frames: list[HandFrame] | Path | str,
        *,
        loop: bool = False,
        speed: float = 1.0,
        stale_after_s: float = 0.25,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.frames = read_stream(frames) if isinstance(frames, (str, Path)) else list(frames)
        if not self.frames:
            raise StreamFileError("<frames>", None, "nothing to replay")
        self.loop, self.speed, self.stale_after_s = loop, speed, stale_after_s
        self._clock = clock
        t0 = self.frames[0].timestamp
        self._times = [f.timestamp - t0 for f in self.frames]
        self._duration = self._times[-1]
        self._start: float | None = None
        self._delivered = 0

    @property
    def duration_s(self) -> float:
        return self._duration

    def start(self) -> None:
        self._start = self._clock()

    def stop(self) -> None:
        self._start = None

    def _elapsed(self) -> float:
        assert self._start is not None
        elapsed = (self._clock() - self._start) * self.speed
        if self.loop and self._duration > 0:
            elapsed %= self._duration
        return elapsed

    def latest(self) -> HandFrame | None:
        if self._start is None:
            return None
        i = max(bisect.bisect_right(self._times, self._elapsed()) - 1, 0)
        self._delivered += 1
        src = self.frames[i]
        return HandFrame(tips=src.tips, valid=src.valid, timestamp=self._start + self._times[i] / self.speed)

    def wait_new(self, timeout_s: float) -> bool:
        """Sleep until the next recorded sample is due (True) or ``timeout_s`` (False), wall time."""
        if self._start is None:
            time.sleep(timeout_s)
            return False
        elapsed = self._elapsed()
        j = bisect.bisect_right(self._times, elapsed)
        if j >= len(self._times):  # the stream has ended (a looping one wraps before its end)
            time.sleep(timeout_s)
            return False
        due = (self._times[j] - elapsed) / self.speed
        if due > timeout_s:
            time.sleep(timeout_s)
            return False
        time.sleep(due + WAKE_MARGIN_S)
        return True

    def status(self) -> InputStatus:
        if self._start is None:
            return InputStatus(frames=self._delivered, dropped=0, age_s=None, stale=True)
        over = 0.0 if self.loop else max(self._elapsed() - self._duration, 0.0) / self.speed
        return InputStatus(frames=self._delivered, dropped=0, age_s=over, stale=over > self.stale_after_s)

    def __iter__(self) -> Iterator[HandFrame]:
        return iter(self.frames)
