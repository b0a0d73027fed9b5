"""The robot station: the side of the link beside the robot.

:class:`RobotStation` drives a :class:`~typetele.teleop.rig.Rig` (simulated, or real
drivers from a rig file) for one operator at a time, over ZeroMQ (observers, who say
hello as such, may read the streams meanwhile):

- a ROUTER socket takes commands (hello, heartbeat, twist, hand, halt, stop,
  resume, stats, record, annotate, bye) and acknowledges each one at once, echoing the
  sender's time so the operator measures the round trip;
- a PUB socket (the ROUTER's port + 1) streams the robot's state at ``state_hz`` and
  camera frames at ``camera_hz``; subscribers keep only the newest (CONFLATE);
- each arm's twist passes a :class:`~typetele.station.guard.TwistGuard`; a twist the
  operator computed from robot state older than ``watchdog_s`` (it names the state
  message it last saw) stops the arm instead, so a stream that stops reaching the
  operator cannot leave it steering blind;
- a watchdog thread stops every arm (zero twist, and ``stop()`` where the driver has
  one, e.g. Kortex ``Base.Stop()``) when the operator has been silent for
  ``watchdog_s``, and one arm when its twists stopped coming; the hands hold;
- with ``record_dir``, a :class:`~typetele.station.recording.StationRecorder` records
  the station's camera and state with the operator's actions and types; an episode
  open when the operator goes away is committed.

Threads: *link* (both sockets; never blocks on a peer or on a file), *watchdog*,
*state* (samples the drivers), *camera* and *jobs* (episode commands and commits,
which write the dataset). Driver calls are serialised by one lock.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import logging
import os
import queue
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from typetele.control.safety import WorkspaceBox
from typetele.devices.robot import RGBDFrame
from typetele.errors import TypeteleError
from typetele.robots.fingers import SIDES
from typetele.station.auth import TokenAuthenticator, check_bind, check_token, server_sockets
from typetele.station.errors import EndpointError, MalformedFrame
from typetele.station.guard import GuardConfig, TwistGuard
from typetele.station.recording import StationRecorder
from typetele.station.transport import (
    COMMAND,
    COMMAND_LIMITS,
    VERSION,
    DropCounter,
    Endpoint,
    Message,
    decode,
    encode,
)
from typetele.teleop.rig import Rig

log = logging.getLogger(__name__)
STATE_RING = 4096  # state messages remembered for the age of the state a twist was computed from


@dataclass(frozen=True, kw_only=True)
class StationConfig:
    """Settings of a robot station.

    Attributes:
        watchdog_s: the operator silent this long (no command, no heartbeat) stops every arm;
            an arm without a twist this long is stopped alone, s.
        state_hz: robot state messages per second.
        camera_hz: camera frames per second (at most the camera's own rate).
        watch_hz: how often the watchdog looks, Hz.
        guard: each arm's twist bounds.
        workspace: side -> the palm's box in that arm's base frame (m), enforced on twists
            (default: the rig's own boxes, :attr:`~typetele.teleop.rig.Rig.workspace`).
        name: what the station calls itself in its welcome.
        record_fps: recording rate beside the robot (with ``record_dir``), frames/s.
    """

    watchdog_s: float = 0.2
    state_hz: float = 100.0
    camera_hz: float = 15.0
    watch_hz: float = 200.0
    guard: GuardConfig = field(default_factory=GuardConfig)
    workspace: dict[str, WorkspaceBox] = field(default_factory=dict)
    name: str = "typetele robot station"
    record_fps: float = 15.0

    def __post_init__(self) -> None:
        for name in ("watchdog_s", "state_hz", "camera_hz", "watch_hz", "record_fps"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise TypeteleError(f"StationConfig.{name} must be a finite number > 0, got {value!r}")


@dataclass
class _Driver:
    """The operator who holds the link."""

    identity: bytes
    client: str
    last_seq: int
    last_heard: float
    lost: bool = False


class RobotStation:
    """Serves ``rig`` on ``endpoint`` (see the module docstring).

    Args:
        rig: the devices (their methods must be safe to call from the station's threads).
        endpoint: where the ROUTER binds (port 0: a free one); the PUB takes the next port.
        token: the shared secret clients must present; required off loopback.
        config: settings.
        record_dir: record here (``dataset.zarr``) when the operator says so; ``None``: no recording.
        clock: monotonic seconds (also the time in every header).
    """

    def __init__(self, rig: Rig, endpoint: Endpoint, *, token: str | None = None,
                 config: StationConfig | None = None, record_dir: Path | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.token = check_token(token)
        check_bind(endpoint, self.token)
        self.rig = rig
        self.endpoint = endpoint
        self.config = config or StationConfig()
        self.clock = clock
        self.sides = tuple(s for s in SIDES if s in rig.arms)
        self.hand_sides = tuple(s for s in SIDES if s in rig.hands)
        self.workspace = dict(self.config.workspace or rig.workspace or {})
        self.guards = {s: TwistGuard(self.config.guard, self.workspace.get(s)) for s in self.sides}
        self.drops = DropCounter()
        self.refused: Counter[str] = Counter()
        self.commands: Counter[str] = Counter()
        self.driver_errors: deque[str] = deque(maxlen=16)
        self.link_losses: deque[dict[str, float]] = deque(maxlen=64)
        self.arm_timeouts = 0
        self.stale_twists = 0
        self._sent_seq = np.full(STATE_RING, -1, dtype=np.int64)  # seq % STATE_RING -> (seq, time) of state sent
        self._sent_t = np.zeros(STATE_RING)
        self.seq_gaps = 0
        self.published = Counter[str]()
        self.router_port = 0
        self.stream_port = 0
        self._driver: _Driver | None = None
        self._estop_reason: str | None = None
        self._fault: str | None = None
        self._drive_lock = threading.RLock()
        self._state_lock = threading.Lock()
        self._positions: dict[str, np.ndarray] = {}
        self._outbox: dict[str, bytes] = {}
        self._outbox_lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._link_thread: threading.Thread | None = None
        self._auth: TokenAuthenticator | None = None
        self._context: Any = None
        self._router: Any = None
        self._pub: Any = None
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self.record_dir = record_dir
        self.recorder: StationRecorder | None = None
        self._frame: RGBDFrame | None = None
        self._record_state: np.ndarray | None = None
        self._reply_seq = itertools.count(1)
        self._replies: deque[tuple[bytes, bytes]] = deque()  # answers from other threads, sent by the link thread
        self._jobs: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self._seq = Counter[str]()
        self.started = False

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str:
        """The ROUTER's address, with the port it got."""
        return self.endpoint.url(self.router_port)

    def start(self) -> RobotStation:
        """Bind both sockets and start the threads."""
        import zmq

        if self.started:
            raise TypeteleError("the robot station is already running")
        if self.record_dir is not None:
            self.recorder = self._open_recorder(self.record_dir)
        self._context = zmq.Context()
        try:
            if self.token is not None:
                self._auth = TokenAuthenticator(self._context, self.token).start()
            self._router = self._context.socket(zmq.ROUTER)
            self._pub = self._context.socket(zmq.PUB)
            for sock in (self._router, self._pub):
                sock.linger = 0
                sock.ipv6 = self.endpoint.ipv6
            self._router.maxmsgsize = COMMAND_LIMITS.max_frame_bytes + 1024
            self._router.router_handover = True  # an operator whose connection dropped comes back as itself
            self._router.rcvhwm = 10000
            self._pub.sndhwm = 16
            server_sockets([self._router, self._pub], self.token)
            self.router_port = self._bind(self._router, self.endpoint.port)
            self.stream_port = self._bind(self._pub, self.router_port + 1 if self.endpoint.port else 0)
        except BaseException:
            self._close_sockets()
            self._close_recorder("the robot station did not start")
            raise
        self._stop.clear()
        for name, target in (("station-link", self._link_loop), ("station-watchdog", self._watch_loop),
                             ("station-state", self._state_loop), ("station-camera", self._camera_loop),
                             ("station-jobs", self._job_loop)):
            if name == "station-camera" and self.rig.camera is None:
                continue
            thread = threading.Thread(target=target, name=name, daemon=True)
            if name == "station-link":
                self._link_thread = thread
            thread.start()
            self._threads.append(thread)
        self.started = True
        return self

    def _open_recorder(self, folder: Path) -> StationRecorder:
        if self.rig.camera is None:
            raise TypeteleError("recording beside the robot needs its camera (the station has none)")
        if set(self.sides) != set(SIDES) or set(self.hand_sides) != set(SIDES):
            raise TypeteleError("recording needs both arms and both hands")
        k = self.rig.camera.intrinsics
        return StationRecorder(folder, camera=lambda: self._frame, state=self._measured_state,
                               rgb_shape=(k.height, k.width), fps=self.config.record_fps,
                               metadata={"station": self.config.name})

    def _measured_state(self) -> np.ndarray:
        state = self._record_state
        if state is None:
            raise TypeteleError("no robot state yet")
        return state

    def _bind(self, sock: Any, port: int) -> int:
        import zmq

        url = self.endpoint.url(port if port else "*")  # type: ignore[arg-type]
        try:
            sock.bind(url)
        except zmq.ZMQError as exc:
            raise EndpointError(f"cannot listen on {self.endpoint.url(port)}: {exc}") from exc
        return int(sock.getsockopt(zmq.LAST_ENDPOINT).decode().rsplit(":", 1)[1])

    def stop(self, timeout: float = 2.0) -> None:
        """Stop every arm, end the threads and close the sockets (the rig stays up: its owner closes it)."""
        if not self.started:
            return
        self._stop_arms("the robot station is shutting down")
        self._stop.set()
        self._wake()
        for thread in self._threads:
            thread.join(timeout)
            if thread.is_alive():
                log.error("%s did not end within %.1f s", thread.name, timeout)
        self._threads.clear()
        self._close_sockets()
        self._close_recorder("the robot station is shutting down")
        self.started = False

    def _close_recorder(self, why: str) -> None:
        if self.recorder is not None:
            index = self.recorder.close()
            if index is not None:
                log.info("%s: episode %d committed", why, index)
            self.recorder = None

    def _close_sockets(self) -> None:
        for sock in (self._router, self._pub):
            if sock is not None:
                with contextlib.suppress(Exception):
                    sock.close(0)
        self._router = self._pub = None
        if self._auth is not None:
            self._auth.stop()
            self._auth = None
        if self._context is not None:
            self._context.term()
            self._context = None

    def close(self) -> None:
        self.stop()
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)

    def __enter__(self) -> RobotStation:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ link thread
    def _wake(self) -> None:
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self._wake_w, b"\0")

    def _post(self, topic: str, frame: bytes) -> None:
        """Hand a stream frame to the link thread (only the newest per topic is kept)."""
        with self._outbox_lock:
            self._outbox[topic] = frame
        self._wake()

    def _link_loop(self) -> None:
        import zmq

        poller = zmq.Poller()
        poller.register(self._router, zmq.POLLIN)
        poller.register(self._wake_r, zmq.POLLIN)
        try:
            while not self._stop.is_set():
                events = dict(poller.poll(100))
                if self._wake_r in events:
                    with contextlib.suppress(BlockingIOError):
                        os.read(self._wake_r, 4096)
                if self._router in events:
                    for _ in range(256):  # then let the streams through
                        try:
                            parts = self._router.recv_multipart(zmq.NOBLOCK)
                        except zmq.Again:
                            break
                        try:
                            self._receive(parts, self.clock())
                        except Exception as exc:  # a bug on one message must not end the link
                            self.driver_errors.append(f"link: {type(exc).__name__}: {exc}")
                            log.exception("the robot station failed on a command")
                while self._replies:
                    self._send_reply(*self._replies.popleft())
                with self._outbox_lock:
                    outbox, self._outbox = self._outbox, {}
                for topic, frame in outbox.items():
                    try:
                        self._pub.send(frame, zmq.NOBLOCK, copy=False)
                        self.published[topic] += 1
                    except zmq.Again:
                        self.published[f"{topic}_dropped"] += 1
        except zmq.ZMQError as exc:
            if not self._stop.is_set():
                log.error("the robot station's link failed: %s", exc)
                self._fault = f"the link thread failed: {exc}"
                self._stop_arms(self._fault)

    def _receive(self, parts: list[bytes], rx: float) -> None:
        """One ROUTER message: ``[identity, frame]``; anything else is counted and dropped."""
        if len(parts) != 2:
            self.drops.count("parts", f"{len(parts)} parts, a command is [identity, frame]")
            return
        identity, frame = parts
        try:
            message = decode(frame, COMMAND_LIMITS, topics=(COMMAND,))
        except MalformedFrame as exc:
            self.drops.count(exc.reason, exc.detail)
            return
        except Exception as exc:  # never let a frame end the link thread
            self.drops.count("header", f"{type(exc).__name__}: {exc}")
            return
        self.commands[message.kind] += 1
        if message.kind == "hello":
            self._hello(identity, message, rx)
            return
        if message.kind == "stats":  # anyone authenticated may ask (observers too); it changes nothing
            self._reply(identity, "report", {"ack": message.seq, "stats": self.stats()})
            return
        driver = self._driver
        if driver is None or driver.identity != identity:
            self._refuse(identity, message, "not_driver", "send hello first (or another operator holds the link)")
            return
        if message.seq <= driver.last_seq:
            self._refuse(identity, message, "sequence", f"sequence number {message.seq} is not after "
                                                        f"{driver.last_seq} (a replayed or reordered command)")
            return
        if message.seq > driver.last_seq + 1:
            self.seq_gaps += message.seq - driver.last_seq - 1
        driver.last_seq = message.seq
        driver.last_heard = rx
        if driver.lost:
            driver.lost = False
            log.info("the operator %s is back", driver.client)
        if message.kind == "record":  # committing an episode writes the dataset: never on the link thread
            self._jobs.put(functools.partial(self._record_job, identity, message))
            return
        error = None
        try:
            self._handle(identity, message, rx)
        except TypeteleError as exc:
            error = str(exc)
        except Exception as exc:  # a driver failing: stop the arms, keep the link
            error = f"{type(exc).__name__}: {exc}"
            self.driver_errors.append(error)
            self._stop_arms(f"a driver failed on {message.kind!r}: {error}")
        self._reply(identity, "ack", {"ack": message.seq, "echo_t": message.t, "rx": rx, "ok": error is None,
                                      "error": error})

    def _hello(self, identity: bytes, message: Message, rx: float) -> None:
        client = message.fields["client"][:80]
        if message.fields["version"] != VERSION:
            self._refuse(identity, message, "version", f"protocol version {message.fields['version']}, this "
                                                       f"station speaks {VERSION}")
            return
        if message.fields.get("observer", False):  # reads the streams, commands nothing
            self._reply(identity, "welcome", *self._welcome())
            return
        with self._drive_lock:
            driver = self._driver
            if driver is not None and driver.identity != identity and not driver.lost:
                self._refuse(identity, message, "busy", f"the operator {driver.client!r} holds the link")
                return
            if driver is not None and driver.identity != identity:
                log.info("operator %r takes over from %r", client, driver.client)
            self._driver = _Driver(identity, client, message.seq, rx)
        self._reply(identity, "welcome", *self._welcome())

    def _welcome(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        rig = self.rig
        camera = None
        if rig.camera is not None:
            k = rig.camera.intrinsics
            camera = [k.width, k.height, k.fx, k.fy, k.cx, k.cy]
        fields = {"station": self.config.name, "watchdog_s": self.config.watchdog_s,
                  "stream_port": self.stream_port, "sides": list(self.sides),
                  "joint_names": {s: list(rig.hands[s].joint_names) for s in self.hand_sides}, "camera": camera,
                  "workspace": {s: [b.lower.tolist(), b.upper.tolist()] for s, b in self.workspace.items()}}
        arrays = {"hand_limits": np.stack([np.asarray(rig.hand_limits[s], dtype=np.float64) for s in self.hand_sides]),
                  "base_pos": np.stack([rig.world_T_base[s].pos for s in self.sides]),
                  "base_quat": np.stack([rig.world_T_base[s].quat for s in self.sides])}
        return fields, arrays

    def _refuse(self, identity: bytes, message: Message, reason: str, text: str) -> None:
        self.refused[reason] += 1
        self._reply(identity, "refused", {"ack": message.seq, "reason": f"{reason}: {text}"})

    def _reply(self, identity: bytes, kind: str, fields: dict[str, Any],
               arrays: dict[str, np.ndarray] | None = None) -> None:
        """Answer ``identity`` (from the link thread at once; from another thread through the link thread)."""
        frame = encode(kind, next(self._reply_seq), self.clock(),
                       {k: v for k, v in fields.items() if v is not None}, arrays)
        if threading.current_thread() is self._link_thread:
            self._send_reply(identity, frame)
        else:
            self._replies.append((identity, frame))
            self._wake()

    def _send_reply(self, identity: bytes, frame: bytes) -> None:
        import zmq

        try:
            self._router.send_multipart([identity, frame], zmq.NOBLOCK)
        except zmq.ZMQError:  # the peer went away (or its queue is full): nothing to tell it
            self.published["reply_dropped"] += 1

    def _record_job(self, identity: bytes, message: Message) -> None:
        """``record`` on the jobs thread; the report (or the refusal) goes back through the link thread."""
        try:
            if self.recorder is None:
                raise TypeteleError("this robot station does not record: start it with --record DIR")
            report = self.recorder.command(message.fields["action"])
        except Exception as exc:
            self._reply(identity, "ack", {"ack": message.seq, "echo_t": message.t, "rx": self.clock(), "ok": False,
                                          "error": str(exc) if isinstance(exc, TypeteleError)
                                          else f"{type(exc).__name__}: {exc}"})
            return
        self._reply(identity, "report", {"ack": message.seq, "stats": report})

    def _job_loop(self) -> None:
        """Slow work off the link and watchdog threads: episode commands and commits."""
        while not self._stop.is_set() or not self._jobs.empty():
            try:
                job = self._jobs.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                job()
            except Exception as exc:  # reported; the next job still runs
                self.driver_errors.append(f"jobs: {type(exc).__name__}: {exc}")
                log.exception("a robot station job failed")

    def _handle(self, identity: bytes, message: Message, rx: float) -> None:
        """Carry out one command of the driving operator (``record`` goes to :meth:`_record_job`)."""
        kind, fields, arrays = message.kind, message.fields, message.arrays
        if kind == "annotate":
            if self.recorder is None:
                raise TypeteleError("this robot station does not record: start it with --record DIR")
            self.recorder.annotate(arrays["action"], fields["types"])
        if kind == "twist":
            side = self._side(fields["side"], self.sides, "arm")
            with self._drive_lock:
                if self._estop_reason is not None:
                    raise TypeteleError(f"stopped ({self._estop_reason}); send resume first")
                age = self._state_age(fields.get("state_seq"), rx)
                if age > self.config.watchdog_s:  # steering blind: the operator has not seen the robot lately
                    self.stale_twists += 1
                    if self.guards[side].moving:
                        self._stop_arm(side, "a twist from stale robot state")
                    raise TypeteleError(f"the {side} arm's twist was computed from robot state "
                                        f"{age * 1e3:.0f} ms old (over the {self.config.watchdog_s * 1e3:.0f} ms "
                                        "watchdog); the arm was stopped")
                with self._state_lock:
                    position = self._positions.get(side)
                twist = self.guards[side].filter(arrays["linear"], arrays["angular"], rx, position)
                self.rig.arms[side].send_twist(twist[:3], twist[3:])
        elif kind == "hand":
            side = self._side(fields["side"], self.hand_sides, "hand")
            hand = self.rig.hands[side]
            q = np.array(arrays["q"])
            if q.shape != (len(hand.joint_names),):
                raise TypeteleError(f"the {side} hand takes {len(hand.joint_names)} joint targets, got {q.shape[0]}")
            with self._drive_lock:
                hand.command(q)
        elif kind == "halt":
            side = self._side(fields["side"], self.sides, "arm")
            with self._drive_lock:
                self._stop_arm(side, "the operator halted it")
        elif kind == "stop":
            with self._drive_lock:
                self._estop_reason = f"{fields['reason'][:120]} (operator)"
                self._stop_arms(self._estop_reason)
        elif kind == "resume":
            with self._drive_lock:
                self._estop_reason = None
                self._fault = None
        elif kind == "bye":
            with self._drive_lock:
                self._stop_arms("the operator left")
                self._driver = None
            self._jobs.put(functools.partial(self._end_episode, "the operator left"))

    def _state_age(self, seq: int | None, now: float) -> float:
        """How old the state message ``seq`` is, s (0 when the sender did not say; inf when long forgotten)."""
        if seq is None:
            return 0.0
        slot = seq % STATE_RING
        return now - float(self._sent_t[slot]) if self._sent_seq[slot] == seq else float("inf")

    @staticmethod
    def _side(side: str, valid: tuple[str, ...], what: str) -> str:
        if side not in valid:
            raise TypeteleError(f"no {what} {side!r} on this robot (valid: {', '.join(valid)})")
        return side

    def _end_episode(self, why: str) -> None:
        """Commit an open episode (the operator is gone: what was recorded is kept)."""
        if self.recorder is not None and self.recorder.writer.in_episode:
            index = self.recorder.command("stop")["episode"]
            log.warning("%s: recording stopped, episode %s committed", why, index)

    # ------------------------------------------------------------------ stopping
    def _stop_arms(self, reason: str) -> None:
        """Zero twist on every arm (and ``stop()`` where the driver has it); the hands hold their targets."""
        with self._drive_lock:
            for side in self.sides:
                self._stop_arm(side, reason)

    def _stop_arm(self, side: str, reason: str) -> None:
        arm = self.rig.arms[side]
        self.guards[side].zero()
        try:
            arm.send_twist(np.zeros(3), np.zeros(3))
            stop = getattr(arm, "stop", None)
            if callable(stop):
                stop()
        except Exception as exc:  # a dead arm link: the arm's own watchdog (Kortex bridge) takes over
            self.driver_errors.append(f"stopping the {side} arm ({reason}): {exc}")
            log.error("stopping the %s arm (%s) failed: %s", side, reason, exc)

    def _watch_loop(self) -> None:
        period = 1.0 / self.config.watch_hz
        while not self._stop.wait(period):
            try:
                self._watch(self.clock())
            except Exception as exc:  # the watchdog must outlive anything it calls
                log.error("the robot station's watchdog: %s: %s", type(exc).__name__, exc)
                self.driver_errors.append(f"watchdog: {type(exc).__name__}: {exc}")

    def _watch(self, now: float) -> None:
        """Stop every arm when the operator has gone quiet; stop an arm whose twists stopped coming."""
        timeout = self.config.watchdog_s
        lost = False
        with self._drive_lock:
            driver = self._driver
            if driver is not None and not driver.lost and now - driver.last_heard > timeout:
                driver.lost = lost = True
                self._stop_arms(f"link lost: nothing from {driver.client!r} for {timeout * 1e3:.0f} ms")
                self.link_losses.append({"heard_last": driver.last_heard, "stopped_at": self.clock()})
                log.warning("link to the operator %r lost: arms stopped", driver.client)
            for side, guard in self.guards.items():
                if guard.moving and guard.last_command is not None and now - guard.last_command > timeout:
                    self._stop_arm(side, f"no twist for the {side} arm for {timeout * 1e3:.0f} ms")
                    self.arm_timeouts += 1
        if lost:
            self._jobs.put(functools.partial(self._end_episode, "link lost"))

    # ------------------------------------------------------------------ streams
    def _next_seq(self, topic: str) -> int:
        self._seq[topic] += 1
        return self._seq[topic]

    def _state_loop(self) -> None:
        period = 1.0 / self.config.state_hz
        deadline = self.clock()
        while not self._stop.is_set():
            try:
                self._post("state", self._state_frame())
            except Exception as exc:  # a driver that cannot be read: stop the arms, say why in the state
                reason = f"reading the robot failed: {type(exc).__name__}: {exc}"
                if self._fault != reason:
                    self._fault = reason
                    self.driver_errors.append(reason)
                    log.error("%s", reason)
                    self._stop_arms(reason)
            deadline = max(deadline + period, self.clock())
            self._stop.wait(max(0.0, deadline - self.clock()))

    def _state_frame(self) -> bytes:
        rig = self.rig
        poses = {s: rig.arms[s].read_pose() for s in self.sides}
        joints = {s: rig.hands[s].read_joints() for s in self.hand_sides}
        with self._state_lock:
            self._positions = {s: p.pos for s, p in poses.items()}
        if self.recorder is not None:
            from typetele.record.frame import pack_state

            palms = {s: rig.world_T_base[s].compose(poses[s]) for s in SIDES}
            self._record_state = pack_state(palms["left"], palms["right"], joints["left"], joints["right"])
        driver = self._driver
        reason = self._estop_reason or self._fault or (f"link lost ({driver.client!r})" if driver and driver.lost
                                                       else "")
        fields = {"sides": list(self.sides), "stopped": bool(reason), "stop_reason": reason,
                  "driven": driver is not None and not driver.lost}
        arrays = {"pos": np.stack([poses[s].pos for s in self.sides]),
                  "quat": np.stack([poses[s].quat for s in self.sides]),
                  "twist": np.stack([self.guards[s].applied for s in self.sides]),
                  "q": np.stack([joints[s] for s in self.hand_sides]),
                  "effort": np.stack([rig.hands[s].read_effort() for s in self.hand_sides])}
        seq, t = self._next_seq("state"), self.clock()
        self._sent_t[seq % STATE_RING], self._sent_seq[seq % STATE_RING] = t, seq
        return encode("state", seq, t, fields, arrays)

    def _camera_loop(self) -> None:
        camera = self.rig.camera
        assert camera is not None
        period = 1.0 / self.config.camera_hz
        last_stamp = None
        deadline = self.clock()
        while not self._stop.is_set():
            try:
                frame = camera.read()
                if frame is not None and frame.stamp != last_stamp:
                    last_stamp = frame.stamp
                    self._frame = frame
                    k = frame.intrinsics
                    self._post("camera", encode(
                        "frame", self._next_seq("camera"), self.clock(),
                        {"stamp": float(frame.stamp), "intrinsics": [k.width, k.height, k.fx, k.fy, k.cx, k.cy]},
                        {"rgb": frame.rgb, "depth": frame.depth, "cam_pos": frame.world_T_camera.pos,
                         "cam_quat": frame.world_T_camera.quat}))
            except Exception as exc:  # the camera is not safety-critical: report and keep trying
                self.driver_errors.append(f"camera: {type(exc).__name__}: {exc}")
                self._stop.wait(0.5)
            deadline = max(deadline + period, self.clock())
            self._stop.wait(max(0.0, deadline - self.clock()))

    # ------------------------------------------------------------------ status
    def stats(self) -> dict[str, Any]:
        """Counters: commands by kind, frames dropped by reason, refusals, link losses, arm timeouts, ..."""
        driver = self._driver
        return {
            "url": self.url,
            "stream_port": self.stream_port,
            "driver": None if driver is None else {"client": driver.client, "lost": driver.lost,
                                                   "silent_s": self.clock() - driver.last_heard},
            "commands": dict(self.commands),
            "dropped": self.drops.as_dict(),
            "dropped_last": self.drops.last,
            "refused": dict(self.refused),
            "auth_refused": self._auth.refused if self._auth is not None else 0,
            "seq_gaps": self.seq_gaps,
            "arm_timeouts": self.arm_timeouts,
            "stale_twists": self.stale_twists,
            "link_losses": [dict(e) for e in self.link_losses],
            "twists_limited": {s: g.limited for s, g in self.guards.items()},
            "published": dict(self.published),
            "estop": self._estop_reason,
            "fault": self._fault,
            "driver_errors": list(self.driver_errors),
            "recording": None if self.recorder is None else self.recorder.status(),
        }
