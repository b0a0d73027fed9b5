"""A person at the controls: the real-time session behind ``typetele teleop``.

:func:`prepare` checks everything the command line names (devices, files, type ids,
ports, display, microphone) in about a second, before anything slow loads, so a
typo ends in one line. :func:`run_live` then builds the simulated robot
(:class:`~typetele.teleop.live_sim.LiveSim`), the devices, the plan and the
recorder, and runs a :class:`LiveSession` on wall-clock time until ``--duration``,
a "stop" (said, typed, from the command file or the console's button), the
console's *end session* button or Ctrl-C; every way out stops the arms and closes
the open recording (committed, so nothing recorded is lost).

:class:`LiveSession` is a :class:`~typetele.teleop.session.Session` whose loop
sleeps on an event between ticks: a hand sample is mapped and sent to the hand the
moment its device thread puts it in the slot, instead of waiting for the next tick
(the glove-to-command latency is then the polling delay plus the mapping, not a
tick period). Commands from the file, voice, the console's text box and its
buttons all go through the session's one command queue.
"""

from __future__ import annotations

import contextlib
import signal
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from typetele.core.realtime import tune_for_control_threads
from typetele.errors import TypeteleError, UnknownNameError
from typetele.teleop.command_file import CommandSchedule, TimedCommand, read_command_file
from typetele.teleop.commands import Command
from typetele.teleop.live_devices import HAND_KINDS, WRIST_KINDS, DeviceSpec, parse_device
from typetele.teleop.session import SIDES, Session, SessionConfig, SessionEvent

ROBOTS = ("sim",)
DATASET_NAME = "dataset.zarr"
DEFAULT_TYPE = "power_sphere_grasp"
DEFAULT_SCENE = "pick_place"
CONSOLE_CLOUD_HZ = 5.0
LIVE_DEPTH_STRIDE = 2  # the live recorder samples its clouds from every second depth pixel, to keep pace


@dataclass(frozen=True, kw_only=True)
class LiveConfig:
    """What ``typetele teleop`` runs (see its ``--help``).

    Attributes:
        robot: ``sim``, or a robot station's ``tcp://HOST:PORT`` (``typetele robot-station``: its drivers,
            real or simulated, behind the same Protocols; it records beside the robot).
        token: the robot station's token (``None``: ``$TYPETELE_LINK_TOKEN``, else none).
        hand, wrist: device names (``rokoko|synthetic|replay:FILE``, ``quest|scripted|replay:FILE``).
        calibration: the operator's calibration file (needed for a glove or a replayed stream).
        task: a command to retrieve the plan from (or a task name of :mod:`typetele.sim.tasks`).
        type_left, type_right: types to start each hand on.
        commands: a file of ``SECONDS TEXT`` lines (:mod:`typetele.teleop.command_file`).
        voice: push-to-talk from the microphone.
        record: folder of the dataset (``DIR/dataset.zarr``).
        duration_s: end after this many seconds (``None``: until stopped).
        console, console_port: the browser console and its port (0: a free one).
        viewer: MuJoCo's interactive window.
        scene: the simulated scene (a task name; default: the task named by ``task``, else pick_place).
        seed: places the scene's objects.
        rate_hz: the session loop's rate, Hz.
        record_fps: recording rate, frames/s.
        width, height: camera image size, px.
        rokoko_port: UDP port of Rokoko Studio's custom streaming.
        quest_host, quest_port: where the Quest's WebXR page is served.
        glove_hz: the synthetic glove's sample rate, Hz.
        backend: retrieval backend for ``task`` and new tasks said during the session.
    """

    robot: str = "sim"
    token: str | None = None
    hand: str = "synthetic"
    wrist: str = "scripted"
    calibration: Path | None = None
    task: str | None = None
    type_left: str | None = None
    type_right: str | None = None
    commands: Path | None = None
    voice: bool = False
    record: Path | None = None
    duration_s: float | None = None
    console: bool = True
    console_port: int = 8080
    viewer: bool = False
    scene: str | None = None
    seed: int = 0
    rate_hz: float = 100.0
    record_fps: float = 15.0
    width: int = 640
    height: int = 480
    rokoko_port: int = 14043
    quest_host: str = "127.0.0.1"
    quest_port: int = 8765
    glove_hz: float = 100.0
    backend: str = "offline"


@dataclass
class Prepared:
    """What :func:`prepare` checked and loaded (all of it fast)."""

    config: LiveConfig
    library: Any
    hand: DeviceSpec
    wrist: DeviceSpec
    calibration: Any | None
    commands: list[TimedCommand]
    scene: str | None
    task_command: str | None
    transcriber: Any = None
    duration_s: float | None = None
    replays: dict[str, list[Any]] = field(default_factory=dict)


# ---------------------------------------------------------------------- checks
def _check_port(host: str, port: int, what: str, option: str) -> None:
    if port == 0:
        return
    if not 0 < port < 65536:
        raise TypeteleError(f"{option} must be a TCP port in 1..65535 (or 0 for a free one), got {port}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((host, port))
        except OSError as exc:
            raise TypeteleError(f"{what} cannot listen on {host}:{port} ({exc.strerror}); pick another port with "
                                f"{option}") from None


def check_display() -> None:
    """Raise unless a desktop display is there for MuJoCo's viewer window."""
    import os

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise TypeteleError("--viewer opens MuJoCo's window and needs a desktop display (DISPLAY and "
                            "WAYLAND_DISPLAY are not set); on a machine without one, use the browser console "
                            "(--console) instead")


def prepare(config: LiveConfig) -> Prepared:
    """Check the whole command line; everything here is fast (about a second, most of it the library).

    Raises:
        TypeteleError: with one line naming the option, the value and what is valid.
    """
    if is_station(config.robot):
        _check_station(config)
    elif config.robot not in ROBOTS:
        raise UnknownNameError("--robot", config.robot, (*ROBOTS, "tcp://HOST:PORT"))
    if config.duration_s is not None and not config.duration_s > 0:
        raise TypeteleError(f"--duration must be > 0 s, got {config.duration_s}")
    if not config.rate_hz > 0 or not config.record_fps >= 1:
        raise TypeteleError(f"the loop rate must be > 0 Hz and --fps >= 1, got {config.rate_hz}, {config.record_fps}")
    if config.width % 2 or config.height % 2 or config.width < 16 or config.height < 16:
        raise TypeteleError(f"camera size must be even and at least 16x16 px, got {config.width}x{config.height}")
    hand = parse_device(config.hand, "--hand", HAND_KINDS)
    wrist = parse_device(config.wrist, "--wrist", WRIST_KINDS)
    replays: dict[str, list[Any]] = {}
    if hand.kind == "replay":
        from typetele.devices.replay import read_stream

        replays["hand"] = read_stream(hand.file)  # type: ignore[arg-type]
    if wrist.kind == "replay":
        from typetele.devices.wrist_input import read_wrist_stream

        replays["wrist"] = read_wrist_stream(wrist.file)  # type: ignore[arg-type]
        if not replays["wrist"]:
            raise TypeteleError(f"--wrist replay: {wrist.file} has no samples")
    calibration = None
    if config.calibration is not None:
        from typetele.mapping.calibration import Calibration

        if not Path(config.calibration).is_file():
            raise TypeteleError(f"--calibration: the file {str(config.calibration)!r} does not exist; make one "
                                "with `typetele calibrate --out FILE`")
        calibration = Calibration.load(config.calibration)
    elif hand.kind != "synthetic":
        raise TypeteleError(f"--hand {hand.kind} needs --calibration FILE (the operator's stretched and contracted "
                            "hands; make one with `typetele calibrate --source rokoko --out FILE`)")
    from typetele.library import TypeLibrary

    library = TypeLibrary.load()
    for option, type_id in (("--type-left", config.type_left), ("--type-right", config.type_right)):
        if type_id is not None and type_id not in library:
            raise UnknownNameError(f"type id for {option}", type_id, library.ids)
    if calibration is not None:
        missing = [s for s, t in (("left", config.type_left), ("right", config.type_right))
                   if t is not None and s not in calibration.sides]
        if missing:
            raise TypeteleError(f"--calibration {config.calibration} has no {' or '.join(missing)} hand, but "
                                f"--type-{missing[0]} was given; calibrate that hand too")
    commands = read_command_file(config.commands) if config.commands is not None else []
    if commands:
        _check_commands(commands, library, str(config.commands))
    scene, task_command = _scene_and_task(config)
    if config.console:
        _check_port("127.0.0.1", config.console_port, "the console", "--console-port")
    if wrist.kind == "quest":
        _check_port(config.quest_host, config.quest_port, "the Quest page", "--quest-port")
    if config.viewer:
        check_display()
    transcriber = None
    if config.voice:
        from typetele.voice.microphone import check_microphone
        from typetele.voice.transcriber import FasterWhisperTranscriber

        check_microphone()
        transcriber = FasterWhisperTranscriber().load()
    if config.record is not None:
        record = Path(config.record)
        if record.exists() and not record.is_dir():
            raise TypeteleError(f"--record {str(record)!r} is a file; give a folder (the dataset goes to "
                                f"FOLDER/{DATASET_NAME})")
    duration = config.duration_s
    if duration is None and replays and len(replays) == 2:
        duration = max(f[-1].timestamp - f[0].timestamp for f in replays.values()) + 0.5  # both inputs replayed
    return Prepared(config=config, library=library, hand=hand, wrist=wrist, calibration=calibration,
                    commands=commands, scene=scene, task_command=task_command, transcriber=transcriber,
                    duration_s=duration, replays=replays)


def is_station(robot: str) -> bool:
    """Whether ``--robot`` names a robot station (``tcp://HOST:PORT``) rather than the local simulation."""
    return robot.startswith("tcp://")


def _check_station(config: LiveConfig) -> None:
    from typetele.station.auth import check_token
    from typetele.station.transport import parse_endpoint

    parse_endpoint(config.robot, what="--robot")
    check_token(config.token)
    if config.record is not None:
        raise TypeteleError("--record: with --robot tcp://..., the robot station records beside the robot; start "
                            "it with `typetele robot-station --record DIR` and say 'start recording'")
    if config.viewer:
        raise TypeteleError("--viewer shows a simulation on this machine; with --robot tcp://... the robot is the "
                            "station's (use the console)")


def _check_commands(commands: list[TimedCommand], library: Any, source: str) -> None:
    """Every line of a command file must be understood now (a typo in a type name fails before the session)."""
    from typetele.teleop.command_file import CommandFileError
    from typetele.teleop.commands import CommandParser
    from typetele.voice.grammar import CommandGrammar

    parser = CommandParser(CommandGrammar(library))
    for command in commands:
        try:
            parser.parse(command.text, source="file")
        except TypeteleError as exc:
            raise CommandFileError(source, command.line, f"{command.text!r} is not a command: {exc}") from None


def _scene_and_task(config: LiveConfig) -> tuple[str | None, str | None]:
    """The scene to load and the command to retrieve the plan from."""
    from typetele.sim.tasks import TASKS

    if config.scene is not None and config.scene != "none" and config.scene not in TASKS:
        raise UnknownNameError("--scene", config.scene, [*TASKS, "none"])
    task = (config.task or "").strip() or None
    by_text = {cls().description.lower(): name for name, cls in TASKS.items()} if task else {}
    named = task if task in TASKS else by_text.get((task or "").lower())
    scene = config.scene or named or DEFAULT_SCENE
    if named is not None and task == named:
        task = TASKS[named]().description  # a task name: retrieve from its description
    return (None if scene == "none" else scene), task


# ---------------------------------------------------------------------- the session
class LiveSession(Session):
    """A :class:`Session` on wall-clock time that maps each hand sample the moment it arrives.

    Adds to the session: :meth:`run_live` (ticks at ``rate_hz`` and, between ticks,
    wakes on the hand device's new samples), "stop" ending the session (besides
    engaging the e-stop), :meth:`request_end` and :meth:`notice` for other threads (the
    console), the count of committed episodes, and timing: ``hand_latency_s`` (a
    sample's age, on the session clock, when its hand command has gone out),
    ``slot_to_command_s`` (from the slot receiving it to its command), ``hand_path_s``
    (mapping and controller alone), ``tick_s`` (each tick's duration) and
    ``tick_start`` (each tick's start).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        history = self.config.latency_history
        self.end_requested = threading.Event()
        self.end_reason = ""
        self.hand_latency_s: deque[float] = deque(maxlen=history)
        self.slot_to_command_s: deque[float] = deque(maxlen=history)
        self.tick_s: deque[float] = deque(maxlen=history)
        self.tick_start: deque[float] = deque(maxlen=history)
        self.frames_mapped = 0
        self.hand_errors = 0
        self.episodes_recorded = 0
        self._hand_tick_at: float | None = None
        self._notices: deque[tuple[str, str]] = deque()
        self._wake = threading.Event()
        self._last_error_report = -np.inf
        self.hand_device.on_sample = self._wake.set
        self.on_tick: Callable[[LiveSession], None] | None = None

    # ------------------------------------------------------------ other threads
    def request_end(self, reason: str) -> None:
        """End the session after the current tick (thread-safe)."""
        if not self.end_requested.is_set():
            self.end_reason = reason
            self.end_requested.set()
            self._wake.set()

    def notice(self, kind: str, message: str) -> None:
        """Log an event from another thread; it enters :attr:`events` on the next tick."""
        self._notices.append((kind, message))

    def engage_estop(self, who: str) -> None:
        """Engage the emergency stop now, from any thread (the arms' control threads stop at their next tick)."""
        self.estop.engage(who)
        self.notice("estop", f"emergency stop ({who}); say or type 'resume' to release")

    # ------------------------------------------------------------ commands and recording
    def handle(self, command: Command) -> None:
        super().handle(command)
        if command.kind == "stop":
            self.request_end(f"{command.source}: {command.text!r}")

    def stop_recording(self, *, keep: bool = True) -> int | None:
        index = super().stop_recording(keep=keep)
        if keep and index is not None:
            self.episodes_recorded += 1
        return index

    # ------------------------------------------------------------ hands
    def _update_hands(self) -> None:
        self.update_hands()

    def update_hands(self) -> bool:
        """Map the newest hand sample if it is new, and tick the hand controllers by the time since their last tick.

        True when a new sample was mapped. A sample the mapping refuses (a
        non-finite glove reading, say) is counted and reported once a second, and
        the hands hold their last targets.
        """
        now = time.perf_counter()
        last = self._hand_tick_at
        dt = self.period if last is None else min(max(now - last, 0.0), 2.0 * self.period)
        self._hand_tick_at = now
        sample = self.hand_device.slot.get()
        fresh = sample is not None and sample.seq != self._hand_seq
        if fresh:
            assert sample is not None
            self._hand_seq = sample.seq
            try:
                self._map_hands(sample.value)
            except TypeteleError as exc:
                fresh = False
                self.hand_errors += 1
                if now - self._last_error_report > 1.0:
                    self._last_error_report = now
                    self.notice("rejected", f"hand sample not mapped ({self.hand_errors} so far): {exc}")
        for controller in self.hands.values():
            controller.tick(dt)
        if fresh:
            assert sample is not None
            done = self.clock()
            self.hand_path_s.append(time.perf_counter() - now)
            self.hand_latency_s.append(done - sample.value.timestamp)
            self.slot_to_command_s.append(done - sample.received)
            self.frames_mapped += 1
        return fresh

    def serve_hand_sample(self) -> None:
        """Map a hand sample that has woken the loop: between ticks, or between two physics steps of an advance."""
        if self._wake.is_set() and not self.end_requested.is_set():
            self._wake.clear()
            self.update_hands()

    # ------------------------------------------------------------ the loop
    def step(self) -> None:
        while self._notices:
            kind, message = self._notices.popleft()
            self._event(kind, message)
        start = time.perf_counter()
        super().step()
        self.tick_start.append(start)
        self.tick_s.append(time.perf_counter() - start)
        if self.on_tick is not None:
            self.on_tick(self)

    def run_live(self, *, duration_s: float | None = None) -> float:
        """Tick at ``rate_hz`` on wall time until ``duration_s`` or :meth:`request_end`; returns the seconds run."""
        if not self.started:
            raise TypeteleError("start() the session before run_live()")
        start = time.perf_counter()
        deadline = start
        while not self.end_requested.is_set():
            if duration_s is not None and time.perf_counter() - start >= duration_s:
                break
            self.step()
            deadline += self.period
            if time.perf_counter() - deadline > self.period:
                deadline = time.perf_counter()  # fell behind: do not burst
            while not self.end_requested.is_set() and (remaining := deadline - time.perf_counter()) > 0:
                if self._wake.wait(remaining):
                    self.serve_hand_sample()
        return time.perf_counter() - start


# ---------------------------------------------------------------------- the run
def _remote_scene(rig: Any, log: Callable[[str], None]) -> Any:
    """The console's 3D robot for a robot station: the local model posed from its stream (``None``: none)."""
    from typetele.teleop.remote_scene import RemoteScene

    try:
        return RemoteScene(rig)
    except TypeteleError as exc:
        log(str(exc))
        return None


@dataclass
class LiveSummary:
    """What a live session did (the JSON line of ``typetele teleop --json``)."""

    frames_mapped: int
    hand_rate_hz: float
    type_changes: list[str]
    episodes_recorded: int
    console_url: str | None
    events: list[str]
    duration_s: float = 0.0
    end_reason: str = ""
    dataset: str | None = None
    hand_latency_ms: dict[str, float] = field(default_factory=dict)
    tick_ms: dict[str, float] = field(default_factory=dict)
    console_updates_hz: float | None = None
    link: dict[str, Any] | None = None  # with a robot station: RemoteRobot.link_stats()

    def as_json(self) -> dict[str, Any]:
        """The fields the command prints, in order."""
        return {"frames_mapped": self.frames_mapped, "hand_rate_hz": round(self.hand_rate_hz, 2),
                "type_changes": self.type_changes, "episodes_recorded": self.episodes_recorded,
                "console_url": self.console_url, "events": self.events, "duration_s": round(self.duration_s, 2),
                "end_reason": self.end_reason, "dataset": self.dataset, "hand_latency_ms": self.hand_latency_ms,
                "tick_ms": self.tick_ms, "console_updates_hz": self.console_updates_hz,
                **({} if self.link is None else {k: self.link.get(k) for k in ("link_latency_p99_ms", "link_drops")})}


def percentiles_ms(values: Any) -> dict[str, float]:
    """p50/p99/max in ms of seconds ``values`` (empty: ``{}``)."""
    a = 1e3 * np.asarray(list(values), dtype=np.float64)
    if a.size == 0:
        return {}
    return {"p50": round(float(np.percentile(a, 50)), 3), "p99": round(float(np.percentile(a, 99)), 3),
            "max": round(float(a.max()), 3)}


def _plan(prep: Prepared, helper: Any, log: Callable[[str], None]) -> tuple[Any, Any]:
    """The plan to start on, and the planner for new tasks (both retrieve in the helper process)."""
    from typetele.retrieval.plan import build_plan

    config, library = prep.config, prep.library
    if prep.task_command:
        log(f"retrieving the plan for {prep.task_command!r} ({config.backend} backend)")
        plan = helper.plan(prep.task_command, library)
    else:
        left = config.type_left or DEFAULT_TYPE
        right = config.type_right or (left if library.get(left).bimanual else DEFAULT_TYPE)
        plan = build_plan("teleoperate", "manual", [("teleoperate", left, right)], library)
    return plan, (lambda text: helper.plan(text, library))


def run_live(prep: Prepared, *, log: Callable[[str], None] = print,
             on_start: Callable[[LiveSession, Any], None] | None = None,
             console_options: dict[str, Any] | None = None) -> LiveSummary:
    """Build everything and run the session (see the module docstring).

    Args:
        prep: from :func:`prepare`.
        log: where progress and events are written (one line each).
        on_start: called with the running session and its console (or ``None``) once everything is up.
        console_options: extra keyword arguments of :class:`~typetele.viewer.console.OperatorConsole`.
    """
    from typetele.sim.tasks import make_task
    from typetele.teleop.helper_process import HelperProcess
    from typetele.teleop.live_devices import StreamingSyntheticHand
    from typetele.teleop.live_sim import LiveSim
    from typetele.teleop.session import type_mappers

    config, library = prep.config, prep.library
    helper = HelperProcess(backend=config.backend)
    helper.start()  # warms up while the robot is built
    clock = time.perf_counter
    need_camera = config.record is not None or config.console
    camera_hz = max(config.record_fps if config.record is not None else 0.0, CONSOLE_CLOUD_HZ if config.console
                    else 0.0)
    resources: list[Callable[[], None]] = [helper.stop]
    session: LiveSession | None = None
    console = viewer = voice = recorder = writer = None
    link: dict[str, Any] = {}
    previous_handler: Any = None
    try:
        if is_station(config.robot):
            robot, live = _connect_station(config, link, log), None
            resources.append(lambda: (link.update(robot.link_stats()), robot.close()))
            rig = robot.rig
        else:
            log(f"building the simulated robot{' in the ' + prep.scene + ' scene' if prep.scene else ''}")
            live = LiveSim(make_task(prep.scene) if prep.scene else None, seed=config.seed, camera=need_camera,
                           width=config.width, height=config.height, camera_hz=max(camera_hz, 1.0))
            resources.append(live.close)
            rig = live.rig
        home = {s: rig.world_T_palm(s) for s in SIDES}
        hand = _hand_input(prep, clock)
        wrist = _wrist_input(prep, home, clock)
        calibration = prep.calibration
        if calibration is None:
            assert isinstance(hand, StreamingSyntheticHand)
            calibration = hand.calibration()
        plan, planner = _plan(prep, helper, log)
        mappers = type_mappers(library, calibration, clock=clock, sides=[s for s in SIDES if s in calibration.sides])
        recorder_factory = None if live is not None else robot.recorder  # a station records beside its robot
        if config.record is not None:
            from typetele.record import EpisodeWriter, Recorder, RecorderConfig

            out = Path(config.record)
            out.mkdir(parents=True, exist_ok=True)
            writer = EpisodeWriter(out / DATASET_NAME, fps=config.record_fps, rgb_shape=(config.height, config.width),
                                   metadata={"task": prep.scene, "plan": plan.as_dict(), "source": "typetele teleop"})
            resources.append(writer.close)

            def recorder_factory(sources: Any) -> Any:
                nonlocal recorder
                settings = RecorderConfig(fps=config.record_fps, depth_stride=LIVE_DEPTH_STRIDE)
                recorder = Recorder(writer, sources, settings, clock=clock)
                return recorder

        session_config = SessionConfig(rate_hz=config.rate_hz, hand_poll_hz=1000.0, wrist_poll_hz=200.0,
                                       camera_poll_hz=2.0 * max(camera_hz, 1.0), record_fps=config.record_fps)
        t0 = clock()
        session = LiveSession(session_config, rig=rig, hand_input=hand, wrist_input=wrist, mappers=mappers,
                              plan=plan, library=library, recorder=recorder_factory, planner=planner, clock=clock,
                              on_event=lambda e: log(_event_line(e, t0)))
        if live is not None:
            live.between_steps = session.serve_hand_sample
        if session.camera_device is not None:  # a render may take a few frame times on a busy CPU
            session.camera_device.timeout_s = max(1.0, 5.0 / max(camera_hz, 1.0))
        for side, type_id in (("left", config.type_left), ("right", config.type_right)):
            if type_id is not None and side in mappers and config.task:
                session.plan_runner.switch(side, type_id, reason=f"--type-{side}")
        if config.console:
            from typetele.viewer.console import OperatorConsole

            scene = live if live is not None else _remote_scene(rig, log)
            console = OperatorConsole(session, scene, library, port=config.console_port, helper=helper,
                                      **(console_options or {}))
            console.start()
            resources.append(console.stop)
            log(f"console: {console.url}")
        if config.viewer:
            from typetele.viewer.mujoco_viewer import PassiveViewer

            viewer = PassiveViewer(live)
            resources.append(viewer.close)
        if prep.transcriber is not None:
            from typetele.voice.grammar import CommandGrammar
            from typetele.voice.microphone import PushToTalk, PushToTalkThread, sounddevice_recorder

            ptt = PushToTalk(prep.transcriber, CommandGrammar(library), sounddevice_recorder())
            voice = PushToTalkThread(ptt, lambda text: _push(session, text, "voice"), say=log)
            resources.append(voice.stop)
        schedule = CommandSchedule(prep.commands)
        origin = [t0]
        session.on_tick = _ticker(schedule, viewer, origin)
        previous_handler = _install_sigint(session)
        resources.append(tune_for_control_threads())  # a short interpreter switch, one BLAS thread
        if live is not None and live.camera is not None:
            _wait_for_first_frame(live.camera)
        t0 = origin[0] = clock()  # session time starts here (command-file times, event times)
        session.start()
        if prep.wrist.kind == "quest":
            log(f"Quest page: {wrist.url} (over USB: `adb reverse tcp:{wrist.port} tcp:{wrist.port}`, then open "
                f"http://localhost:{wrist.port}/ in the headset)")
        if recorder is not None:
            recorder.start()
            resources.append(recorder.stop)
        if voice is not None:
            voice.start()
        if on_start is not None:
            on_start(session, console)
        log("session running: Ctrl-C, 'stop' or the console's End session button ends it")
        duration = session.run_live(duration_s=prep.duration_s)
        if not session.end_reason:
            session.end_reason = "duration reached" if prep.duration_s is not None else "ended"
    finally:
        if previous_handler is not None:
            signal.signal(signal.SIGINT, previous_handler)
        if session is not None:
            try:
                session.stop()  # commits an open episode, stops the arms
            finally:
                for release in reversed(resources):
                    with contextlib.suppress(Exception):
                        release()
        else:
            for release in reversed(resources):
                with contextlib.suppress(Exception):
                    release()
    summary = LiveSummary(
        frames_mapped=session.frames_mapped,
        hand_rate_hz=session.frames_mapped / duration if duration > 0 else 0.0,
        type_changes=[f"{c.side}: {c.old} -> {c.new} ({c.reason})" for c in session.plan_runner.changes],
        episodes_recorded=session.episodes_recorded,
        console_url=console.url if console is not None else None,
        events=[_event_line(e, t0) for e in session.events],
        duration_s=duration, end_reason=session.end_reason,
        dataset=str(Path(config.record) / DATASET_NAME) if config.record is not None else None,
        hand_latency_ms=percentiles_ms(session.hand_latency_s), tick_ms=percentiles_ms(session.tick_s),
        console_updates_hz=round(console.update_rate_hz(), 1) if console is not None else None,
        link=link or None,
    )
    return summary


def _connect_station(config: LiveConfig, link: dict[str, Any], log: Callable[[str], None]) -> Any:
    """The robot station's :class:`~typetele.station.remote_robot.RemoteRobot` (its ``rig`` is the session's)."""
    from typetele.station.remote_robot import connect_robot

    log(f"connecting to the robot station at {config.robot}")
    robot = connect_robot(config.robot, token=config.token)
    log(f"driving the {robot.station} at {robot.url} (its watchdog stops the arms after "
        f"{robot.watchdog_s * 1e3:.0f} ms without this operator)")
    return robot


def _wait_for_first_frame(camera: Any, timeout_s: float = 60.0) -> None:
    """Block until the simulated camera has drawn its first frame (its GL context and meshes take a while)."""
    deadline = time.perf_counter() + timeout_s
    while camera.read() is None:
        if time.perf_counter() > deadline:
            raise TypeteleError(f"the simulated camera drew no frame in {timeout_s:.0f} s")
        time.sleep(0.02)


def _hand_input(prep: Prepared, clock: Callable[[], float]) -> Any:
    from typetele.teleop.live_devices import open_hand

    if prep.hand.kind == "replay":
        from typetele.devices.replay import ReplayInput

        return ReplayInput(prep.replays["hand"], clock=clock)
    return open_hand(prep.hand, clock=clock, rokoko_port=prep.config.rokoko_port, rate_hz=prep.config.glove_hz)


def _wrist_input(prep: Prepared, home: dict[str, Any], clock: Callable[[], float]) -> Any:
    from typetele.teleop.live_devices import open_wrist

    if prep.wrist.kind == "replay":
        from typetele.devices.wrist_input import ReplayWristInput

        return ReplayWristInput(prep.replays["wrist"], clock=clock)
    return open_wrist(prep.wrist, home=home, clock=clock, quest_host=prep.config.quest_host,
                      quest_port=prep.config.quest_port)


def _push(session: LiveSession | None, text: str, source: str) -> None:
    if session is None:
        return
    if session.commands.push_text(text, source=source) is None:
        reason = session.commands.rejected[-1].reason if session.commands.rejected else "not understood"
        session.notice("rejected", f"{source} {text!r}: {reason}")


def _ticker(schedule: CommandSchedule, viewer: Any, origin: list[float]) -> Callable[[LiveSession], None]:
    """Per tick: say the command file's due lines (times after ``origin[0]``); refresh MuJoCo's window at 30 Hz."""
    last_sync = [0.0]

    def on_tick(session: LiveSession) -> None:
        now = time.perf_counter()
        for command in schedule.due(now - origin[0]):
            _push(session, command.text, "file")
        if viewer is not None and now - last_sync[0] >= 1 / 30:
            last_sync[0] = now
            if not viewer.sync():
                session.request_end("MuJoCo's window was closed")

    return on_tick


def _install_sigint(session: LiveSession) -> Any:
    """Ctrl-C ends the session cleanly; a second Ctrl-C interrupts at once. Returns the previous handler."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum: int, frame: Any) -> None:
        if session.end_requested.is_set():
            raise KeyboardInterrupt
        session.request_end("Ctrl-C")

    return signal.signal(signal.SIGINT, handler)


def _event_line(event: SessionEvent, t0: float) -> str:
    return f"{event.time - t0:7.2f} s {event.kind}: {event.message}"
