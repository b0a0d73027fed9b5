"""The input devices of a live session, named as on the command line.

``--hand rokoko|synthetic|replay:FILE`` and ``--wrist quest|scripted|replay:FILE``:

- ``rokoko``: Rokoko Studio's custom streaming (JSON v3 over UDP, port 14043);
- ``synthetic``: a synthetic glove whose hands open and close on their own, streaming
  at a glove's rate (:class:`StreamingSyntheticHand`);
- ``quest``: the Quest 3 controllers through the WebXR page (grip = clutch);
- ``scripted``: both wrists on a slow loop around where the arms start (:func:`scripted_wrists`);
- ``replay:FILE``: a recorded JSON Lines stream played back in real time.

Every source is stamped on the session's clock, so the age of a sample when its
command goes out is the glove-to-command latency.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from typetele.devices.hand_input import WAKE_MARGIN_S, HandFrame, InputStatus
from typetele.devices.robot import Pose
from typetele.errors import TypeteleError, UnknownNameError

HAND_KINDS = ("rokoko", "synthetic", "replay")
WRIST_KINDS = ("quest", "scripted", "replay")
SIDES = ("left", "right")
Clock = Callable[[], float]


@dataclass(frozen=True)
class DeviceSpec:
    """A device named on the command line: its kind and, for ``replay``, the stream file."""

    kind: str
    file: Path | None = None

    def __str__(self) -> str:
        return f"{self.kind}:{self.file}" if self.file is not None else self.kind


def parse_device(value: str, option: str, kinds: tuple[str, ...]) -> DeviceSpec:
    """``"replay:FILE"`` or a plain kind, checked: the kind is known and a replay file exists.

    Raises:
        UnknownNameError: an unknown kind (listing the valid ones).
        TypeteleError: ``replay`` without a file, or a file that does not exist.
    """
    kind, sep, file = value.partition(":")
    if kind not in kinds:
        raise UnknownNameError(f"{option} device", kind, [*(k for k in kinds if k != "replay"), "replay:FILE"])
    if kind != "replay":
        if sep:
            raise TypeteleError(f"{option} {value!r}: only replay takes a file (replay:FILE)")
        return DeviceSpec(kind)
    if not file:
        raise TypeteleError(f"{option} replay needs a stream file: {option} replay:FILE.jsonl")
    path = Path(file)
    if not path.is_file():
        raise TypeteleError(f"{option} replay: the stream file {file!r} does not exist")
    return DeviceSpec(kind, path)


class StreamingSyntheticHand:
    """A synthetic glove streaming at ``rate_hz``: a new sample at each tick of its clock, stamped then.

    Both hands follow ``script`` (default: every finger opening and closing in 3 s).
    ``latest()`` returns the same frame until the next tick, as a glove's receiver does;
    ``wait_new()`` sleeps until the next tick, as a receiver waits for the next datagram.
    """

    def __init__(self, *, rate_hz: float = 100.0, script: Any = None, tremor_m: float = 0.0005,
                 clock: Clock, seed: int = 0) -> None:
        from typetele.devices.synthetic_hand import SyntheticHand, SyntheticHandInput, sweep_script

        if not rate_hz > 0:
            raise TypeteleError(f"synthetic glove rate must be > 0 Hz, got {rate_hz}")
        self.hands = {s: SyntheticHand(side=s, tremor_m=tremor_m, seed=seed + i) for i, s in enumerate(SIDES)}  # type: ignore[arg-type]
        self.source = SyntheticHandInput(script or sweep_script(period_s=3.0), left=self.hands["left"],
                                         right=self.hands["right"])
        self.period = 1.0 / rate_hz
        self.clock = clock
        self._t0: float | None = None
        self._tick = -1
        self._frame: HandFrame | None = None
        self._frames = 0

    def start(self) -> None:
        self._t0, self._tick, self._frame = self.clock(), -1, None

    def stop(self) -> None:
        self._t0 = None

    def latest(self) -> HandFrame | None:
        if self._t0 is None:
            return None
        tick = int((self.clock() - self._t0) / self.period)
        if tick != self._tick:
            self._tick = tick
            t = tick * self.period
            frame = self.source.frame_at(t)
            self._frame = HandFrame(tips=frame.tips, valid=frame.valid, timestamp=self._t0 + t)
            self._frames += 1
        return self._frame

    def wait_new(self, timeout_s: float) -> bool:
        """Sleep until the next sample is due (True) or ``timeout_s`` (False), wall time."""
        if self._t0 is None:
            time.sleep(timeout_s)
            return False
        due = self._t0 + (self._tick + 1) * self.period - self.clock()
        if due > timeout_s:
            time.sleep(timeout_s)
            return False
        if due > 0:
            time.sleep(due + WAKE_MARGIN_S)
        return True

    def status(self) -> InputStatus:
        running = self._t0 is not None
        return InputStatus(frames=self._frames, dropped=0, age_s=0.0 if running else None, stale=not running)

    def calibration(self) -> Any:
        """The calibration of these two synthetic hands (fully stretched and fully contracted)."""
        return synthetic_calibration(self.hands)


def synthetic_calibration(hands: Mapping[str, Any], operator: str = "synthetic") -> Any:
    """A :class:`~typetele.mapping.calibration.Calibration` of synthetic hands, side -> ``SyntheticHand``:
    each hand fully stretched and fully contracted."""
    from typetele.mapping.calibration import Calibration, HandCalibration

    return Calibration(operator=operator, hands={
        s: HandCalibration(stretch=h.fingertips(0.0), contract=h.fingertips(1.0)) for s, h in hands.items()})


def scripted_wrists(start: Mapping[str, Pose], *, clock: Clock, period_s: float = 8.0,
                    reach_m: float = 0.05, seed: int = 0) -> Any:
    """Both wrists on a slow loop from their start poses (out, across, up and back), repeated.

    Args:
        start: side -> the palm's start pose in the world.
        period_s: one loop, s.
        reach_m: how far the loop goes from the start, m.
    """
    from typetele.devices.wrist_input import ScriptedWristInput, Waypoint

    offsets = np.array([[0, 0, 0], [1, 0, 0.6], [1, 1, 0.6], [0, 1, 0], [0, 0, 0]], dtype=np.float64) * reach_m
    waypoints = []
    for k, offset in enumerate(offsets):
        poses = {}
        for side in SIDES:
            across = 1.0 if side == "left" else -1.0  # each hand loops towards the middle of the table
            poses[side] = Pose(start[side].pos + offset * np.array([1.0, -across, 1.0]), start[side].quat)
        waypoints.append(Waypoint(t=k * period_s / (len(offsets) - 1), left=poses["left"], right=poses["right"]))
    return ScriptedWristInput(waypoints, loop=True, noise_pos_m=0.0005, seed=seed, clock=clock)


def open_hand(spec: DeviceSpec, *, clock: Clock, rokoko_port: int = 14043, rate_hz: float = 100.0) -> Any:
    """The hand input named by ``spec`` (not started)."""
    if spec.kind == "rokoko":
        from typetele.devices.rokoko import RokokoReceiver

        return RokokoReceiver(host="0.0.0.0", port=rokoko_port, clock=clock)
    if spec.kind == "synthetic":
        return StreamingSyntheticHand(rate_hz=rate_hz, clock=clock)
    if spec.kind == "replay":
        from typetele.devices.replay import ReplayInput

        assert spec.file is not None
        return ReplayInput(spec.file, clock=clock)
    raise UnknownNameError("--hand device", spec.kind, HAND_KINDS)


def open_wrist(spec: DeviceSpec, *, home: Mapping[str, Pose], clock: Clock, quest_host: str = "127.0.0.1",
               quest_port: int = 8765) -> Any:
    """The wrist input named by ``spec`` (not started); ``home`` is where each wrist starts."""
    if spec.kind == "scripted":
        return scripted_wrists(home, clock=clock)
    if spec.kind == "quest":
        from typetele.devices.quest import QuestConfig, QuestWristInput

        return QuestWristInput(QuestConfig(host=quest_host, port=quest_port), home=home, clock=clock)
    if spec.kind == "replay":
        from typetele.devices.wrist_input import ReplayWristInput

        assert spec.file is not None
        return ReplayWristInput(spec.file, clock=clock)
    raise UnknownNameError("--wrist device", spec.kind, WRIST_KINDS)


def replay_duration(spec: DeviceSpec) -> float | None:
    """Seconds a replay stream lasts (``None`` for a live device)."""
    if spec.kind != "replay" or spec.file is None:
        return None
    from typetele.devices.replay import ReplayInput, read_stream
    from typetele.devices.wrist_input import read_wrist_stream

    try:
        return ReplayInput(read_stream(spec.file)).duration_s
    except TypeteleError:
        frames = read_wrist_stream(spec.file)
        return frames[-1].timestamp - frames[0].timestamp
