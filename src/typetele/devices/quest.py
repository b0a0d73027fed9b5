"""Quest 3 controllers as wrist input, through a WebXR page this process serves (no app to build).

The operator opens the URL the server gives (:attr:`QuestWristInput.url`,
``http://HOST:PORT/?token=...``) in the Quest browser and presses *Enter VR*; the page
streams both controllers' grip poses and buttons over a WebSocket (``/ws`` on the same
port, with the page's token) at about 60 Hz. WebXR needs a secure context: either
forward the port over USB (``adb reverse tcp:8765 tcp:8765``, then open
``http://localhost:8765/?token=...``) or serve HTTPS with ``certfile``/``keyfile``.
Who may connect (the page's own origin, this session's token, one driver at a time)
is :mod:`typetele.devices.quest_access`.

Wire protocol, version :data:`PROTOCOL_VERSION` (this module is its one source of
truth; the page reads ``/protocol.json``)::

    {"type": "xr_frame", "version": 1, "t": <client s>, "seq": <int>,
     "hands": {"left":  {"pos": [x, y, z], "quat": [x, y, z, w],
                         "buttons": {"trigger": 0..1, "grip": 0..1, "a": bool, "b": bool,
                                     "thumbstick": [x, y]}} | null,
               "right": ... }}

``pos`` (m) and ``quat`` (xyzw, as WebXR's ``XRRigidTransform`` gives it) are the
``gripSpace`` pose in the ``local-floor`` reference space: y up, -z forward, x right.
At this boundary they become the project's conventions: wxyz quaternions, and the
world frame z up, x forward, y left, via the proper rotation :data:`WORLD_R_XR`
(x_w = -z_xr, y_w = -x_xr, z_w = y_xr). The controller's own axes are relabelled the
same way (``R q R^T``), so a controller held level and pointing forward reads as the
identity orientation. A ``{"type": "hello", "version": 1}`` message (optionally with
``"token"``) is accepted and ignored.

Whatever a client sends is counted by kind (:data:`COUNTER_KINDS`) and, unless it is
a valid frame, dropped; nothing a client sends closes its connection (except a frame
over :data:`MAX_FRAME_BYTES`, which the WebSocket layer closes with 1009) or stops the
server. Bounds: a message of at most :data:`MAX_MESSAGE_BYTES`; integers of at most
:data:`MAX_INT_DIGITS` digits; finite numbers only (no ``NaN``, ``Infinity``,
``1e400``); positions within :data:`MAX_POSITION_M` of the reference-space origin;
unit quaternions; buttons in range; and no hand moving faster than
:data:`MAX_HAND_SPEED_M_S` (or turning faster than :data:`MAX_HAND_TURN_RAD_S`) since
its last accepted pose, with :data:`JUMP_SLACK_M` / :data:`JUMP_SLACK_RAD` for
messages that arrive bunched by the network.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from http import HTTPStatus
from importlib import resources
from typing import Any
from urllib.parse import quote

import numpy as np

from typetele.devices.errors import DeviceError
from typetele.devices.quest_access import (
    TOKEN_PARAM,
    is_loopback_host,
    origin_refusal,
    query_token,
    require_token,
    session_token,
    token_matches,
)
from typetele.devices.robot import Pose
from typetele.devices.wrist_input import SIDES, Buttons, Clutch, WristFrame, WristStatus

PROTOCOL_VERSION = 1
MESSAGE_TYPE = "xr_frame"
SEND_HZ = 60
#: Rotation from the WebXR local-floor frame (y up, -z forward) to the world frame (z up, x forward).
WORLD_R_XR = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: Longest message parsed (bytes of UTF-8); longer ones are counted ``oversized`` and dropped.
MAX_MESSAGE_BYTES = 16_384
#: Longest WebSocket message the connection accepts at all; beyond it the connection closes (1009).
MAX_FRAME_BYTES = 1_048_576
#: Most digits an integer literal may have (a ``seq`` at 60 Hz needs 10 for five years).
MAX_INT_DIGITS = 15
#: Largest plausible |coordinate| of a controller in the local-floor space, m.
MAX_POSITION_M = 10.0
#: Largest plausible hand speed between two accepted poses, m/s, and the slack for bunched messages, m.
MAX_HAND_SPEED_M_S = 5.0
JUMP_SLACK_M = 0.05
#: Largest plausible hand rotation rate, rad/s, and its slack, rad.
MAX_HAND_TURN_RAD_S = 30.0
JUMP_SLACK_RAD = 0.35
#: Seconds a connection without a token in its URL has to send a ``hello`` carrying one.
AUTH_TIMEOUT_S = 5.0
#: WebSocket keep-alive: a driver that stops answering frees the slot within about their sum, s.
PING_INTERVAL_S, PING_TIMEOUT_S = 2.0, 5.0
#: Seconds a closing connection (or a client holding a refused one open) may delay ``stop()``.
CLOSE_TIMEOUT_S = 1.0
#: WebSocket close code for policy violations (RFC 6455, 7.4.1).
POLICY_VIOLATION = 1008
#: What the server counts; ``dropped`` (derived) is the sum of the kinds of messages it skipped.
COUNTER_KINDS = ("messages", "frames", "hello", "foreign", "malformed", "huge_number", "non_finite",
                 "out_of_range", "jump", "oversized", "connections", "refused_origin", "refused_token",
                 "refused_busy")
DROPPED_KINDS = ("foreign", "malformed", "huge_number", "non_finite", "out_of_range", "jump", "oversized")
_STATIC = {"/": ("index.html", "text/html; charset=utf-8"), "/index.html": ("index.html", "text/html; charset=utf-8"),
           "/app.js": ("app.js", "text/javascript; charset=utf-8")}
log = logging.getLogger(__name__)


class _OneLine(logging.Filter):
    """Logs a client's failed handshake or connection as one line (what went wrong), not a traceback."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and record.exc_info[1] is not None:
            record.msg, record.args = f"{record.getMessage()}: {record.exc_info[1]!r}", ()
            record.exc_info, record.exc_text = None, None
            record.levelno, record.levelname = logging.WARNING, "WARNING"
        return True


ws_log = logging.getLogger(f"{__name__}.websocket")
ws_log.addFilter(_OneLine())


def protocol_description() -> dict[str, Any]:
    """What ``/protocol.json`` serves to the page."""
    return {"version": PROTOCOL_VERSION, "type": MESSAGE_TYPE, "send_hz": SEND_HZ, "ws_path": "/ws",
            "token_param": TOKEN_PARAM, "sides": list(SIDES), "quat_order": "xyzw",
            "reference_space": "local-floor"}


class MessageError(ValueError):
    """A message that is not valid protocol.

    Attributes:
        kind: the counter it goes to, one of :data:`DROPPED_KINDS`.
        foreign: it is simply another protocol (``kind == "foreign"``).
    """

    def __init__(self, problem: str, *, foreign: bool = False, kind: str | None = None) -> None:
        super().__init__(problem)
        self.kind = kind or ("foreign" if foreign else "malformed")
        self.foreign = self.kind == "foreign"


def xr_to_world(pos_xr: Any, quat_xyzw: Any) -> Pose:
    """The world-frame pose (wxyz) of a WebXR pose: position (3,) m and orientation (4,) xyzw."""
    from typetele.control.rotations import quat_from_matrix, quat_to_matrix

    pos = WORLD_R_XR @ np.asarray(pos_xr, dtype=np.float64)
    x, y, z, w = np.asarray(quat_xyzw, dtype=np.float64)
    rot = WORLD_R_XR @ quat_to_matrix(np.array([w, x, y, z]) / math.sqrt(w * w + x * x + y * y + z * z))
    return Pose(pos, quat_from_matrix(rot @ WORLD_R_XR.T))


def make_message(
    hands: Mapping[str, tuple[Any, Any, Mapping[str, Any]] | None], *, t: float = 0.0, seq: int = 0
) -> dict[str, Any]:
    """A protocol message: ``hands[side] = (pos_xr (3,), quat_xyzw (4,), buttons)`` or ``None``."""
    body: dict[str, Any] = {}
    for side in SIDES:
        hand = hands.get(side)
        body[side] = None if hand is None else {"pos": [float(v) for v in hand[0]],
                                                "quat": [float(v) for v in hand[1]], "buttons": dict(hand[2])}
    return {"type": MESSAGE_TYPE, "version": PROTOCOL_VERSION, "t": float(t), "seq": int(seq), "hands": body}


# ---------------------------------------------------------------- bounded parsing
def _bounded_int(literal: str) -> int:
    if len(literal.lstrip("-")) > MAX_INT_DIGITS:
        raise MessageError(f"an integer of {len(literal.lstrip('-'))} digits (at most {MAX_INT_DIGITS})",
                           kind="huge_number")
    return int(literal)


def _finite_float(literal: str) -> float:
    value = float(literal)
    if not math.isfinite(value):
        raise MessageError(f"the number {literal[:32]!r} is not finite", kind="non_finite")
    return value


def _no_constant(name: str) -> float:
    raise MessageError(f"{name} is not a finite number", kind="non_finite")


def load_json(text: str | bytes) -> Any:
    """One message's JSON, bounded: size, integer digits, finite numbers only.

    Raises:
        MessageError: ``oversized``, ``huge_number``, ``non_finite`` or ``malformed`` (not JSON, too deep, binary).
    """
    if isinstance(text, (bytes, bytearray, memoryview)):
        raise MessageError("binary messages are not part of the protocol")
    if len(text) > MAX_MESSAGE_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_MESSAGE_BYTES:
        raise MessageError(f"a message over {MAX_MESSAGE_BYTES} bytes", kind="oversized")
    try:
        return json.loads(text, parse_int=_bounded_int, parse_float=_finite_float, parse_constant=_no_constant)
    except MessageError:
        raise
    except (ValueError, RecursionError):  # JSONDecodeError is a ValueError
        raise MessageError("not JSON (or nested too deeply)") from None


def _number(value: Any, name: str, low: float = -math.inf, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError(f"{name} must be a number, got {type(value).__name__}")
    number = float(value)  # ints are bounded by the parser, so this cannot overflow
    if not math.isfinite(number):
        raise MessageError(f"{name} must be finite", kind="non_finite")
    if not low <= number <= high:
        raise MessageError(f"{name} = {number:g} is outside [{low:g}, {high:g}]", kind="out_of_range")
    return number


def _vector(value: Any, n: int, name: str, low: float = -math.inf, high: float = math.inf) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        raise MessageError(f"{name} must be a list of {n} numbers")
    return [_number(v, name, low, high) for v in value]


def _flag(value: Any, name: str) -> bool:
    if not isinstance(value, bool):
        raise MessageError(f"{name} must be true or false")
    return value


def _buttons(value: Any, side: str) -> Buttons:
    if value is None:
        return Buttons()
    if not isinstance(value, dict):
        raise MessageError(f"hands.{side}.buttons must be an object")
    stick = _vector(value.get("thumbstick", [0.0, 0.0]), 2, f"hands.{side}.buttons.thumbstick", -1.0, 1.0)
    return Buttons(trigger=_number(value.get("trigger", 0.0), f"hands.{side}.buttons.trigger", 0.0, 1.0),
                   grip=_number(value.get("grip", 0.0), f"hands.{side}.buttons.grip", 0.0, 1.0),
                   a=_flag(value.get("a", False), f"hands.{side}.buttons.a"),
                   b=_flag(value.get("b", False), f"hands.{side}.buttons.b"), thumbstick=(stick[0], stick[1]))


def _kind_of(msg: Any) -> str:
    """The message's ``type`` once it is known to be this protocol's version."""
    if not isinstance(msg, dict) or "type" not in msg:
        raise MessageError("not a typetele message (no 'type')", foreign=True)
    version = msg.get("version")
    if isinstance(version, bool) or version != PROTOCOL_VERSION:
        raise MessageError(f"protocol version {version!r}, expected {PROTOCOL_VERSION}", foreign=True)
    if msg["type"] not in ("hello", MESSAGE_TYPE):
        raise MessageError(f"message type {msg['type']!r}", foreign=True)
    return msg["type"]


def parse_message(text: str | bytes) -> tuple[dict[str, Pose | None], dict[str, Buttons], float] | None:
    """Poses (world, wxyz), buttons and client time of one message; ``None`` for a ``hello``.

    Raises:
        MessageError: its ``kind`` says why (another protocol, malformed, a huge or non-finite number,
            a value out of range, oversized).
    """
    msg = load_json(text)
    if _kind_of(msg) == "hello":
        return None
    hands = msg.get("hands")
    if not isinstance(hands, dict):
        raise MessageError("'hands' must be an object with 'left' and 'right'")
    poses: dict[str, Pose | None] = {}
    buttons: dict[str, Buttons] = {}
    for side in SIDES:
        hand = hands.get(side)
        if hand is None:
            poses[side] = None
            continue
        if not isinstance(hand, dict):
            raise MessageError(f"hands.{side} must be an object or null")
        pos = _vector(hand.get("pos"), 3, f"hands.{side}.pos", -MAX_POSITION_M, MAX_POSITION_M)
        quat = _vector(hand.get("quat"), 4, f"hands.{side}.quat", -1.01, 1.01)
        if abs(math.sqrt(sum(q * q for q in quat)) - 1.0) > 1e-2:
            raise MessageError(f"hands.{side}.quat must be a unit quaternion (xyzw)", kind="out_of_range")
        poses[side] = xr_to_world(pos, quat)
        buttons[side] = _buttons(hand.get("buttons"), side)
    return poses, buttons, _number(msg.get("t", 0.0), "t")


def hello_token(text: str | bytes) -> str | None:
    """The ``token`` of a ``hello`` message, ``None`` for anything else (never raises)."""
    try:
        msg = load_json(text)
        if _kind_of(msg) == "hello" and isinstance(msg.get(TOKEN_PARAM), str):
            return msg[TOKEN_PARAM]
    except MessageError:
        pass
    return None


def _implausible_jump(last: tuple[Pose, float] | None, pose: Pose, now: float) -> str | None:
    """Why ``pose`` at ``now`` cannot follow the last accepted ``(pose, time)`` of that hand, or ``None``."""
    if last is None:
        return None
    previous, then = last
    dt = max(now - then, 0.0)
    distance = float(np.linalg.norm(pose.pos - previous.pos))
    if distance > MAX_HAND_SPEED_M_S * dt + JUMP_SLACK_M:
        return f"moved {distance:.3f} m in {dt:.3f} s"
    angle = 2.0 * math.acos(min(1.0, abs(float(pose.quat @ previous.quat))))
    if angle > MAX_HAND_TURN_RAD_S * dt + JUMP_SLACK_RAD:
        return f"turned {angle:.2f} rad in {dt:.3f} s"
    return None


@dataclass(frozen=True, kw_only=True)
class QuestConfig:
    """Where to serve, who may connect, and how to read the stream.

    Attributes:
        host: interface to bind; 127.0.0.1 by default (use 0.0.0.0 or the PC's LAN address for a headset,
            which then needs ``token``).
        port: TCP port of the page and the WebSocket; 0 picks a free one (see ``QuestWristInput.port``).
        stale_after_s: a sample older than this is stale.
        certfile, keyfile: serve HTTPS/WSS (a secure context for WebXR without adb).
        clutch: apply the grip clutch (targets from ``home``); off: raw controller poses.
        token: the session token clients must present; ``None``: a new random one per session on a
            loopback bind (a non-loopback bind refuses to start without one).
    """

    host: str = "127.0.0.1"
    port: int = 8765
    stale_after_s: float = 0.2
    certfile: str | None = None
    keyfile: str | None = None
    clutch: bool = True
    token: str | None = None


class QuestWristInput:
    """A :class:`~typetele.devices.wrist_input.WristInput` fed by the WebXR page; owns a server thread.

    Args:
        config: host, port, timeout, TLS, clutch, token.
        token: a fixed session token (overrides ``config.token``; for scripted use).
        home: start targets per hand for the clutch (default: identity poses).
        clock: monotonic s; receive times, staleness and the jump check use it.
    """

    def __init__(
        self,
        config: QuestConfig | None = None,
        *,
        token: str | None = None,
        home: Mapping[str, Pose] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config or QuestConfig()
        self.clock = clock
        #: The session token (``None`` only for a non-loopback bind without one, which cannot start).
        self.token = session_token(self.config.host, token or self.config.token)
        self.clutch = Clutch(home or dict.fromkeys(SIDES, Pose.identity()))
        self._lock = threading.Lock()
        self._raw: WristFrame | None = None
        self._latest: WristFrame | None = None
        self._received_at: float | None = None
        self._last_pose: dict[str, tuple[Pose, float] | None] = dict.fromkeys(SIDES)
        self._counts = dict.fromkeys(COUNTER_KINDS, 0)
        self._clients = 0
        self._driver: Any = None  # the connection that drives now (event-loop thread only)
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop_event: asyncio.Event | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.port: int | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self, timeout: float = 5.0) -> None:
        """Serve the page and the WebSocket; returns once listening (``self.port`` is then set).

        Raises:
            QuestAccessError: a non-loopback ``host`` without a token.
            DeviceError: the port cannot be bound.
        """
        if self._thread is not None:
            return
        require_token(self.config.host, self.token)
        self._ready.clear()
        self._error = None
        self._thread = threading.Thread(target=self._run, name="typetele-quest", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout) or self._error is not None:
            self.stop()
            raise DeviceError(f"Quest server could not listen on {self.config.host}:{self.config.port}: "
                              f"{self._error or 'timed out'}")
        log.info("Quest wrist input: open %s in the headset browser", self.url)

    def stop(self, timeout: float = 2.0) -> None:
        loop, event = self._loop, self._stop_event
        if loop is not None and event is not None and loop.is_running():
            loop.call_soon_threadsafe(event.set)
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def _authority(self) -> str:
        host = self.config.host or "0.0.0.0"
        host = f"[{host}]" if ":" in host else host
        return f"{host}:{self.port if self.port is not None else self.config.port}"

    @property
    def url(self) -> str:
        """The page's URL with this session's token: what the operator opens in the headset."""
        scheme = "https" if self.config.certfile else "http"
        return f"{scheme}://{self._authority()}/?{TOKEN_PARAM}={quote(self.token or '', safe='')}"

    @property
    def ws_url(self) -> str:
        """The WebSocket's URL with this session's token (what the page connects to)."""
        scheme = "wss" if self.config.certfile else "ws"
        return f"{scheme}://{self._authority()}/ws?{TOKEN_PARAM}={quote(self.token or '', safe='')}"

    # ------------------------------------------------------------------ readers
    def latest(self) -> WristFrame | None:
        """Newest targets (clutched, unless ``clutch=False``), with ``stale`` set when older than the timeout."""
        with self._lock:
            frame, at = self._latest, self._received_at
        if frame is None or at is None:
            return None
        stale = self.clock() - at > self.config.stale_after_s
        return WristFrame(frame.left, frame.right, frame.buttons, timestamp=frame.timestamp, stale=stale)

    def latest_raw(self) -> WristFrame | None:
        """Newest controller poses in the world frame, before the clutch."""
        with self._lock:
            return self._raw

    @property
    def counters(self) -> dict[str, int]:
        """Counts per kind (:data:`COUNTER_KINDS`) since construction, plus ``dropped`` (their skipped sum).

        ``messages`` counts every message of an admitted client; each is then one of ``frames``,
        ``hello`` or a dropped kind. ``connections`` counts admitted clients, ``refused_*`` the refused
        ones (foreign origin, missing or wrong token, another client driving).
        """
        with self._lock:
            counts = dict(self._counts)
        counts["dropped"] = sum(counts[k] for k in DROPPED_KINDS)
        return counts

    def status(self) -> WristStatus:
        """Health; ``malformed`` is every skipped message that is not ``foreign`` (see :attr:`counters`)."""
        counts = self.counters
        with self._lock:
            age = None if self._received_at is None else self.clock() - self._received_at
            clients = self._clients
        return WristStatus(frames=counts["frames"], malformed=counts["dropped"] - counts["foreign"],
                           foreign=counts["foreign"], clients=clients, age_s=age,
                           stale=age is None or age > self.config.stale_after_s)

    def _count(self, kind: str) -> None:
        with self._lock:
            self._counts[kind] += 1

    # ------------------------------------------------------------------ message handling
    def handle_text(self, text: str | bytes) -> None:
        """Count and apply one client message (the server calls this; tests may too). Never raises."""
        try:
            kind = self._apply(text)
        except MessageError as exc:
            kind = exc.kind
        except Exception as exc:  # a bug here must not close the connection: count, say, go on
            log.warning("Quest message dropped by an internal error: %r", exc)
            kind = "malformed"
        with self._lock:
            self._counts["messages"] += 1
            self._counts[kind] += 1

    def _apply(self, text: str | bytes) -> str:
        """Parse, check against the last accepted poses, clutch and publish; returns the counter kind."""
        parsed = parse_message(text)
        if parsed is None:
            return "hello"
        poses, buttons, _client_t = parsed
        now = self.clock()
        with self._lock:
            for side in SIDES:
                pose = poses[side]
                problem = None if pose is None else _implausible_jump(self._last_pose[side], pose, now)
                if problem is not None:
                    raise MessageError(f"hands.{side}: {problem}", kind="jump")
            for side in SIDES:
                if poses[side] is not None:
                    self._last_pose[side] = (poses[side], now)
            raw = WristFrame(poses["left"], poses["right"], buttons, timestamp=now)
            if self.config.clutch:
                targets = {s: self.clutch.update(s, poses[s], buttons[s].grip if s in buttons else 0.0)
                           for s in SIDES}
                frame = WristFrame(targets["left"], targets["right"], buttons, timestamp=now)
            else:
                frame = raw
            self._raw, self._latest, self._received_at = raw, frame, now
        return "frames"

    # ------------------------------------------------------------------ server
    def _run(self) -> None:
        try:
            asyncio.run(self._serve())
        except BaseException as exc:  # reported by start()
            self._error = exc
            self._ready.set()

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._stop_event = asyncio.Event()
        ssl_context = None
        if self.config.certfile:
            import ssl

            ssl_context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
            ssl_context.load_cert_chain(self.config.certfile, self.config.keyfile)
        async with serve(self._client, self.config.host, self.config.port, process_request=self._http,
                         max_size=MAX_FRAME_BYTES, ssl=ssl_context, ping_interval=PING_INTERVAL_S,
                         ping_timeout=PING_TIMEOUT_S, close_timeout=CLOSE_TIMEOUT_S, logger=ws_log) as server:
            self.port = server.sockets[0].getsockname()[1] if server.sockets else self.config.port
            self._ready.set()
            await self._stop_event.wait()

    def _driving(self) -> bool:
        """Another client drives now (its connection is still open)."""
        from websockets.protocol import State

        return self._driver is not None and self._driver.state is State.OPEN

    def _handshake_refusal(self, request: Any) -> tuple[str, str] | None:
        """``(counter, reason)`` when a ``/ws`` handshake is refused, ``None`` to let it through."""
        origins, hosts = request.headers.get_all("Origin"), request.headers.get_all("Host")
        if len(origins) > 1 or len(hosts) > 1:
            return "refused_origin", "more than one Origin or Host header"
        scheme = "https" if self.config.certfile else "http"
        problem = origin_refusal(origins[0] if origins else None, hosts[0] if hosts else None, scheme=scheme,
                                 loopback=is_loopback_host(self.config.host))
        if problem is not None:
            return "refused_origin", problem
        given = query_token(request.path)
        if given is None:
            return None  # the token may still come in a first hello (see _authenticated)
        if not token_matches(self.token or "", given):
            return "refused_token", "wrong token"
        if self._driving():
            return "refused_busy", "another client is driving"
        return None

    def _http(self, connection: Any, request: Any) -> Any:
        """Serve the page and ``/protocol.json``; let an admissible ``/ws`` through to the WebSocket handshake."""
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        path = request.path.split("?", 1)[0]
        upgrade = "websocket" in ",".join(request.headers.get_all("Upgrade")).lower()
        if path == "/ws" or upgrade:  # the socket lives at /ws; an upgrade elsewhere is treated alike
            refusal = self._handshake_refusal(request)
            if refusal is None:
                return None
            self._count(refusal[0])
            return connection.respond(HTTPStatus.FORBIDDEN, f"refused: {refusal[1]}\n")
        if path == "/protocol.json":
            body, kind = json.dumps(protocol_description()).encode(), "application/json"
        elif path in _STATIC:
            name, kind = _STATIC[path]
            body = resources.files("typetele.devices").joinpath("webxr", name).read_bytes()
        else:
            return connection.respond(HTTPStatus.NOT_FOUND, "not found\n")
        headers = Headers([("Content-Type", kind), ("Content-Length", str(len(body))), ("Cache-Control", "no-store")])
        return Response(HTTPStatus.OK.value, "OK", headers, body)

    async def _authenticated(self, websocket: Any) -> bool:
        """Whether the client presented the token: in its URL (checked at the handshake) or a first ``hello``."""
        if query_token(websocket.request.path) is not None:
            return True
        try:
            first = await asyncio.wait_for(websocket.recv(), AUTH_TIMEOUT_S)
        except Exception:  # timed out or gone: either way not admitted
            first = None
        if first is not None and token_matches(self.token or "", hello_token(first)):
            return True
        self._count("refused_token")
        await websocket.close(POLICY_VIOLATION, "missing or wrong token")
        return False

    async def _client(self, websocket: Any) -> None:
        from websockets.exceptions import ConnectionClosed

        if not await self._authenticated(websocket):
            return
        if self._driving():
            self._count("refused_busy")
            await websocket.close(POLICY_VIOLATION, "another client is driving")
            return
        self._driver = websocket
        with self._lock:
            self._clients += 1
            self._counts["connections"] += 1
        try:
            async for message in websocket:
                self.handle_text(message)
        except ConnectionClosed as exc:  # ends that client only; a message over MAX_FRAME_BYTES closes it (1009)
            if exc.sent is not None and exc.sent.code == 1009:
                with self._lock:
                    self._counts["messages"] += 1
                    self._counts["oversized"] += 1
        finally:
            if self._driver is websocket:
                self._driver = None
            with self._lock:
                self._clients -= 1
