"""What every wrist-input source delivers: a target wrist pose per hand, in the robot's world frame.

World frame: z up, x forward (away from the operator, across the table), y to the
operator's left; metres, quaternions wxyz. Sources: :class:`ScriptedWristInput`
(waypoints), :class:`ReplayWristInput` (a JSON Lines file) and, in
:mod:`typetele.devices.quest`, a Quest 3 controller through a WebXR page.

The clutch (:class:`Clutch`): while a hand's grip button is held, its wrist target
follows the controller's *relative* motion since the grip was pressed, applied to
where the target was then (position deltas in the world frame, scaled by
``scale``; orientation deltas applied on the left, in the world frame). Released,
the target holds still and the controller can be moved freely, so the operator can
ratchet the arm across a range larger than their reach.
"""

from __future__ import annotations

import bisect
import itertools
import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from typetele.devices.errors import DeviceError, StreamFileError
from typetele.devices.jsonl_stream import read_samples, stream_header
from typetele.devices.robot import Pose

FloatArray = npt.NDArray[np.float64]
SIDES = ("left", "right")
WRIST_STREAM_FORMAT = "typetele.wrist_stream"
WRIST_STREAM_VERSION = 1


@dataclass(frozen=True)
class Buttons:
    """One controller's inputs: ``trigger`` and ``grip`` in [0, 1], face buttons, thumbstick (2,) in [-1, 1]."""

    trigger: float = 0.0
    grip: float = 0.0
    a: bool = False
    b: bool = False
    thumbstick: tuple[float, float] = (0.0, 0.0)

    def to_json(self) -> dict[str, Any]:
        return {"trigger": self.trigger, "grip": self.grip, "a": self.a, "b": self.b,
                "thumbstick": list(self.thumbstick)}


@dataclass(frozen=True)
class WristFrame:
    """One sample of both wrists.

    Attributes:
        left, right: target wrist pose ``world_T_wrist`` per hand, ``None`` when that hand is untracked.
        buttons: ``{"left": Buttons, "right": Buttons}`` of the hands that reported any.
        timestamp: s on the source's clock (monotonic for live sources).
        stale: the newest sample is older than the source's timeout.
    """

    left: Pose | None
    right: Pose | None
    buttons: Mapping[str, Buttons] = field(default_factory=dict)
    timestamp: float = 0.0
    stale: bool = False

    def pose(self, side: str) -> Pose | None:
        if side not in SIDES:
            from typetele.errors import UnknownNameError

            raise UnknownNameError("side", side, SIDES)
        return self.left if side == "left" else self.right


@dataclass(frozen=True)
class WristStatus:
    """Health of a wrist-input source.

    Attributes:
        frames: samples received (live) or delivered (scripted, replay).
        malformed: messages that were not valid protocol (bad JSON, shapes, numbers, implausible values or
            jumps); skipped.
        foreign: well-formed JSON that is not this protocol (other type or version); skipped.
        clients: connected clients (live sources).
        age_s: seconds since the newest sample, ``None`` before the first.
        stale: no sample, or the newest is older than the timeout.
    """

    frames: int
    malformed: int = 0
    foreign: int = 0
    clients: int = 0
    age_s: float | None = None
    stale: bool = True


@runtime_checkable
class WristInput(Protocol):
    """A source of :class:`WristFrame` samples. ``start()``/``stop()`` own any thread; ``latest()`` never blocks."""

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def latest(self) -> WristFrame | None:
        """The newest sample, or ``None`` before the first."""
        ...

    def status(self) -> WristStatus: ...


def _pose_at(times: Sequence[float], poses: Sequence[Pose | None], t: float) -> Pose | None:
    """Piecewise linear position / slerp orientation through ``poses`` at ``times``; ``None`` where a side is."""
    from typetele.control.rotations import quat_slerp

    if t <= times[0]:
        return poses[0]
    if t >= times[-1]:
        return poses[-1]
    i = bisect.bisect_right(times, t) - 1
    a, b = poses[i], poses[i + 1]
    if a is None or b is None:
        return a
    u = (t - times[i]) / (times[i + 1] - times[i])
    return Pose((1 - u) * a.pos + u * b.pos, quat_slerp(a.quat, b.quat, u))


@dataclass(frozen=True)
class Waypoint:
    """Both wrist targets at time ``t`` s after ``start()``; ``None`` for an untracked hand."""

    t: float
    left: Pose | None
    right: Pose | None
    buttons: Mapping[str, Buttons] = field(default_factory=dict)


class ScriptedWristInput:
    """Wrist targets through timed waypoints, with optional seeded noise.

    Between waypoints positions move linearly and orientations by slerp; after the
    last one the targets hold (``loop=False``) or the script repeats.

    Args:
        waypoints: at least one, with strictly increasing ``t``.
        noise_pos_m, noise_rot_rad: standard deviation of Gaussian noise added per sample.
        seed: of the noise generator.
        clock: s, monotonic; injectable for tests.
    """

    def __init__(
        self,
        waypoints: Sequence[Waypoint],
        *,
        loop: bool = False,
        noise_pos_m: float = 0.0,
        noise_rot_rad: float = 0.0,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not waypoints:
            raise DeviceError("scripted wrist input needs at least one waypoint")
        times = [w.t for w in waypoints]
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise DeviceError(f"waypoint times must increase strictly, got {times}")
        if noise_pos_m < 0 or noise_rot_rad < 0:
            raise DeviceError("noise standard deviations must be >= 0")
        self.waypoints = list(waypoints)
        self._times = times
        self.loop, self.noise_pos_m, self.noise_rot_rad = loop, noise_pos_m, noise_rot_rad
        self._rng = np.random.default_rng(seed)
        self._clock = clock
        self._start: float | None = None
        self._delivered = 0

    def start(self) -> None:
        self._start = self._clock()

    def stop(self) -> None:
        self._start = None

    def at(self, t: float) -> WristFrame:
        """The scripted frame ``t`` s after the start (noise drawn afresh)."""
        from typetele.control.rotations import quat_from_rotvec, quat_mul

        span = self._times[-1] - self._times[0]
        if self.loop and span > 0:
            t = self._times[0] + (t - self._times[0]) % span
        poses = {}
        for side in SIDES:
            pose = _pose_at(self._times, [getattr(w, side) for w in self.waypoints], t)
            if pose is not None and (self.noise_pos_m or self.noise_rot_rad):
                dq = quat_from_rotvec(self._rng.normal(0.0, self.noise_rot_rad, 3))
                pose = Pose(pose.pos + self._rng.normal(0.0, self.noise_pos_m, 3), quat_mul(dq, pose.quat))
            poses[side] = pose
        i = max(bisect.bisect_right(self._times, t) - 1, 0)
        return WristFrame(poses["left"], poses["right"], self.waypoints[i].buttons, timestamp=t)

    def latest(self) -> WristFrame | None:
        if self._start is None:
            return None
        self._delivered += 1
        frame = self.at(self._clock() - self._start)
        return WristFrame(frame.left, frame.right, frame.buttons, timestamp=self._clock())

    def status(self) -> WristStatus:
        running = self._start is not None
        return WristStatus(frames=self._delivered, stale=not running, age_s=0.0 if running else None)


# ---------------------------------------------------------------- JSON Lines streams
def _pose_json(pose: Pose | None) -> dict[str, list[float]] | None:
    """A pose as JSON; a lost (``None``) or non-finite pose is written as ``null``, so the file stays strict JSON."""
    if pose is None or not (np.isfinite(pose.pos).all() and np.isfinite(pose.quat).all()):
        return None
    return {"pos": np.round(pose.pos, 7).tolist(), "quat": np.round(pose.quat, 8).tolist()}


def _parse_pose(value: Any, source: str, line: int, side: str) -> Pose | None:
    if value is None:
        return None
    try:
        pos = np.asarray(value["pos"], dtype=np.float64)
        quat = np.asarray(value["quat"], dtype=np.float64)
    except (TypeError, KeyError, ValueError):
        problem = f"{side!r} must be null or {{'pos': [x, y, z], 'quat': [w, x, y, z]}}"
        raise StreamFileError(source, line, problem) from None
    if pos.shape != (3,) or quat.shape != (4,) or not (np.isfinite(pos).all() and np.isfinite(quat).all()):
        raise StreamFileError(source, line, f"{side!r}: pos needs 3 and quat 4 finite numbers")
    if abs(np.linalg.norm(quat) - 1.0) > 1e-3:
        raise StreamFileError(source, line, f"{side!r}: quat must be a unit quaternion (wxyz)")
    return Pose(pos, quat)


def _parse_buttons(value: Any) -> Buttons:
    if not isinstance(value, dict):
        return Buttons()
    stick = value.get("thumbstick", (0.0, 0.0))
    return Buttons(trigger=float(value.get("trigger", 0.0)), grip=float(value.get("grip", 0.0)),
                   a=bool(value.get("a", False)), b=bool(value.get("b", False)),
                   thumbstick=(float(stick[0]), float(stick[1])))


def write_wrist_stream(path: Path | str, frames: Iterable[WristFrame]) -> Path:
    """Write frames to a JSON Lines wrist stream: a header line, then ``{"t", "left", "right", "buttons"}`` lines.

    Poses are ``world_T_wrist`` with ``pos`` m and ``quat`` wxyz; ``t`` is s.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as f:
        f.write(json.dumps(stream_header(WRIST_STREAM_FORMAT, WRIST_STREAM_VERSION)) + "\n")
        for frame in frames:
            if not np.isfinite(frame.timestamp):
                raise StreamFileError(str(path), None, f"a frame's timestamp is {frame.timestamp}; it must be finite")
            entry = {"t": frame.timestamp, "left": _pose_json(frame.left), "right": _pose_json(frame.right),
                     "buttons": {side: b.to_json() for side, b in frame.buttons.items()}}
            f.write(json.dumps(entry, allow_nan=False) + "\n")
    return path


def read_wrist_stream(path: Path | str) -> list[WristFrame]:
    """All samples of a wrist stream file.

    Raises:
        StreamFileError: naming the file, the line and what is wrong.
    """
    source = str(path)
    samples = read_samples(path, format_name=WRIST_STREAM_FORMAT, version=WRIST_STREAM_VERSION, kind="wrist")
    frames = []
    for number, entry in samples:
        buttons = entry.get("buttons") or {}
        frames.append(
            WristFrame(
                _parse_pose(entry.get("left"), source, number, "left"),
                _parse_pose(entry.get("right"), source, number, "right"),
                {side: _parse_buttons(buttons[side]) for side in SIDES if side in buttons},
                timestamp=float(entry["t"]),
            )
        )
    return frames


class ReplayWristInput:
    """Plays a wrist stream back in real time from ``start()`` (holding the last sample, or looping).

    After the end without ``loop``, frames turn stale after ``stale_after_s``.
    """

    def __init__(
        self,
        frames: Sequence[WristFrame] | Path | str,
        *,
        loop: bool = False,
        stale_after_s: float = 0.25,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.frames = read_wrist_stream(frames) if isinstance(frames, (str, Path)) else list(frames)
        if not self.frames:
            raise StreamFileError("<frames>", None, "nothing to replay")
        t0 = self.frames[0].timestamp
        self._times = [f.timestamp - t0 for f in self.frames]
        self.loop, self.stale_after_s, self._clock = loop, stale_after_s, clock
        self._start: float | None = None
        self._delivered = 0

    def start(self) -> None:
        self._start = self._clock()

    def stop(self) -> None:
        self._start = None

    def _elapsed(self) -> float:
        assert self._start is not None
        elapsed = self._clock() - self._start
        return elapsed % self._times[-1] if self.loop and self._times[-1] > 0 else elapsed

    def latest(self) -> WristFrame | None:
        if self._start is None:
            return None
        elapsed = self._elapsed()
        i = max(bisect.bisect_right(self._times, elapsed) - 1, 0)
        self._delivered += 1
        src = self.frames[i]
        stale = not self.loop and elapsed - self._times[-1] > self.stale_after_s
        return WristFrame(src.left, src.right, src.buttons, timestamp=self._start + self._times[i], stale=stale)

    def status(self) -> WristStatus:
        if self._start is None:
            return WristStatus(frames=self._delivered)
        over = 0.0 if self.loop else max(self._elapsed() - self._times[-1], 0.0)
        return WristStatus(frames=self._delivered, age_s=over, stale=over > self.stale_after_s)


# ---------------------------------------------------------------- clutch
class Clutch:
    """Relative wrist motion while a grip is held (see the module docstring).

    Args:
        home: the target each hand starts from (typically the robot's wrist pose now).
        threshold: grip value in [0, 1] that engages; it releases below ``threshold - hysteresis``.
        scale: controller metres per wrist metre (1 = one to one).
    """

    def __init__(self, home: Mapping[str, Pose], *, threshold: float = 0.5, hysteresis: float = 0.1,
                 scale: float = 1.0) -> None:
        missing = [s for s in SIDES if s not in home]
        if missing:
            raise DeviceError(f"clutch: a home pose is needed for {', '.join(missing)}")
        self.threshold, self.hysteresis, self.scale = threshold, hysteresis, scale
        self.target: dict[str, Pose] = dict(home)
        self._anchor: dict[str, tuple[Pose, Pose] | None] = dict.fromkeys(SIDES)

    def engaged(self, side: str) -> bool:
        return self._anchor[side] is not None

    def reset(self, side: str, pose: Pose) -> None:
        """Put ``side``'s target at ``pose`` and release it."""
        self.target[side], self._anchor[side] = pose, None

    def update(self, side: str, controller: Pose | None, grip: float) -> Pose:
        """Feed the controller pose and grip value of ``side``; returns its wrist target.

        The target stays finite whatever arrives: a non-finite controller pose or grip releases the
        clutch, and a step whose result would not be finite (e.g. two huge, finite positions) is
        skipped, the clutch re-engaging from the held target at the next valid pose.
        """
        from typetele.control.rotations import quat_conj, quat_mul

        threshold = self.threshold - self.hysteresis if self.engaged(side) else self.threshold
        held = math.isfinite(grip) and grip >= threshold
        if controller is None or not held or not (np.isfinite(controller.pos).all()
                                                  and np.isfinite(controller.quat).all()):
            self._anchor[side] = None
            return self.target[side]
        anchor = self._anchor[side]
        if anchor is None:
            self._anchor[side] = anchor = (controller, self.target[side])
        start_ctrl, start_target = anchor
        with np.errstate(over="ignore", invalid="ignore"):
            pos = start_target.pos + self.scale * (controller.pos - start_ctrl.pos)
            quat = quat_mul(quat_mul(controller.quat, quat_conj(start_ctrl.quat)), start_target.quat)
        if not (np.isfinite(pos).all() and np.isfinite(quat).all()):
            self._anchor[side] = None
            return self.target[side]
        self.target[side] = Pose(pos, quat)
        return self.target[side]
