"""The teleoperation session: hand and wrist inputs -> type-guided mapping -> controllers -> robot.

One :class:`Session` owns the main loop. Each input device is polled by its own
:class:`~typetele.teleop.slots.DeviceThread` into a latest-value slot, and the arms
run on their own control threads (the paper's supplement); a tick of the main loop
only reads slots, drains commands, maps the newest hand sample, posts targets, ticks
the hand controllers, captures a recording frame when one is due and, in simulation,
advances the physics. With ``device_threads=False, arm_thread=False, realtime=False``
the same tick runs everything inline on the rig's simulated clock: deterministic,
and as fast as the simulation goes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.control.arm_controller import ArmControlConfig, ArmController
from typetele.control.hand_controller import HandController
from typetele.control.loop import precise_wait
from typetele.control.safety import EmergencyStop, WorkspaceBox
from typetele.core.drivers import RGBDFrame
from typetele.core.pose import Pose, PoseError
from typetele.devices.hand_input import HandFrame, HandInput, PushingInput, side_index
from typetele.devices.wrist_input import WristFrame, WristInput
from typetele.errors import TypeteleError
from typetele.library import TypeLibrary
from typetele.mapping.base import HandMapper
from typetele.mapping.interpolation import InterpolationMapper
from typetele.retrieval.plan import Plan
from typetele.teleop.commands import Command, CommandParser, CommandQueue, CommandSource
from typetele.teleop.plan_runner import PlanRunner, TypeChange
from typetele.teleop.recording import RecorderLike, pack
from typetele.teleop.rig import Rig
from typetele.teleop.slots import DeviceHealth, DeviceThread
from typetele.teleop.wrist import WristMapping, wrist_pose
from typetele.voice.grammar import CommandGrammar

FloatArray = npt.NDArray[np.float64]
SIDES = ("left", "right")
REJECTION_REPORT_S = 1.0  # s between reports while an arm keeps rejecting targets


@dataclass(frozen=True, kw_only=True)
class SessionConfig:
    """Settings of a session.

    Attributes:
        rate_hz: main-loop rate, Hz (also the hand controllers' tick and, in
            simulation, the physics advanced per tick).
        device_threads: poll each input device on its own thread (else inline, once per tick).
        arm_thread: run each arm controller on its own fixed-rate thread (else ticked
            by the main loop); needs ``realtime``.
        realtime: pace the loop on wall time; ``False`` runs as fast as it can on the
            rig's clock (simulated time).
        hand_poll_hz, wrist_poll_hz, camera_poll_hz: device-thread polling rates, Hz (a hand input that
            pushes, :class:`~typetele.devices.hand_input.PushingInput`, is read as each sample arrives).
        device_timeout_s: a device with nothing new for longer is reported stale, s.
        record_fps: recording rate on the session clock, frames/s (paper: 15).
        arm: the arm controllers' settings (their watchdog stops an arm whose wrist input
            has gone quiet for ``arm.stale_after`` s). Its ``workspace``, when set, bounds
            every arm; else each arm takes the rig's box (:attr:`Rig.workspace`), else the
            simulated table's (:func:`typetele.sim.workspace.table_workspace`).
        max_hand_joint_speed: rate limit of the hand targets, rad/s.
        world_T_input: where the wrist-input frame sits in the world.
        latency_history: how many hand-path timings are kept.
    """

    rate_hz: float = 100.0
    device_threads: bool = True
    arm_thread: bool = True
    realtime: bool = True
    hand_poll_hz: float = 200.0
    wrist_poll_hz: float = 200.0
    camera_poll_hz: float = 30.0
    device_timeout_s: float = 0.25
    record_fps: float = 15.0
    arm: ArmControlConfig = field(default_factory=ArmControlConfig)
    max_hand_joint_speed: float = 6.0
    world_T_input: Pose = field(default_factory=Pose.identity)
    latency_history: int = 100_000

    def __post_init__(self) -> None:
        for name in ("rate_hz", "hand_poll_hz", "wrist_poll_hz", "camera_poll_hz", "device_timeout_s", "record_fps",
                     "max_hand_joint_speed"):
            if not getattr(self, name) > 0:
                raise TypeteleError(f"SessionConfig.{name} must be > 0, got {getattr(self, name)!r}")
        if self.arm_thread and not self.realtime:
            raise TypeteleError(
                "SessionConfig: arm_thread=True needs realtime=True (the arm thread keeps wall time); "
                "on simulated time use arm_thread=False and the main loop ticks the arms"
            )

    @classmethod
    def simulated(cls, **overrides: Any) -> SessionConfig:
        """Everything inline on simulated time: deterministic, as fast as the simulation runs."""
        return cls(**{"device_threads": False, "arm_thread": False, "realtime": False, **overrides})


@dataclass(frozen=True)
class SessionEvent:
    """Something the operator should know: ``kind`` at ``time`` (s, session clock), in words."""

    time: float
    kind: str
    message: str


class Session:
    """Wires inputs, plan, mappers, controllers, robot and recorder; see the module docstring.

    Args:
        config: settings.
        rig: the arms, hands and camera (simulated or real).
        hand_input: fingertips of both hands (glove, synthetic, replay).
        wrist_input: wrist poses of both hands (VR controllers, scripted, replay);
            anything with ``start()``, ``stop()`` and a non-blocking ``latest()``.
        mappers: side -> the mapper of that hand (see :func:`type_mappers`).
        plan: the retrieved plan the operator follows.
        library: the type library (type ids, names).
        command_sources: producers of command text polled every tick (the scripted
            operator, a transcriber); more can push to :attr:`commands` from any thread.
        recorder: a :mod:`typetele.record` recorder, or a function that builds one from
            the session's :meth:`frame_sources` (``None``: recording is refused).
        planner: turns a new-task command into a plan; runs on its own thread.
        clock: the session clock, s (default: the rig's simulated clock when not
            ``realtime``, else ``time.perf_counter``).
        on_event: called with every :class:`SessionEvent` (on the main-loop thread).
        grammar: the command grammar (default: one built on ``library``).
    """

    def __init__(
        self,
        config: SessionConfig,
        *,
        rig: Rig,
        hand_input: HandInput,
        wrist_input: WristInput,
        mappers: Mapping[str, HandMapper],
        plan: Plan,
        library: TypeLibrary,
        command_sources: Iterable[CommandSource] = (),
        recorder: RecorderLike | Callable[[Any], RecorderLike] | None = None,
        planner: Callable[[str], Plan] | None = None,
        clock: Callable[[], float] | None = None,
        on_event: Callable[[SessionEvent], None] | None = None,
        grammar: CommandGrammar | None = None,
    ) -> None:
        if clock is None:
            clock = time.perf_counter if config.realtime or rig.clock is None else rig.clock
        self.config = config
        self.rig = rig
        self.clock = clock
        self.period = 1.0 / config.rate_hz
        self.library = library
        self.hand_input = hand_input
        self.wrist_input = wrist_input
        self.planner = planner
        self.on_event = on_event
        self.events: list[SessionEvent] = []
        if grammar is None:
            from typetele.voice.grammar import CommandGrammar

            grammar = CommandGrammar(library)
        self.commands = CommandQueue(CommandParser(grammar))
        self.command_sources = list(command_sources)
        self.estop = EmergencyStop()
        self.mappers = dict(mappers)
        self._needs_type = {s: isinstance(m, InterpolationMapper) for s, m in self.mappers.items()}
        self.plan_runner = PlanRunner(plan, self.mappers, library)
        self.wrist_mapping = WristMapping(rig.world_T_base, config.world_T_input)
        self.arms = {s: ArmController(rig.arms[s], self._arm_config(s), clock=clock, estop=self.estop, name=f"{s} arm")
                     for s in rig.arms}
        self.arm_faults: dict[str, str] = {}
        # side -> (rejected, accepted) at the last check, and when the rejections now going on were last reported
        self._rejections: dict[str, tuple[int, int, float | None]] = {}
        self._guarded: dict[str, int] = {s: 0 for s in self.arms}
        self.hands = {
            s: HandController(rig.hands[s], rig.hand_limits[s], max_joint_speed=config.max_hand_joint_speed,
                              estop=self.estop)
            for s in rig.hands
        }
        timeout = config.device_timeout_s
        self.hand_device: DeviceThread[HandFrame] = DeviceThread(
            "hand", hand_input.latest, rate_hz=config.hand_poll_hz, timeout_s=timeout, clock=clock,
            wait=hand_input.wait_new if isinstance(hand_input, PushingInput) else None)
        self.wrist_device: DeviceThread[WristFrame] = DeviceThread(
            "wrist", wrist_input.latest, rate_hz=config.wrist_poll_hz, timeout_s=timeout, clock=clock)
        self.devices: list[DeviceThread[Any]] = [self.hand_device, self.wrist_device]
        self.camera_device: DeviceThread[RGBDFrame] | None = None
        if rig.camera is not None and not rig.camera_inline:
            self.camera_device = DeviceThread("camera", rig.camera.read, rate_hz=config.camera_poll_hz,
                                              timeout_s=max(timeout, 3.0 / config.camera_poll_hz),
                                              key=lambda f: f.stamp, clock=clock)
            self.devices.append(self.camera_device)
        self._health: dict[str, str] = {}
        self._hand_seq = 0
        self._wrist_seq = 0
        self._hand_action: dict[str, FloatArray] = {}
        self._arm_action: dict[str, Pose] = {}
        self.hand_path_s: deque[float] = deque(maxlen=config.latency_history)
        self.recording = False
        self._episode_start = 0.0
        self.last_episode: dict[str, float] = {}
        self.recorder: RecorderLike | None = None
        if recorder is not None:
            _check_recordable(rig.hand_limits)
            self.recorder = recorder if hasattr(recorder, "start_episode") else recorder(self.frame_sources())
        self._planning: threading.Thread | None = None
        self._planned: Plan | BaseException | None = None
        self.started = False
        self.ticks = 0

    def _arm_config(self, side: str) -> ArmControlConfig:
        """The controller settings of ``side``'s arm, with its workspace box (see :class:`SessionConfig`)."""
        if self.config.arm.workspace is not None:
            return self.config.arm
        box: WorkspaceBox | None = (self.rig.workspace or {}).get(side)
        if box is None:
            from typetele.sim.workspace import table_workspace

            box = table_workspace(side)  # type: ignore[arg-type]
            self._event("workspace", f"{side} arm: the rig configures no workspace box; using the simulated "
                        f"table's, {box.lower.round(3).tolist()} .. {box.upper.round(3).tolist()} m (base frame)")
        return dataclasses.replace(self.config.arm, workspace=box)

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start the inputs, the device threads and (``arm_thread``) the arm control threads."""
        if self.started:
            raise TypeteleError("session already started")
        self.hand_input.start()
        self.wrist_input.start()
        if self.config.device_threads:
            for device in self.devices:
                device.start()
        if self.config.arm_thread:
            for arm in self.arms.values():
                arm.start()
        self.started = True
        self._event("start", f"session started; plan {self.plan_runner.plan.command!r}, step 1 of "
                    f"{len(self.plan_runner.plan.steps)}, types {self.types()}")

    def stop(self, *, keep_recording: bool = True) -> None:
        """End recording (committing the episode when ``keep_recording``), stop the arms with zero twist,
        the device threads and the inputs."""
        if not self.started:
            return
        if self.recording:
            self.stop_recording(keep=keep_recording)
        errors = []
        for side, arm in self.arms.items():
            try:
                if self.config.arm_thread:
                    arm.stop()
                else:
                    arm.driver.send_twist(np.zeros(3), np.zeros(3))
            except Exception as exc:  # every arm gets its stop, whatever one of them raises
                errors.append(f"{side} arm: {exc}")
        for device in self.devices:
            if self.config.device_threads and not device.stop():
                self._event("device", f"{device.name} did not stop (stuck in a read); left as a daemon thread")
        for source in (self.hand_input, self.wrist_input):
            source.stop()
        self.started = False
        self._event("stop", "session stopped")
        if errors:
            raise TypeteleError("; ".join(errors))

    def __enter__(self) -> Session:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ the loop
    def run(self, *, duration_s: float | None = None, until: Callable[[Session], bool] | None = None,
            max_ticks: int | None = None) -> int:
        """Tick until ``duration_s`` (session clock) has passed, ``until(self)`` holds or ``max_ticks``; ticks run."""
        if not self.started:
            raise TypeteleError("start() the session before run()")
        start, ticks = self.clock(), 0
        deadline = time.perf_counter()
        while True:
            if duration_s is not None and self.clock() - start >= duration_s - 1e-9:
                break
            if max_ticks is not None and ticks >= max_ticks:
                break
            if until is not None and until(self):
                break
            self.step()
            ticks += 1
            if self.config.realtime:
                deadline += self.period
                if time.perf_counter() - deadline > self.period:
                    deadline = time.perf_counter()  # fell behind: do not burst
                precise_wait(deadline)
        return ticks

    def step(self) -> None:
        """One main-loop tick (see the module docstring)."""
        now = self.clock()
        if not self.config.device_threads:
            for device in self.devices:
                device.poll()
        for source in self.command_sources:
            for text in source.poll_commands():
                self.commands.push_text(text, source="operator")
        for command in self.commands.drain():
            self.handle(command)
        self._take_plan()
        self._update_wrists()
        if not self.config.arm_thread:
            for arm in self.arms.values():
                if arm.fault is None:
                    with contextlib.suppress(Exception):  # the controller has halted its arm; reported below
                        arm.tick(now)
        self._update_hands()
        if self.recording and self._poll_recorder is not None:
            self._poll_recorder(now)  # a simulated-time recorder captures on this thread when a frame is due
        self._check_health(now)
        self._check_arms(now)
        if self.rig.advance is not None:
            self.rig.advance(self.period)
        self.ticks += 1

    # ------------------------------------------------------------------ hands and wrists
    def _update_hands(self) -> None:
        sample = self.hand_device.slot.get()
        fresh = sample is not None and sample.seq != self._hand_seq
        t0 = time.perf_counter()
        if fresh:
            assert sample is not None
            self._hand_seq = sample.seq
            self._map_hands(sample.value)
        for controller in self.hands.values():
            controller.tick(self.period)
        if fresh:
            self.hand_path_s.append(time.perf_counter() - t0)

    def _map_hands(self, frame: HandFrame) -> None:
        for side, mapper in self.mappers.items():
            if not frame.valid[side_index(side)]:
                continue  # the hand holds its last target
            if self._needs_type[side] and self.plan_runner.type_for(side) is None:
                continue  # no type for this hand yet (an idle hand in the first steps)
            q = mapper.map(frame).hand(side)  # type: ignore[arg-type]
            self.hands[side].set_target(q)
            self._hand_action[side] = q

    def _update_wrists(self) -> None:
        sample = self.wrist_device.slot.get()
        if sample is None or sample.seq == self._wrist_seq:
            return
        self._wrist_seq = sample.seq
        for side, arm in self.arms.items():
            pose = wrist_pose(sample.value, side)  # type: ignore[arg-type]
            if pose is None:
                continue  # untracked: the watchdog stops this arm if it stays so
            try:
                target = self.wrist_mapping.target(side, pose)  # type: ignore[arg-type]
                action = self.config.world_T_input.compose(pose)
            except PoseError as exc:  # e.g. finite input whose transform overflows
                arm.reject_target(str(exc))
                continue
            if arm.set_target(target, stamp=sample.received):
                self._arm_action[side] = action

    # ------------------------------------------------------------------ commands
    def handle(self, command: Command) -> None:
        """Carry out one command now (the main loop calls this for every queued command)."""
        try:
            if command.kind == "next":
                self._changes(self.plan_runner.next(), command)
            elif command.kind == "previous":
                self._changes(self.plan_runner.previous(), command)
            elif command.kind == "switch":
                assert command.side is not None and command.type_id is not None
                self._changes(self.plan_runner.switch(command.side, command.type_id, reason=command.text), command)
            elif command.kind == "stop":
                self.estop.engage(f"{command.source}: {command.text!r}")
                self._event("estop", f"emergency stop ({command.source}: {command.text!r}); say 'resume' to release")
            elif command.kind == "resume":
                if self.arm_faults:
                    raise TypeteleError("cannot resume: " + "; ".join(self.arm_faults.values())
                                        + " (stop and restart the session)")
                self.estop.release()
                self._event("resume", "emergency stop released")
            elif command.kind == "record_start":
                self.start_recording()
            elif command.kind == "record_stop":
                self.stop_recording()
            elif command.kind == "record_toggle":
                self.stop_recording() if self.recording else self.start_recording()
            elif command.kind == "record_discard":
                self.stop_recording(keep=False)
            elif command.kind == "task":
                self._plan_task(command.text)
        except TypeteleError as exc:
            self._event("rejected", f"{command.text!r}: {exc}")

    def _changes(self, changes: list[TypeChange], command: Command) -> None:
        step = self.plan_runner.index
        what = ", ".join(f"{c.side} {c.old} -> {c.new}" for c in changes) or "no type change"
        self._event(command.kind, f"{command.text!r}: step {step + 1}/{len(self.plan_runner.plan.steps)}; {what}")

    def _plan_task(self, text: str) -> None:
        if self.planner is None:
            raise TypeteleError("this session has no planner for new tasks")
        if self._planning is not None and self._planning.is_alive():
            raise TypeteleError("still planning the previous task")
        planner = self.planner

        def work() -> None:
            try:
                self._planned = planner(text)
            except BaseException as exc:  # reported on the main loop
                self._planned = exc

        self._planning = threading.Thread(target=work, name="planner", daemon=True)
        self._planning.start()
        self._event("task", f"planning {text!r} (the loop goes on meanwhile)")

    def _take_plan(self) -> None:
        result, self._planned = self._planned, None
        if isinstance(result, Plan):
            changes = self.plan_runner.set_plan(result)
            self._event("plan", f"new plan {result.command!r} with {len(result.steps)} steps; "
                        + (", ".join(f"{c.side} -> {c.new}" for c in changes) or "no type change"))
        elif result is not None:
            self._event("rejected", f"planning failed: {result}")

    # ------------------------------------------------------------------ recording
    @property
    def _poll_recorder(self) -> Callable[[float], bool] | None:
        return getattr(self.recorder, "poll", None)

    def frame_sources(self) -> Any:
        """:class:`typetele.record.FrameSources` reading this session: camera, state, action, types."""
        from typetele.record.recorder import FrameSources

        return FrameSources(camera=self._camera_frame, state=self.state, action=self.action,
                            types=lambda: (self.plan_runner.type_for("left"), self.plan_runner.type_for("right")))

    def _camera_frame(self) -> RGBDFrame:
        if self.rig.camera is None:
            raise TypeteleError("this rig has no camera to record")
        if self.camera_device is None:
            return self.rig.camera.read()
        sample = self.camera_device.slot.get()
        if sample is None:
            raise TypeteleError("no camera frame yet")
        return sample.value

    def state(self) -> npt.NDArray[np.float32]:
        """(44,) float32 measured wrist poses (world) and hand joints, :mod:`typetele.record.frame` layout."""
        palms = {s: self.rig.world_T_palm(s) for s in SIDES}
        joints = {s: self.rig.hands[s].read_joints() for s in SIDES}
        return pack(palms["left"], palms["right"], joints["left"], joints["right"])

    def action(self) -> npt.NDArray[np.float32]:
        """(44,) float32 commanded wrist targets (world) and hand joint targets; measured where none was sent."""
        arm = {s: self._arm_action.get(s) or self.rig.world_T_palm(s) for s in SIDES}
        hand = {s: self._hand_action.get(s, self.rig.hands[s].read_joints()) for s in SIDES}
        return pack(arm["left"], arm["right"], hand["left"], hand["right"])

    def start_recording(self) -> None:
        """Open an episode at the recorder; it captures at its own rate from now on."""
        if self.recorder is None:
            raise TypeteleError("no recorder in this session: build it with recorder=...")
        if self.recording:
            return
        self.recorder.start_episode()
        self.recording = True
        self._episode_start = self.clock()
        self._event("record", "recording started")

    def stop_recording(self, *, keep: bool = True) -> int | None:
        """Close the episode: commit it (``keep``) or discard it; the committed episode's index or ``None``."""
        if not self.recording:
            return None
        assert self.recorder is not None
        self.recording = False
        frames = self.recorder.status().episode_frames
        self.last_episode = {"frames": frames, "duration_s": self.clock() - self._episode_start}
        if keep:
            index = self.recorder.end_episode()
            self._event("record", f"recording stopped: episode {index} with {frames} frames")
            return index
        self.recorder.discard_episode()
        self._event("record", f"recording discarded ({frames} frames)")
        return None

    def recorded_fps(self) -> float:
        """Frames per second of the last closed episode on the session clock."""
        info = self.last_episode
        if not info or info["frames"] < 2 or info["duration_s"] <= 0:
            return float("nan")
        return info["frames"] / info["duration_s"]

    # ------------------------------------------------------------------ health and status
    def health(self) -> list[DeviceHealth]:
        """The input devices' health, then each arm controller's (``"<side> arm"``: ``ok``, or ``dead``
        with the reason once its control failed or its thread ended or stalled)."""
        now = self.clock()
        return [device.health(now) for device in self.devices] + [self._arm_health(s, now) for s in self.arms]

    def _arm_health(self, side: str, now: float) -> DeviceHealth:
        arm = self.arms[side]
        fault = self.arm_faults.get(side) or arm.fault
        age = None if arm.last_tick_at is None else now - arm.last_tick_at
        ticks = arm.loop.ticks if self.config.arm_thread else self.ticks
        return DeviceHealth(f"{side} arm", "dead" if fault else "ok", ticks, age, fault)

    def _check_health(self, now: float) -> None:
        for device in self.devices:
            health = device.health(now)
            if self._health.get(device.name) != health.state:
                previous = self._health.get(device.name)
                self._health[device.name] = health.state
                if previous is None and health.state == "waiting":
                    continue
                detail = f" ({health.error})" if health.error else ""
                kind = "device" if health.state in ("ok", "waiting") else "device_lost"
                self._event(kind, f"{device.name}: {previous or 'waiting'} -> {health.state}{detail}")

    def _check_arms(self, now: float) -> None:
        """Halt and report an arm whose controller failed or whose control thread ended or stalled (every
        arm stops: the e-stop is shared); report rejected targets and non-finite twists."""
        for side, arm in self.arms.items():
            if side not in self.arm_faults:
                reason = arm.check(now)
                if reason is not None:
                    arm.halt(reason)  # a stalled thread cannot stop its arm: this thread does
                    self.arm_faults[side] = arm.fault or reason
                    self._event("arm_fault", f"{side} arm halted: {self.arm_faults[side]}; emergency stop engaged, "
                                "all arms stopped (restart the session)")
            self._report_rejections(side, arm, now)
            if arm.nonfinite_twists != self._guarded[side]:
                self._guarded[side] = arm.nonfinite_twists
                self._event("arm_guard", f"{side} arm: a non-finite twist was replaced by zero "
                            f"({arm.nonfinite_twists} so far)")

    def _report_rejections(self, side: str, arm: ArmController, now: float) -> None:
        """One event when an arm starts rejecting targets, one a second while it goes on, one when it recovers."""
        rejected, accepted = arm.rejected_targets, arm.accepted_targets
        before_rejected, before_accepted, reported_at = self._rejections.get(side, (0, 0, None))
        if rejected > before_rejected:
            if reported_at is None:
                reported_at = now
                self._event("arm_input", f"{side} arm: rejected a target ({arm.last_rejection}); holding the last "
                            "valid one")
            elif now - reported_at >= REJECTION_REPORT_S:
                reported_at = now
                self._event("arm_input", f"{side} arm: {rejected} targets rejected so far ({arm.last_rejection})")
        elif reported_at is not None and accepted > before_accepted:
            reported_at = None
            self._event("arm_input", f"{side} arm: valid targets again, following ({rejected} rejected in all)")
        self._rejections[side] = (rejected, accepted, reported_at)

    def types(self) -> dict[str, str | None]:
        """Side -> the type id each hand's mapper uses now."""
        return {s: self.plan_runner.type_for(s) for s in self.mappers}

    def status(self) -> dict[str, Any]:
        """A JSON-able snapshot: step, types, stop, recording, devices, ticks."""
        return {
            "step": self.plan_runner.index,
            "steps": len(self.plan_runner.plan.steps),
            "types": self.types(),
            "estop": self.estop.engaged,
            "recording": self.recording,
            "devices": {h.name: h.state for h in self.health()},
            "arm_faults": dict(self.arm_faults),
            "rejected_targets": {s: arm.rejected_targets for s, arm in self.arms.items()},
            "ticks": self.ticks,
        }

    def _event(self, kind: str, message: str) -> None:
        event = SessionEvent(self.clock(), kind, message)
        self.events.append(event)
        if self.on_event is not None:
            self.on_event(event)


def type_mappers(library: TypeLibrary, calibration: Any, *, clock: Callable[[], float], blend_s: float = 0.5,
                 sides: Iterable[str] = SIDES, hand: str = "leap", **options: Any) -> dict[str, InterpolationMapper]:
    """One :class:`InterpolationMapper` per hand (each hand switches type on its own), on the session clock.

    ``hand`` is the robot hand family (``leap``, ``allegro``...): side ``s`` maps onto ``<hand>_<s>``.
    """
    return {s: InterpolationMapper(library, calibration, hands={s: f"{hand}_{s}"}, blend_s=blend_s, clock=clock,
                                   **options) for s in sides}


def _check_recordable(hand_limits: Any) -> None:
    """Refuse a recorder for hands whose joints do not fit the (44,) recording layout (16 a hand)."""
    from typetele.record.frame import N_HAND_JOINTS, fits_recording

    for side in SIDES:
        joints = len(hand_limits[side])
        if not fits_recording(joints):
            raise TypeteleError(f"the {side} hand has {joints} joints, but a recording holds {N_HAND_JOINTS} a hand "
                                f"(typetele.record.frame); record with 16-joint hands (LEAP or Allegro) or run this "
                                f"session without a recorder")

