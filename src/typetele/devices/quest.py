"""Quest 3 controllers as wrist input, through a WebXR page this process serves (no app to build).

The operator opens ``http://HOST:PORT/`` in the Quest browser and presses *Enter
VR*; the page streams both controllers' grip poses and buttons over a WebSocket
(``/ws`` on the same port) at about 60 Hz. WebXR needs a secure context: either
forward the port over USB (``adb reverse tcp:8765 tcp:8765``, then open
``http://localhost:8765/``) or serve HTTPS with ``certfile``/``keyfile``.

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
identity orientation. A ``{"type": "hello", "version": 1}`` message is accepted and
ignored. Anything else counts as *foreign* (other type or version) or *malformed*
(bad JSON, shapes, numbers) and is skipped; nothing a client sends stops the server.
"""

from __future__ import annotations

import asyncio
import json
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from http import HTTPStatus
from importlib import resources
from typing import Any

import numpy as np

from typetele.devices.errors import DeviceError
from typetele.devices.robot import Pose
from typetele.devices.wrist_input import SIDES, Buttons, Clutch, WristFrame, WristStatus

PROTOCOL_VERSION = 1
MESSAGE_TYPE = "xr_frame"
SEND_HZ = 60
#: Rotation from the WebXR local-floor frame (y up, -z forward) to the world frame (z up, x forward).
WORLD_R_XR = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
MAX_MESSAGE_BYTES = 16_384
_STATIC = {"/": ("index.html", "text/html; charset=utf-8"), "/index.html": ("index.html", "text/html; charset=utf-8"),
           "/app.js": ("app.js", "text/javascript; charset=utf-8")}


def protocol_description() -> dict[str, Any]:
    """What ``/protocol.json`` serves to the page."""
    return {"version": PROTOCOL_VERSION, "type": MESSAGE_TYPE, "send_hz": SEND_HZ, "ws_path": "/ws",
            "sides": list(SIDES), "quat_order": "xyzw", "reference_space": "local-floor"}


class MessageError(ValueError):
    """A message that is not valid protocol; ``foreign`` when it is simply another protocol."""

    def __init__(self, problem: str, *, foreign: bool = False) -> None:
        super().__init__(problem)
        self.foreign = foreign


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


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MessageError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _vector(value: Any, n: int, name: str) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        raise MessageError(f"{name} must be a list of {n} numbers")
    return [_number(v, name) for v in value]


def _buttons(value: Any, side: str) -> Buttons:
    if value is None:
        return Buttons()
    if not isinstance(value, dict):
        raise MessageError(f"hands.{side}.buttons must be an object")
    trigger = _number(value.get("trigger", 0.0), "trigger")
    grip = _number(value.get("grip", 0.0), "grip")
    if not (0.0 <= trigger <= 1.0 and 0.0 <= grip <= 1.0):
        raise MessageError("trigger and grip must be in [0, 1]")
    stick = _vector(value.get("thumbstick", [0.0, 0.0]), 2, "thumbstick")
    return Buttons(trigger=trigger, grip=grip, a=bool(value.get("a", False)), b=bool(value.get("b", False)),
                   thumbstick=(stick[0], stick[1]))


def parse_message(text: str | bytes) -> tuple[dict[str, Pose | None], dict[str, Buttons], float] | None:
    """Poses (world, wxyz), buttons and client time of one message; ``None`` for a ``hello``.

    Raises:
        MessageError: with ``foreign`` set for another protocol, unset for a malformed message.
    """
    if isinstance(text, bytes):
        raise MessageError("binary messages are not part of the protocol")
    try:
        msg = json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        raise MessageError("not JSON") from None
    if not isinstance(msg, dict) or "type" not in msg:
        raise MessageError("not a typetele message (no 'type')", foreign=True)
    if msg.get("version") != PROTOCOL_VERSION:
        raise MessageError(f"protocol version {msg.get('version')!r}, expected {PROTOCOL_VERSION}", foreign=True)
    if msg["type"] == "hello":
        return None
    if msg["type"] != MESSAGE_TYPE:
        raise MessageError(f"message type {msg['type']!r}", foreign=True)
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
        pos = _vector(hand.get("pos"), 3, f"hands.{side}.pos")
        quat = _vector(hand.get("quat"), 4, f"hands.{side}.quat")
        if abs(math.sqrt(sum(q * q for q in quat)) - 1.0) > 1e-2:
            raise MessageError(f"hands.{side}.quat must be a unit quaternion (xyzw)")
        poses[side] = xr_to_world(pos, quat)
        buttons[side] = _buttons(hand.get("buttons"), side)
    return poses, buttons, _number(msg.get("t", 0.0), "t")


@dataclass(frozen=True, kw_only=True)
class QuestConfig:
    """Where to serve, and how to read the stream.

    Attributes:
        host: interface to bind; 127.0.0.1 by default (use 0.0.0.0 or the PC's LAN address for a headset).
        port: TCP port of the page and the WebSocket; 0 picks a free one (see ``QuestWristInput.port``).
        stale_after_s: a sample older than this is stale.
        certfile, keyfile: serve HTTPS/WSS (a secure context for WebXR without adb).
        clutch: apply the grip clutch (targets from ``home``); off: raw controller poses.
    """

    host: str = "127.0.0.1"
    port: int = 8765
    stale_after_s: float = 0.2
    certfile: str | None = None
    keyfile: str | None = None
    clutch: bool = True


class QuestWristInput:
    """A :class:`~typetele.devices.wrist_input.WristInput` fed by the WebXR page; owns a server thread.

    Args:
        config: host, port, timeout, TLS, clutch.
        home: start targets per hand for the clutch (default: identity poses).
        clock: monotonic s; receive times and staleness use it.
    """

    def __init__(
        self,
        config: QuestConfig | None = None,
        *,
        home: Mapping[str, Pose] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config or QuestConfig()
        self.clock = clock
        self.clutch = Clutch(home or dict.fromkeys(SIDES, Pose.identity()))
        self._lock = threading.Lock()
        self._raw: WristFrame | None = None
        self._latest: WristFrame | None = None
        self._received_at: float | None = None
        self._frames = self._malformed = self._foreign = self._clients = 0
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop_event: asyncio.Event | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.port: int | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self, timeout: float = 5.0) -> None:
        """Serve the page and the WebSocket; returns once listening (``self.port`` is then set)."""
        if self._thread is not None:
            return
        self._ready.clear()
        self._error = None
        self._thread = threading.Thread(target=self._run, name="typetele-quest", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout) or self._error is not None:
            self.stop()
            raise DeviceError(f"Quest server could not listen on {self.config.host}:{self.config.port}: "
                              f"{self._error or 'timed out'}")

    def stop(self, timeout: float = 2.0) -> None:
        loop, event = self._loop, self._stop_event
        if loop is not None and event is not None and loop.is_running():
            loop.call_soon_threadsafe(event.set)
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def url(self) -> str:
        scheme = "https" if self.config.certfile else "http"
        return f"{scheme}://{self.config.host}:{self.port}/"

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

    def status(self) -> WristStatus:
        with self._lock:
            age = None if self._received_at is None else self.clock() - self._received_at
            return WristStatus(frames=self._frames, malformed=self._malformed, foreign=self._foreign,
                               clients=self._clients, age_s=age,
                               stale=age is None or age > self.config.stale_after_s)

    # ------------------------------------------------------------------ message handling
    def handle_text(self, text: str | bytes) -> None:
        """Count and apply one client message (the server calls this; tests may too)."""
        try:
            parsed = parse_message(text)
        except MessageError as exc:
            with self._lock:
                if exc.foreign:
                    self._foreign += 1
                else:
                    self._malformed += 1
            return
        if parsed is None:
            return
        poses, buttons, _client_t = parsed
        now = self.clock()
        raw = WristFrame(poses["left"], poses["right"], buttons, timestamp=now)
        with self._lock:
            if self.config.clutch:
                targets = {s: self.clutch.update(s, poses[s], buttons[s].grip if s in buttons else 0.0)
                           for s in SIDES}
                frame = WristFrame(targets["left"], targets["right"], buttons, timestamp=now)
            else:
                frame = raw
            self._raw, self._latest, self._received_at = raw, frame, now
            self._frames += 1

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
                         max_size=MAX_MESSAGE_BYTES, ssl=ssl_context) as server:
            self.port = server.sockets[0].getsockname()[1] if server.sockets else self.config.port
            self._ready.set()
            await self._stop_event.wait()

    def _http(self, connection: Any, request: Any) -> Any:
        """Serve the page and ``/protocol.json``; let ``/ws`` through to the WebSocket handshake."""
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        path = request.path.split("?", 1)[0]
        if path == "/ws":
            return None
        if path == "/protocol.json":
            body, kind = json.dumps(protocol_description()).encode(), "application/json"
        elif path in _STATIC:
            name, kind = _STATIC[path]
            body = resources.files("typetele.devices").joinpath("webxr", name).read_bytes()
        else:
            return connection.respond(HTTPStatus.NOT_FOUND, "not found\n")
        headers = Headers([("Content-Type", kind), ("Content-Length", str(len(body))), ("Cache-Control", "no-store")])
        return Response(HTTPStatus.OK.value, "OK", headers, body)

    async def _client(self, websocket: Any) -> None:
        from websockets.exceptions import ConnectionClosed

        with self._lock:
            self._clients += 1
        try:
            async for message in websocket:
                self.handle_text(message)
        except ConnectionClosed as exc:  # ends that client only; an oversized message (1009) counts as malformed
            if exc.sent is not None and exc.sent.code == 1009:
                with self._lock:
                    self._malformed += 1
        finally:
            with self._lock:
                self._clients -= 1
