"""The operator's side of the link: a :class:`~typetele.teleop.rig.Rig` whose drivers talk to a robot station.

:func:`connect_robot` says hello to a :class:`~typetele.station.robot_station.RobotStation`
and returns a :class:`RemoteRobot`; its ``rig`` holds :class:`RemoteArm`,
:class:`RemoteHand` and :class:`RemoteCamera`, which implement the same driver
Protocols as the simulated and real drivers, so a
:class:`~typetele.teleop.session.Session` runs on it unchanged:

- ``send_twist`` and ``command`` never wait for the network: the message is queued
  for the link thread, which sends it at once; the station acknowledges each
  command, and the round trip feeds :meth:`RemoteRobot.link_stats`;
- ``read_pose``, ``read_joints`` and ``read_effort`` return the newest state the
  station streamed, and raise :class:`~typetele.station.errors.LinkError` when it is
  older than ``stale_s`` (the station, or the link, is down) or the station refused
  this operator;
- the camera returns the newest streamed frame (``None`` before the first);
- a heartbeat every ``heartbeat_s`` keeps the station's watchdog fed while the
  operator is idle. Kill this process and the station stops the arms within its
  watchdog time.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.devices.robot import CameraIntrinsics, Pose, RGBDFrame
from typetele.errors import TypeteleError
from typetele.station.auth import check_token, client_socket
from typetele.station.errors import LinkAuthError, LinkError, MalformedFrame
from typetele.station.transport import (
    CAMERA,
    COMMAND_LIMITS,
    REPLY,
    STATE,
    STREAM_LIMITS,
    VERSION,
    DropCounter,
    Message,
    decode,
    encode,
    parse_endpoint,
    topic_prefix,
)
from typetele.teleop.rig import Rig

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class LinkConfig:
    """Settings of the operator's end of the link.

    Attributes:
        heartbeat_s: a heartbeat this often, s (well inside the station's watchdog).
        connect_timeout_s: how long to wait for the station's welcome, s.
        stale_s: robot state older than this makes reads raise, s (the station itself refuses twists
            computed from state older than its watchdog time).
        ack_timeout_s: a command not acknowledged within this is counted as dropped, s.
        camera: subscribe to the camera stream.
        history: round trips kept for the latency figures.
        client: how this operator names itself to the station.
        observer: only read the streams (no commands, no heartbeats; the station takes none from it).
    """

    heartbeat_s: float = 0.05
    connect_timeout_s: float = 5.0
    stale_s: float = 1.0
    ack_timeout_s: float = 0.5
    camera: bool = True
    history: int = 100_000
    client: str = "typetele operator"
    observer: bool = False

    def __post_init__(self) -> None:
        for name in ("heartbeat_s", "connect_timeout_s", "stale_s", "ack_timeout_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise TypeteleError(f"LinkConfig.{name} must be a finite number > 0, got {value!r}")


def connect_robot(url: str, *, token: str | None = None, config: LinkConfig | None = None) -> RemoteRobot:
    """Connect to the robot station at ``url`` (``tcp://HOST:PORT``); its ``.rig`` is what a session drives.

    ``token`` defaults to ``$TYPETELE_LINK_TOKEN``. Close the returned robot when done.
    """
    if token is None:
        token = os.environ.get("TYPETELE_LINK_TOKEN") or None
    return RemoteRobot(url, token=token, config=config).connect()


class RemoteRobot:
    """One operator's link to one robot station (see the module docstring)."""

    def __init__(self, url: str, *, token: str | None = None, config: LinkConfig | None = None) -> None:
        self.endpoint = parse_endpoint(url, what="robot station")
        self.url = self.endpoint.url()
        self.token = check_token(token)
        self.config = config or LinkConfig()
        self.rig: Rig | None = None
        self.station: str = ""
        self.watchdog_s = 0.0
        self.sides: tuple[str, ...] = ()
        self.hand_sides: tuple[str, ...] = ()
        self.stream_port = 0
        self._intrinsics: CameraIntrinsics | None = None
        self.workspace: dict[str, Any] = {}
        self.drops = DropCounter()
        self._context: Any = None
        self._dealer: Any = None
        self._subs: dict[bytes, Any] = {}
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._send_lock = threading.Lock()
        self._seq = 0
        self._outgoing: deque[tuple[int, float, bytes]] = deque()
        self._pending: dict[int, float] = {}
        self._rtt: deque[float] = deque(maxlen=self.config.history)
        self._one_way: deque[float] = deque(maxlen=self.config.history)
        self._state: tuple[float, Message] | None = None
        self._frame: RGBDFrame | None = None
        self._reports: dict[int, tuple[bool, Any]] = {}
        self._waiting: set[int] = set()
        self._report_event = threading.Condition()
        self.sent = 0
        self.acked = 0
        self.unacked = 0
        self.send_failed = 0
        self.errors = 0
        self.last_error: str | None = None
        self.refusal: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ connecting
    def connect(self) -> RemoteRobot:
        """Handshake (token), hello, welcome; then start the link thread. Raises :class:`LinkError`."""
        import zmq

        self._context = zmq.Context()
        try:
            self._dealer = self._socket(zmq.DEALER)
            self._dealer.immediate = True  # never queue commands for a link that is not up
            self._dealer.routing_id = b"operator-" + os.urandom(12)  # the same after a reconnection
            self._dealer.sndhwm = 1000
            self._dealer.maxmsgsize = COMMAND_LIMITS.max_frame_bytes + 1024
            welcome = self._handshake()
            self._welcome(welcome)
            topics = [STATE, CAMERA] if self.config.camera and self._intrinsics is not None else [STATE]
            for topic in topics:
                sub = self._socket(zmq.SUB)
                sub.conflate = True  # the newest message only: latest-value semantics
                sub.maxmsgsize = STREAM_LIMITS.max_frame_bytes + 1024
                sub.setsockopt(zmq.SUBSCRIBE, topic_prefix(topic))
                sub.connect(self.endpoint.url(self.stream_port))
                self._subs[topic] = sub
        except BaseException:
            self.close()
            raise
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="operator-link", daemon=True)
        self._thread.start()
        self._wait_first_state()
        return self

    def _socket(self, kind: int) -> Any:
        sock = self._context.socket(kind)
        sock.linger = 0
        sock.ipv6 = self.endpoint.ipv6
        client_socket(sock, self.token)
        return sock

    def _handshake(self) -> Message:
        """Connect, wait for ZeroMQ's handshake (the token check), say hello, return the welcome."""
        import zmq
        from zmq.utils.monitor import recv_monitor_message

        events = (zmq.EVENT_HANDSHAKE_SUCCEEDED | zmq.EVENT_HANDSHAKE_FAILED_AUTH
                  | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL | zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL)
        monitor = self._dealer.get_monitor_socket(events)
        deadline = time.monotonic() + self.config.connect_timeout_s
        try:
            self._dealer.connect(self.url)
            while True:
                left = deadline - time.monotonic()
                if left <= 0 or not monitor.poll(int(left * 1000) + 1):
                    raise LinkError(f"no robot station answered at {self.url} within "
                                    f"{self.config.connect_timeout_s:g} s (is `typetele robot-station` running "
                                    "there, and the port open?)")
                event = recv_monitor_message(monitor)["event"]
                if event == zmq.EVENT_HANDSHAKE_SUCCEEDED:
                    break
                failed = (zmq.EVENT_HANDSHAKE_FAILED_AUTH, zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL,
                          zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL)
                if event in failed and self.token and self._station_takes_no_token():
                    raise LinkAuthError(f"the robot station at {self.url} takes no token (drop --token)")
                if event in failed and self.token:  # CURVE keys of another token
                    raise LinkAuthError(f"the robot station at {self.url} refused the token (use the token the "
                                        "station was started with)")
                if event in failed:
                    raise LinkAuthError(f"the robot station at {self.url} needs a token (--token or "
                                        "TYPETELE_LINK_TOKEN) or does not speak this protocol")
        finally:
            self._dealer.disable_monitor()
            monitor.close(0)
        self._dealer.send(self._frame_for("hello", {"client": self.config.client, "version": VERSION,
                                                    "observer": self.config.observer})[2])
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not self._dealer.poll(int(left * 1000) + 1):
                raise LinkError(f"the robot station at {self.url} did not answer hello within "
                                f"{self.config.connect_timeout_s:g} s")
            try:
                reply = decode(self._dealer.recv(), COMMAND_LIMITS, topics=(REPLY,))
            except MalformedFrame as exc:
                self.drops.count(exc.reason, exc.detail)
                continue
            if reply.kind == "welcome":
                return reply
            if reply.kind == "refused":
                raise LinkError(f"the robot station at {self.url} refused this operator: {reply.fields['reason']}")

    def _station_takes_no_token(self, timeout_s: float = 1.0) -> bool:
        """Whether a handshake without any key succeeds (a station started without a token)."""
        import zmq
        from zmq.utils.monitor import recv_monitor_message

        probe = self._context.socket(zmq.DEALER)
        probe.linger = 0
        probe.ipv6 = self.endpoint.ipv6
        monitor = probe.get_monitor_socket(zmq.EVENT_HANDSHAKE_SUCCEEDED | zmq.EVENT_HANDSHAKE_FAILED_AUTH
                                           | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL
                                           | zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL)
        try:
            probe.connect(self.url)
            if not monitor.poll(int(timeout_s * 1000)):
                return False
            return bool(recv_monitor_message(monitor)["event"] == zmq.EVENT_HANDSHAKE_SUCCEEDED)
        finally:
            probe.disable_monitor()
            monitor.close(0)
            probe.close(0)

    def _welcome(self, welcome: Message) -> None:
        f, a = welcome.fields, welcome.arrays
        self.station, self.watchdog_s = f["station"], float(f["watchdog_s"])
        self.stream_port = int(f["stream_port"])
        sides = tuple(str(s) for s in f["sides"])
        names = {str(s): tuple(str(n) for n in v) for s, v in f["joint_names"].items()}
        if (len(sides) != a["base_pos"].shape[0] or len(sides) != a["base_quat"].shape[0]
                or len(names) != a["hand_limits"].shape[0]
                or any(len(n) != a["hand_limits"].shape[1] for n in names.values())):
            raise LinkError(f"the robot station at {self.url} sent an inconsistent welcome (sides, joints, limits)")
        self.sides, self.hand_sides = sides, tuple(names)
        camera = f.get("camera")
        self._intrinsics = None
        if camera is not None:
            width, height, fx, fy, cx, cy = camera
            self._intrinsics = CameraIntrinsics(int(width), int(height), float(fx), float(fy), float(cx), float(cy))
        self.workspace = self._workspace(f.get("workspace", {}))  # the station's boxes bound the operator's too
        self.rig = Rig(
            arms={s: RemoteArm(self, i, s) for i, s in enumerate(sides)},
            hands={s: RemoteHand(self, i, s, names[s]) for i, s in enumerate(self.hand_sides)},
            hand_limits={s: np.array(a["hand_limits"][i]) for i, s in enumerate(self.hand_sides)},
            world_T_base={s: Pose(a["base_pos"][i], a["base_quat"][i]) for i, s in enumerate(sides)},
            camera=RemoteCamera(self, self._intrinsics) if self.config.camera and self._intrinsics else None,
            camera_inline=False,
            workspace=self.workspace or None,
        )

    def _workspace(self, described: dict[str, Any]) -> dict[str, Any]:
        from typetele.control.safety import WorkspaceBox

        boxes = {}
        for side, bounds in described.items():
            try:
                lower, upper = np.asarray(bounds, dtype=np.float64)
                if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
                    raise ValueError("not finite")
                boxes[str(side)] = WorkspaceBox(lower, upper)
            except (TypeError, ValueError, TypeteleError) as exc:
                raise LinkError(f"the robot station at {self.url} sent a bad workspace box for {side!r}: {exc}") \
                    from None
        return boxes

    def _wait_first_state(self) -> None:
        deadline = time.monotonic() + self.config.connect_timeout_s
        while self._state is None:
            if time.monotonic() > deadline:
                self.close()
                raise LinkError(f"the robot station at {self.url} welcomed this operator but streams no state on "
                                f"port {self.stream_port} (is that port open too?)")
            time.sleep(0.005)

    # ------------------------------------------------------------------ sending
    def _frame_for(self, kind: str, fields: dict[str, Any] | None = None,
                   arrays: dict[str, Any] | None = None) -> tuple[int, float, bytes]:
        """Number, stamp and encode a command (the caller holds ``_send_lock`` or owns the socket alone)."""
        self._seq += 1
        t = time.monotonic()
        return self._seq, t, encode(kind, self._seq, t, fields, arrays)

    def _enqueue(self, kind: str, fields: dict[str, Any] | None = None, arrays: dict[str, Any] | None = None) -> int:
        with self._send_lock:  # one lock for the number and the queue: commands leave in order
            entry = self._frame_for(kind, fields, arrays)
            self._outgoing.append(entry)
        return entry[0]

    def send(self, kind: str, fields: dict[str, Any] | None = None, arrays: dict[str, Any] | None = None) -> int:
        """Queue a command for the link thread (thread-safe, never blocks); its sequence number."""
        if self._thread is None:
            raise LinkError(f"the link to {self.url} is closed")
        if self.config.observer and kind != "stats":
            raise LinkError(f"an observer of {self.url} sends no {kind!r} commands")
        seq = self._enqueue(kind, fields, arrays)
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self._wake_w, b"\0")
        return seq

    def emergency_stop(self, reason: str = "operator") -> None:
        """Stop every arm at the station and latch it there until :meth:`resume`."""
        self.send("stop", {"reason": reason})

    def resume(self) -> None:
        self.send("resume")

    def request(self, kind: str, fields: dict[str, Any] | None = None, timeout: float = 5.0) -> dict[str, Any]:
        """Send a command the station answers with a report (``stats``, ``record``); the report's contents.

        Raises :class:`LinkError` when the station refuses it or does not answer within ``timeout`` s.
        """
        with self._report_event:
            seq = self.send(kind, fields)
            self._waiting.add(seq)
        deadline = time.monotonic() + timeout
        with self._report_event:
            try:
                while seq not in self._reports:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        raise LinkError(f"the robot station at {self.url} did not answer {kind!r} within "
                                        f"{timeout:g} s")
                    self._report_event.wait(left)
                ok, value = self._reports.pop(seq)
            finally:
                self._waiting.discard(seq)
        if not ok:
            raise LinkError(f"the robot station at {self.url} refused {kind!r}: {value}")
        return value

    def station_stats(self, timeout: float = 2.0) -> dict[str, Any]:
        """The station's counters (:meth:`RobotStation.stats`), asked over the link."""
        return self.request("stats", timeout=timeout)

    def recorder(self, sources: Any) -> Any:
        """A :class:`~typetele.station.recording.RemoteRecorder` on the station for a session's ``sources``.

        Pass this method as a session's ``recorder`` (``Session(..., recorder=robot.recorder)``).
        """
        from typetele.station.recording import RemoteRecorder

        return RemoteRecorder(self, sources)

    # ------------------------------------------------------------------ link thread
    def _run(self) -> None:
        import zmq

        poller = zmq.Poller()
        poller.register(self._dealer, zmq.POLLIN)
        poller.register(self._wake_r, zmq.POLLIN)
        for sub in self._subs.values():
            poller.register(sub, zmq.POLLIN)
        heartbeat = self.config.heartbeat_s
        next_beat = time.monotonic()
        try:
            while not self._stop.is_set():
                timeout_ms = max(0.0, (next_beat - time.monotonic()) * 1000)
                events = dict(poller.poll(timeout_ms))
                if self._wake_r in events:
                    with contextlib.suppress(BlockingIOError):
                        os.read(self._wake_r, 4096)
                self._flush()
                now = time.monotonic()
                if now >= next_beat:
                    if not self.config.observer:
                        self._enqueue("heartbeat")
                        self._flush()
                    next_beat = now + heartbeat
                    self._expire(now)
                try:
                    if self._dealer in events:
                        self._receive_replies()
                    for topic, sub in self._subs.items():
                        if sub in events:
                            self._receive_stream(topic, sub)
                except zmq.ZMQError:
                    raise
                except Exception as exc:  # one bad message must not end the link (and its heartbeats)
                    self.drops.count("schema", f"{type(exc).__name__}: {exc}")
        except zmq.ZMQError as exc:
            if not self._stop.is_set():
                self.refusal = f"the operator's link thread failed: {exc}"

    def _flush(self) -> None:
        import zmq

        while self._outgoing:
            seq, t, frame = self._outgoing.popleft()
            try:
                self._dealer.send(frame, zmq.NOBLOCK, copy=False)
            except zmq.Again:  # no connection (or its queue is full): the command is lost
                self.send_failed += 1
                continue
            self.sent += 1
            self._pending[seq] = t

    def _expire(self, now: float) -> None:
        limit = now - self.config.ack_timeout_s
        late = [seq for seq, t in self._pending.items() if t < limit]
        for seq in late:
            del self._pending[seq]
        self.unacked += len(late)

    def _receive_replies(self) -> None:
        import zmq

        while True:
            try:
                frame = self._dealer.recv(zmq.NOBLOCK)
            except zmq.Again:
                return
            now = time.monotonic()
            try:
                reply = decode(frame, COMMAND_LIMITS, topics=(REPLY,))
            except MalformedFrame as exc:
                self.drops.count(exc.reason, exc.detail)
                continue
            f = reply.fields
            if reply.kind == "ack":
                if self._pending.pop(f["ack"], None) is not None:
                    self.acked += 1
                    self._rtt.append(now - f["echo_t"])
                    self._one_way.append(f["rx"] - f["echo_t"])
                if not f["ok"]:
                    self.errors += 1
                    self.last_error = f.get("error", "refused")
                    self._answer(f["ack"], False, self.last_error)
            elif reply.kind == "report":
                self._pending.pop(f["ack"], None)
                self._answer(f["ack"], True, f["stats"])
            elif reply.kind == "refused":
                self._pending.pop(f["ack"], None)
                self._answer(f["ack"], False, f["reason"])
                if f["reason"].startswith(("not_driver", "busy")):  # the station will not take our commands
                    self.refusal = f["reason"]
                else:
                    self.errors += 1
                    self.last_error = f["reason"]

    def _answer(self, seq: int, ok: bool, value: Any) -> None:
        with self._report_event:
            if seq in self._waiting:
                self._reports[seq] = (ok, value)
                self._report_event.notify_all()

    def _receive_stream(self, topic: bytes, sub: Any) -> None:
        import zmq

        try:
            frame = sub.recv(zmq.NOBLOCK)
        except zmq.Again:
            return
        now = time.monotonic()
        try:
            message = decode(frame, STREAM_LIMITS, topics=(topic,))
        except MalformedFrame as exc:
            self.drops.count(exc.reason, exc.detail)
            return
        if topic == STATE:
            a = message.arrays
            if (tuple(message.fields["sides"]) != self.sides or a["pos"].shape[0] != len(self.sides)
                    or a["quat"].shape[0] != len(self.sides) or a["q"].shape[0] != len(self.hand_sides)
                    or a["effort"].shape != a["q"].shape):
                self.drops.count("schema", "a state message that does not match the welcome")
                return
            self._state = (now, message)
        else:
            self._camera_frame(message)

    def _camera_frame(self, message: Message) -> None:
        f, a = message.fields, message.arrays
        k = self._intrinsics
        rgb, depth = a["rgb"], a["depth"]
        if k is None or rgb.shape[:2] != depth.shape or depth.shape != (k.height, k.width):
            self.drops.count("schema", f"a camera frame of {rgb.shape[:2]} / {depth.shape}, the camera is "
                                       f"{None if k is None else (k.height, k.width)}")
            return
        self._frame = RGBDFrame(rgb=rgb, depth=depth, intrinsics=k, world_T_camera=Pose(a["cam_pos"], a["cam_quat"]),
                                stamp=float(f["stamp"]))

    # ------------------------------------------------------------------ reading
    def state(self) -> Message:
        """The newest robot state; raises :class:`LinkError` when it is stale or the station refused us."""
        if self.refusal is not None:
            raise LinkError(f"the robot station at {self.url} refused this operator: {self.refusal}")
        snapshot = self._state
        if snapshot is None:
            raise LinkError(f"no robot state from {self.url} yet")
        age = time.monotonic() - snapshot[0]
        if age > self.config.stale_s:
            raise LinkError(f"no robot state from the robot station at {self.url} for {age:.2f} s "
                            "(the station or the link is down)")
        return snapshot[1]

    @property
    def state_seq(self) -> int | None:
        """The sequence number of the newest robot state received (``None`` before one)."""
        snapshot = self._state
        return None if snapshot is None else snapshot[1].seq

    def status(self) -> dict[str, Any]:
        """Whether the station has stopped the arms (and why), and whether this operator holds the link."""
        fields = self.state().fields
        return {"stopped": fields["stopped"], "stop_reason": fields["stop_reason"], "driven": fields["driven"]}

    def camera_frame(self) -> RGBDFrame | None:
        return self._frame

    # ------------------------------------------------------------------ figures
    def link_stats(self) -> dict[str, Any]:
        """``link_latency_p50_ms``/``p99`` (half the command round trip), ``link_drops`` and the counts behind them.

        ``link_drops``: commands that could not be sent or were never acknowledged within
        ``ack_timeout_s``, plus frames from the station refused as malformed. The
        ``link_one_way_*`` figures compare the two ends' monotonic clocks, so they are
        given only on loopback (one host, one clock).
        """
        rtt = np.asarray(self._rtt) * 1e3
        out: dict[str, Any] = {
            "link_latency_p50_ms": float(np.percentile(rtt, 50) / 2) if rtt.size else None,
            "link_latency_p99_ms": float(np.percentile(rtt, 99) / 2) if rtt.size else None,
            "link_rtt_p50_ms": float(np.percentile(rtt, 50)) if rtt.size else None,
            "link_rtt_p99_ms": float(np.percentile(rtt, 99)) if rtt.size else None,
            "link_drops": self.unacked + self.send_failed + self.drops.total(),
            "link_sent": self.sent,
            "link_acked": self.acked,
            "link_unacked": self.unacked,
            "link_send_failed": self.send_failed,
            "link_bad_frames": self.drops.as_dict(),
            "link_errors": self.errors,
            "link_last_error": self.last_error,
        }
        if self.endpoint.loopback and self._one_way:
            one_way = np.asarray(self._one_way) * 1e3
            out["link_one_way_p50_ms"] = float(np.percentile(one_way, 50))
            out["link_one_way_p99_ms"] = float(np.percentile(one_way, 99))
        return out

    # ------------------------------------------------------------------ closing
    def close(self, timeout: float = 2.0) -> None:
        """Say bye (the station stops the arms at once), end the link thread, close the sockets."""
        if self._thread is not None:
            if not self.config.observer:
                with contextlib.suppress(LinkError):
                    self.send("bye")
            time.sleep(0.01)  # let the link thread put bye on the wire
            self._stop.set()
            with contextlib.suppress(OSError):
                os.write(self._wake_w, b"\0")
            self._thread.join(timeout)
            self._thread = None
        self._close_sockets()
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)

    def _close_sockets(self) -> None:
        for sock in [self._dealer, *self._subs.values()]:
            if sock is not None:
                with contextlib.suppress(Exception):
                    sock.close(0)
        self._dealer, self._subs = None, {}
        if self._context is not None:
            self._context.term()
            self._context = None

    def __enter__(self) -> RemoteRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class RemoteArm:
    """:class:`~typetele.devices.robot.ArmDriver` of one arm of a robot station."""

    def __init__(self, robot: RemoteRobot, index: int, side: str) -> None:
        self.robot, self.index, self.side = robot, index, side

    def send_twist(self, linear: FloatArray, angular: FloatArray) -> None:
        """Base-frame twist of the palm: linear (3,) m/s, angular (3,) rad/s; queued, never waits."""
        lin = np.asarray(linear, dtype=np.float64).reshape(3)
        ang = np.asarray(angular, dtype=np.float64).reshape(3)
        if not (np.all(np.isfinite(lin)) and np.all(np.isfinite(ang))):
            self.stop()
            raise LinkError(f"{self.side} arm: twist must be finite, got {lin}, {ang} (the arm was halted)")
        # the station checks how old the state this twist was computed from is
        fields = {"side": self.side, "state_seq": self.robot.state_seq}
        self.robot.send("twist", fields, {"linear": lin, "angular": ang})

    def read_pose(self) -> Pose:
        """``base_T_tool`` as last streamed; :class:`LinkError` when stale."""
        a = self.robot.state().arrays
        return Pose(a["pos"][self.index], a["quat"][self.index])

    def stop(self) -> None:
        """Halt this arm at once at the station (zero twist, and ``Base.Stop()`` on a Kinova)."""
        self.robot.send("halt", {"side": self.side})

    def applied_twist(self) -> FloatArray:
        """The twist (6,) the station last sent this arm, after its guard."""
        return np.array(self.robot.state().arrays["twist"][self.index])


class RemoteHand:
    """:class:`~typetele.devices.robot.HandDriver` of one hand of a robot station."""

    def __init__(self, robot: RemoteRobot, index: int, side: str, joint_names: tuple[str, ...]) -> None:
        self.robot, self.index, self.side = robot, index, side
        self._names = joint_names

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    def command(self, q: FloatArray) -> None:
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (len(self._names),) or not np.all(np.isfinite(q)):
            raise LinkError(f"{self.side} hand command must be finite ({len(self._names)},) rad, got shape {q.shape}")
        self.robot.send("hand", {"side": self.side}, {"q": q})

    def read_joints(self) -> FloatArray:
        return np.array(self.robot.state().arrays["q"][self.index])

    def read_effort(self) -> FloatArray:
        return np.array(self.robot.state().arrays["effort"][self.index])


class RemoteCamera:
    """:class:`~typetele.devices.robot.Camera` streamed by a robot station (the newest frame, ``None`` before one)."""

    def __init__(self, robot: RemoteRobot, intrinsics: CameraIntrinsics) -> None:
        self.robot = robot
        self._intrinsics = intrinsics

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def read(self) -> RGBDFrame | None:  # type: ignore[override]
        return self.robot.camera_frame()
