"""Per-operator calibration: fingertip positions of a stretched and a contracted hand.

The operator shows a stretched hand, then a contracted one; for each hand and
fingertip we keep the mean wrist-frame position over a short window, leaving out
frames in which the hand moved. A :class:`Calibration` is saved as JSON per operator
and reloaded; it is refused when a finger's stretch and contract positions are
closer than ``min_span_m`` or not finite.

The same procedure runs live (:func:`record_calibration`) or on a recorded stream
(:func:`calibrate_frames`): both cut the stream with one :class:`CalibrationSchedule`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.devices.hand_input import N_FINGERS, HandFrame, HandInput, side_index
from typetele.mapping.errors import CalibrationError
from typetele.robots.fingers import FINGERS, SIDES, Side

FloatArray = npt.NDArray[np.float64]
CALIBRATION_FORMAT = "typetele.calibration"
CALIBRATION_VERSION = 1
MIN_SPAN_M = 0.005
POSES = ("stretch", "contract")


@dataclass(frozen=True)
class HandCalibration:
    """One hand's calibration: (5, 3) m wrist-frame fingertips, stretched and contracted."""

    stretch: FloatArray
    contract: FloatArray


def check_hand(side: str, stretch: FloatArray, contract: FloatArray, min_span_m: float = MIN_SPAN_M) -> None:
    """Raise :class:`CalibrationError` naming the hand and finger if ``stretch``/``contract`` are unusable."""
    for pose, points in (("stretch", stretch), ("contract", contract)):
        if np.shape(points) != (N_FINGERS, 3):
            raise CalibrationError(
                f"{side} hand {pose}: expected (5, 3) fingertip positions, got shape {np.shape(points)}"
            )
        bad = ~np.all(np.isfinite(points), axis=1)
        if bad.any():
            finger = FINGERS[int(np.argmax(bad))]
            raise CalibrationError(
                f"{side} hand, {finger}: the {pose} position is not a number (NaN/inf); the glove lost that "
                f"finger. Check the glove is tracking every finger and record the {pose} pose again."
            )
    span = np.linalg.norm(contract - stretch, axis=1)
    short = span < min_span_m
    if short.any():
        finger = FINGERS[int(np.argmax(short))]
        raise CalibrationError(
            f"{side} hand, {finger}: stretch and contract fingertips are only {span[short][0] * 1000:.1f} mm apart "
            f"(need at least {min_span_m * 1000:.0f} mm). Record again: straighten and spread the fingers fully "
            f"for 'stretch', then curl the {finger} fully for 'contract'."
        )


@dataclass(frozen=True, kw_only=True)
class Calibration:
    """Stretch and contract fingertips of one operator's hands (wrist frame, m).

    Attributes:
        operator: who was calibrated (names the file by default).
        hands: side -> :class:`HandCalibration`, for the sides that were calibrated.
        created: ISO 8601 time of the recording.
        min_span_m: the smallest stretch-to-contract distance accepted per fingertip.
    """

    operator: str
    hands: Mapping[str, HandCalibration]
    created: str = field(default_factory=lambda: datetime.now(timezone.utc).isoformat(timespec="seconds"))
    min_span_m: float = MIN_SPAN_M

    def __post_init__(self) -> None:
        if not self.hands:
            raise CalibrationError("a calibration needs at least one hand")
        for side, hand in self.hands.items():
            side_index(side)
            check_hand(side, hand.stretch, hand.contract, self.min_span_m)

    @property
    def sides(self) -> tuple[Side, ...]:
        return tuple(s for s in SIDES if s in self.hands)

    def stacked(self) -> tuple[FloatArray, FloatArray]:
        """``(stretch, contract)``, each (2, 5, 3) m ``[left, right]``; NaN for a missing hand."""
        stretch = np.full((2, N_FINGERS, 3), np.nan)
        contract = np.full((2, N_FINGERS, 3), np.nan)
        for side, hand in self.hands.items():
            stretch[side_index(side)], contract[side_index(side)] = hand.stretch, hand.contract
        return stretch, contract

    # ------------------------------------------------------------------ files
    def as_dict(self) -> dict[str, Any]:
        def points(a: FloatArray) -> dict[str, list[float]]:
            return {f: [round(float(v), 7) for v in a[i]] for i, f in enumerate(FINGERS)}

        return {
            "format": CALIBRATION_FORMAT,
            "version": CALIBRATION_VERSION,
            "operator": self.operator,
            "created": self.created,
            "frame": "wrist",
            "units": "m",
            "min_span_m": self.min_span_m,
            "hands": {s: {"stretch": points(h.stretch), "contract": points(h.contract)} for s, h in self.hands.items()},
        }

    def save(self, path: Path | str) -> Path:
        """Write the calibration as JSON (parent folders created)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.as_dict(), indent=2) + "\n", encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: Path | str) -> Calibration:
        """Read a calibration file; problems raise :class:`CalibrationError` naming file and field."""
        source = str(path)
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except OSError as exc:
            raise CalibrationError(
                f"{source}: cannot be read ({exc}); run `typetele calibrate --out {source}`"
            ) from exc
        except json.JSONDecodeError as exc:
            raise CalibrationError(f"{source}: not valid JSON ({exc})") from exc
        return cls.from_dict(data, source)

    @classmethod
    def from_dict(cls, data: Any, source: str = "<memory>") -> Calibration:
        if not isinstance(data, dict) or data.get("format") != CALIBRATION_FORMAT:
            raise CalibrationError(
                f"{source}: not a TypeTele calibration (field 'format' must be {CALIBRATION_FORMAT!r})"
            )
        if data.get("version") != CALIBRATION_VERSION:
            raise CalibrationError(
                f"{source}: field 'version' is {data.get('version')!r}, expected {CALIBRATION_VERSION}"
            )
        hands_raw = data.get("hands")
        if not isinstance(hands_raw, dict) or not hands_raw:
            raise CalibrationError(f"{source}: field 'hands' must map 'left'/'right' to stretch and contract points")
        hands: dict[str, HandCalibration] = {}
        for side, entry in hands_raw.items():
            if side not in SIDES:
                raise CalibrationError(f"{source}: field 'hands.{side}': not a side; valid: {', '.join(SIDES)}")
            arrays = []
            for pose in POSES:
                pts = entry.get(pose) if isinstance(entry, dict) else None
                try:
                    arrays.append(np.array([pts[f] for f in FINGERS], dtype=np.float64))  # type: ignore[index]
                except (KeyError, TypeError, ValueError):
                    raise CalibrationError(
                        f"{source}: field 'hands.{side}.{pose}' must give [x, y, z] (m) "
                        f"for each of {', '.join(FINGERS)}"
                    ) from None
            if any(a.shape != (N_FINGERS, 3) for a in arrays):
                raise CalibrationError(f"{source}: field 'hands.{side}': each fingertip needs 3 coordinates")
            hands[side] = HandCalibration(stretch=arrays[0], contract=arrays[1])
        try:
            return cls(
                operator=str(data.get("operator", "operator")),
                hands=hands,
                created=str(data.get("created", "")),
                min_span_m=float(data.get("min_span_m", MIN_SPAN_M)),
            )
        except CalibrationError as exc:
            raise CalibrationError(f"{source}: {exc}") from None


# --------------------------------------------------------------------------- capture


def still_mean(tips: FloatArray, times: FloatArray, *, max_speed: float = 0.05, min_frames: int = 5) -> FloatArray:
    """(5, 3) mean fingertips over the frames in which no fingertip moved faster than ``max_speed``.

    Args:
        tips: (n, 5, 3) m fingertips of one hand.
        times: (n,) s sample times, increasing.
        max_speed: m/s; a frame is "moving" if any fingertip's speed (central
            difference with its neighbours) exceeds it.
        min_frames: fewest still frames accepted.

    Raises:
        CalibrationError: too few still (finite) frames.
    """
    tips, times = np.asarray(tips, dtype=np.float64), np.asarray(times, dtype=np.float64)
    finite = np.all(np.isfinite(tips), axis=(1, 2))
    tips, times = tips[finite], times[finite]
    n = len(tips)
    if n < min_frames:
        raise CalibrationError(
            f"only {n} frames with every fingertip tracked (need {min_frames}); keep the hand in view"
        )
    if n >= 2:
        dt = np.maximum(np.gradient(times), 1e-6)
        speed = np.linalg.norm(np.gradient(tips, axis=0), axis=2).max(axis=1) / dt
        still = speed <= max_speed
    else:
        still = np.ones(n, dtype=bool)
    if still.sum() < min_frames:
        raise CalibrationError(
            f"the hand moved: only {int(still.sum())} of {n} frames were still (fingertips slower than "
            f"{max_speed * 100:.0f} cm/s; need {min_frames}). Hold the pose still and record again."
        )
    return tips[still].mean(axis=0)


@dataclass(frozen=True, kw_only=True)
class CalibrationSchedule:
    """Timing of the procedure, seconds from its start.

    Stretch: settle for ``settle_s``, record ``window_s``; then contract the same way.
    """

    settle_s: float = 2.0
    window_s: float = 1.0

    def window(self, pose: str) -> tuple[float, float]:
        """(start, end) s of the recording window of ``pose`` (``stretch`` or ``contract``)."""
        offset = 0.0 if pose == "stretch" else self.settle_s + self.window_s
        return offset + self.settle_s, offset + self.settle_s + self.window_s

    @property
    def total_s(self) -> float:
        return 2.0 * (self.settle_s + self.window_s)


def calibrate_frames(
    frames: Sequence[HandFrame],
    *,
    operator: str = "operator",
    schedule: CalibrationSchedule | None = None,
    sides: Sequence[str] = SIDES,
    max_speed: float = 0.05,
    min_frames: int = 5,
    min_span_m: float = MIN_SPAN_M,
) -> Calibration:
    """Calibration from a stream following ``schedule`` (times relative to its first frame)."""
    schedule = schedule or CalibrationSchedule()
    if not frames:
        raise CalibrationError("no frames to calibrate from; is the hand-input source sending?")
    times = np.array([f.timestamp for f in frames]) - frames[0].timestamp
    tips = np.stack([f.tips for f in frames])  # (n, 2, 5, 3)
    valid = np.stack([f.valid for f in frames])  # (n, 2)
    hands: dict[str, HandCalibration] = {}
    for side in sides:
        i = side_index(side)
        poses = {}
        for pose in POSES:
            lo, hi = schedule.window(pose)
            pick = (times >= lo) & (times <= hi) & valid[:, i]
            try:
                poses[pose] = still_mean(tips[pick, i], times[pick], max_speed=max_speed, min_frames=min_frames)
            except CalibrationError as exc:
                raise CalibrationError(f"{side} hand, {pose} pose ({lo:.1f}-{hi:.1f} s): {exc}") from None
        hands[side] = HandCalibration(stretch=poses["stretch"], contract=poses["contract"])
    return Calibration(operator=operator, hands=hands, min_span_m=min_span_m)


def record_calibration(
    source: HandInput,
    *,
    schedule: CalibrationSchedule | None = None,
    rate_hz: float = 100.0,
    prompt: Callable[[str], None] = print,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> list[HandFrame]:
    """Run the procedure on a started live source; returns the frames, stamped from its start.

    ``prompt`` receives the instructions at each phase. Feed the result to
    :func:`calibrate_frames` with the same ``schedule``.
    """
    schedule = schedule or CalibrationSchedule()
    cues = [
        (0.0, "Show a STRETCHED hand: fingers straight and spread. Hold still."),
        (schedule.window("stretch")[0], "Recording stretch... hold still."),
        (schedule.window("stretch")[1], "Now CONTRACT: curl every finger fully. Hold still."),
        (schedule.window("contract")[0], "Recording contract... hold still."),
    ]
    frames: list[HandFrame] = []
    start = clock()
    period = 1.0 / rate_hz
    last_seen: float | None = None
    while (elapsed := clock() - start) <= schedule.total_s:
        while cues and elapsed >= cues[0][0]:
            prompt(cues.pop(0)[1])
        frame = source.latest()
        if frame is not None and frame.timestamp != last_seen:
            last_seen = frame.timestamp
            frames.append(HandFrame(tips=frame.tips, valid=frame.valid, timestamp=elapsed))
        sleep(period)
    prompt("Done.")
    return frames
