"""The Kortex bridge: one Kinova Gen3 arm behind a small JSON-lines socket, run in its own Python.

Kinova's ``kortex_api`` wheel is not on PyPI and needs protobuf 3.20, which the main
environment cannot have, so this file runs under a separate virtual environment with
the wheel installed and imports nothing from TypeTele (the standard library only, and
``kortex_api`` lazily). :class:`~typetele.devices.kinova.client.KinovaArm` starts it
and speaks to it; the wire carries project units (m/s, rad/s, metres, wxyz) and this
file converts at the Kortex boundary (it keeps to Python 3.8, which older Kortex set-ups use):

* twists go out as ``Base.SendTwistCommand`` in the base frame, linear m/s and
  **angular deg/s**, with ``duration = 0`` (documented as not implemented), so the arm
  keeps the last twist until told otherwise: a watchdog calls ``Base.Stop()`` when no
  twist has come for ``watchdog_s``, and so does a lost client;
* the pose comes from ``BaseCyclic.RefreshFeedback().base.tool_pose_*`` (metres, and
  Euler angles in degrees, extrinsic X-Y-Z, ``R = Rz Ry Rx``; confirm once on the arm).

Run: ``<kortex-venv>/bin/python bridge.py --ip 192.168.1.10 --listen 127.0.0.1:0``; it
prints ``READY <host> <port>`` when it listens. ``--fake`` serves a simulated arm (the
test double of ``kortex_fake.py``) so the link can be tried without an arm.

Requests, one JSON object per line, each answered by one line with ``"ok"``:
``{"op": "hello"}``, ``{"op": "twist", "linear": [3], "angular": [3]}``, ``{"op": "pose"}``,
``{"op": "stop"}``, ``{"op": "estop"}``, ``{"op": "status"}``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

PROTOCOL_VERSION = 1
TCP_PORT, UDP_PORT = 10000, 10001

INSTALL_HINT = (
    "kortex_api is not installed for {python}. It is not on PyPI and needs protobuf 3.20: download "
    "kortex_api-2.6.0.post3-py3-none-any.whl from Kinova's artifactory (linked from the "
    "Kinovarobotics/Kinova-kortex2_Gen3_G3L README), then make a separate environment for the bridge: "
    "python3 -m venv kortex-venv && kortex-venv/bin/pip install protobuf==3.20.3 "
    "kortex_api-2.6.0.post3-py3-none-any.whl, and set the rig's arms.<side>.bridge_python to "
    "kortex-venv/bin/python"
)


class BridgeError(Exception):
    """A request the bridge refuses, or a Kortex call that failed; the message says which."""


# ---------------------------------------------------------------- rotations (no numpy here)
def quat_from_euler_xyz_deg(theta_x: float, theta_y: float, theta_z: float) -> list[float]:
    """Kortex tool orientation (extrinsic X-Y-Z Euler angles, deg; ``R = Rz Ry Rx``) -> quaternion wxyz."""
    hx, hy, hz = (math.radians(a) / 2.0 for a in (theta_x, theta_y, theta_z))
    cx, sx, cy, sy, cz, sz = math.cos(hx), math.sin(hx), math.cos(hy), math.sin(hy), math.cos(hz), math.sin(hz)
    w = cz * cy * cx + sz * sy * sx
    x = cz * cy * sx - sz * sy * cx
    y = cz * sy * cx + sz * cy * sx
    z = sz * cy * cx - cz * sy * sx
    return [w, x, y, z] if w >= 0 else [-w, -x, -y, -z]


def euler_xyz_deg_from_quat(q: list[float]) -> list[float]:
    """Inverse of :func:`quat_from_euler_xyz_deg` (theta_y in [-90, 90] deg)."""
    w, x, y, z = q
    sin_y = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    theta_x = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta_z = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return [math.degrees(theta_x), math.degrees(math.asin(sin_y)), math.degrees(theta_z)]


# ---------------------------------------------------------------- the arm side
class KortexBridge:
    """Project-unit requests -> Kortex calls, with the stop watchdog.

    Args:
        base: a ``BaseClient`` (or an object with its ``SendTwistCommand``, ``Stop``,
            ``ApplyEmergencyStop`` methods).
        base_cyclic: a ``BaseCyclicClient`` (``RefreshFeedback``).
        messages: the ``Base_pb2`` module (``TwistCommand``, ``CARTESIAN_REFERENCE_FRAME_BASE``).
        watchdog_s: no twist for this long while moving -> ``Stop()``, s.
        max_linear: twists faster than this are scaled down to it, m/s.
        max_angular: likewise for rotation, rad/s.
        clock: monotonic time, s.
    """

    def __init__(self, base: Any, base_cyclic: Any, messages: Any, *, watchdog_s: float = 0.2,
                 max_linear: float = 0.5, max_angular: float = math.radians(90.0),
                 clock: Callable[[], float] = time.monotonic) -> None:
        if watchdog_s <= 0:
            raise BridgeError(f"watchdog must be > 0 s, got {watchdog_s}")
        self.base, self.base_cyclic, self.messages = base, base_cyclic, messages
        self.watchdog_s = watchdog_s
        self.max_linear, self.max_angular = max_linear, max_angular
        self.clock = clock
        self.lock = threading.Lock()
        self.moving = False
        self.last_twist_at: float | None = None
        self.stops = 0
        self.last_stop_reason: str | None = None
        self.twists = 0
        self._watch_stop = threading.Event()
        self._watch_thread: threading.Thread | None = None

    def twist(self, linear: list[float], angular: list[float]) -> None:
        """Send a base-frame twist: ``linear`` (3,) m/s, ``angular`` (3,) rad/s (sent as deg/s)."""
        values = [float(v) for v in (*linear, *angular)] if len(linear) == 3 and len(angular) == 3 else []
        if len(values) != 6 or not all(math.isfinite(v) for v in values):
            self.stop("refused a bad twist")
            raise BridgeError(f"twist needs 3 + 3 finite numbers (m/s, rad/s), got {linear!r}, {angular!r}")
        lin, ang = values[:3], values[3:]
        lin = _cap(lin, self.max_linear)
        ang = _cap(ang, self.max_angular)
        command = self.messages.TwistCommand()
        command.reference_frame = self.messages.CARTESIAN_REFERENCE_FRAME_BASE
        command.duration = 0
        t = command.twist
        t.linear_x, t.linear_y, t.linear_z = lin
        t.angular_x, t.angular_y, t.angular_z = (math.degrees(a) for a in ang)
        with self.lock:
            try:
                self.base.SendTwistCommand(command)
            except Exception as exc:
                self._stop_locked(f"SendTwistCommand failed: {exc}")
                raise BridgeError(f"SendTwistCommand failed: {exc}") from exc
            self.moving = any(values)
            self.last_twist_at = self.clock()
            self.twists += 1

    def stop(self, reason: str) -> None:
        """``Base.Stop()`` now."""
        with self.lock:
            self._stop_locked(reason)

    def _stop_locked(self, reason: str) -> None:
        self.moving = False
        self.stops += 1
        self.last_stop_reason = reason
        try:
            self.base.Stop()
        except Exception as exc:
            print(f"bridge: Stop() failed after '{reason}': {exc}", file=sys.stderr, flush=True)
            raise BridgeError(f"Stop() failed: {exc}") from exc

    def estop(self) -> None:
        """``Base.ApplyEmergencyStop()`` (the arm must be cleared on its side to move again)."""
        with self.lock:
            self.moving = False
            self.stops += 1
            self.last_stop_reason = "emergency stop"
            self.base.ApplyEmergencyStop()

    def pose(self) -> dict[str, Any]:
        """Tool pose in the base frame: ``{"pos": [m], "quat": [wxyz], "fault_bank": [a, b]}``."""
        try:
            feedback = self.base_cyclic.RefreshFeedback()
        except Exception as exc:
            raise BridgeError(f"RefreshFeedback failed: {exc}") from exc
        b = feedback.base
        quat = quat_from_euler_xyz_deg(b.tool_pose_theta_x, b.tool_pose_theta_y, b.tool_pose_theta_z)
        return {"pos": [b.tool_pose_x, b.tool_pose_y, b.tool_pose_z], "quat": quat,
                "fault_bank": [int(getattr(b, "fault_bank_a", 0)), int(getattr(b, "fault_bank_b", 0))]}

    def check_watchdog(self, now: float | None = None) -> bool:
        """Stop the arm if it moves on a twist older than ``watchdog_s``; whether it did."""
        now = self.clock() if now is None else now
        with self.lock:
            if self.moving and self.last_twist_at is not None and now - self.last_twist_at > self.watchdog_s:
                self._stop_locked(f"watchdog: no twist for {now - self.last_twist_at:.3f} s")
                return True
        return False

    def status(self) -> dict[str, Any]:
        with self.lock:
            return {"moving": self.moving, "twists": self.twists, "stops": self.stops,
                    "last_stop_reason": self.last_stop_reason, "watchdog_s": self.watchdog_s}

    def start_watchdog(self) -> None:
        """Check the watchdog on a thread, four times per ``watchdog_s``."""
        if self._watch_thread is not None:
            return
        self._watch_stop.clear()

        def run() -> None:
            while not self._watch_stop.wait(self.watchdog_s / 4.0):
                try:
                    self.check_watchdog()
                except BridgeError as exc:
                    print(f"bridge: watchdog: {exc}", file=sys.stderr, flush=True)

        self._watch_thread = threading.Thread(target=run, name="kortex-watchdog", daemon=True)
        self._watch_thread.start()

    def close(self) -> None:
        """Stop the arm and the watchdog thread."""
        self._watch_stop.set()
        if self._watch_thread is not None:
            self._watch_thread.join(2.0)
            self._watch_thread = None
        with contextlib.suppress(BridgeError):
            self.stop("bridge closing")

    # ------------------------------------------------------------ requests
    def handle(self, request: Any) -> dict[str, Any]:
        """One request -> one reply (``{"ok": false, "error": ...}`` for anything refused)."""
        try:
            if not isinstance(request, dict):
                raise BridgeError("a request must be a JSON object with an 'op'")
            op = request.get("op")
            if op == "twist":
                self.twist(list(request.get("linear", ())), list(request.get("angular", ())))
                return {"ok": True}
            if op == "pose":
                return {"ok": True, **self.pose()}
            if op == "stop":
                self.stop(str(request.get("reason", "client asked")))
                return {"ok": True}
            if op == "estop":
                self.estop()
                return {"ok": True}
            if op == "status":
                return {"ok": True, **self.status()}
            if op == "hello":
                return {"ok": True, "protocol": PROTOCOL_VERSION, "watchdog_s": self.watchdog_s}
            raise BridgeError(f"unknown op {op!r}; valid: estop, hello, pose, status, stop, twist")
        except BridgeError as exc:
            return {"ok": False, "error": str(exc)}
        except Exception as exc:  # a Kortex exception in stop/estop: report, keep serving
            return {"ok": False, "error": f"{type(exc).__name__}: {exc}"}


def _cap(vector: list[float], limit: float) -> list[float]:
    norm = math.sqrt(sum(v * v for v in vector))
    return [v * limit / norm for v in vector] if norm > limit else vector


# ---------------------------------------------------------------- the socket side
def serve(bridge: KortexBridge, server: socket.socket, stop: threading.Event) -> None:
    """Answer one client at a time on ``server`` until ``stop``; a lost client stops the arm."""
    server.settimeout(0.2)
    while not stop.is_set():
        try:
            conn, _ = server.accept()
        except socket.timeout:  # noqa: UP041 - not yet TimeoutError on the Python 3.8 of a Kortex venv
            continue
        except OSError:
            return
        with conn:
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            _serve_client(bridge, conn, stop)
        if bridge.moving:
            with contextlib.suppress(BridgeError):
                bridge.stop("client disconnected")


def _serve_client(bridge: KortexBridge, conn: socket.socket, stop: threading.Event) -> None:
    conn.settimeout(0.2)
    buffer = b""
    while not stop.is_set():
        try:
            chunk = conn.recv(65536)
        except socket.timeout:  # noqa: UP041 - not yet TimeoutError on the Python 3.8 of a Kortex venv
            continue
        except OSError:
            return
        if not chunk:
            return
        buffer += chunk
        if len(buffer) > 1 << 20:
            return  # a client that never ends its line
        while b"\n" in buffer:
            line, buffer = buffer.split(b"\n", 1)
            if not line.strip():
                continue
            try:
                request = json.loads(line)
            except ValueError:
                reply: dict[str, Any] = {"ok": False, "error": "not a JSON line"}
            else:
                reply = bridge.handle(request)
            try:
                conn.sendall(json.dumps(reply).encode() + b"\n")
            except OSError:
                return


# ---------------------------------------------------------------- Kortex connection
def import_kortex() -> dict[str, Any]:
    """The ``kortex_api`` pieces the bridge uses, or :class:`BridgeError` with :data:`INSTALL_HINT`."""
    import collections
    import collections.abc

    # kortex_api 2.x still reaches for these old aliases (gone since Python 3.10)
    for name in ("MutableMapping", "MutableSequence", "Mapping", "Sequence"):
        if not hasattr(collections, name):
            setattr(collections, name, getattr(collections.abc, name))
    try:
        from kortex_api.autogen.client_stubs.BaseClientRpc import BaseClient
        from kortex_api.autogen.client_stubs.BaseCyclicClientRpc import BaseCyclicClient
        from kortex_api.autogen.messages import Base_pb2, Session_pb2
        from kortex_api.RouterClient import RouterClient, RouterClientSendOptions
        from kortex_api.SessionManager import SessionManager
        from kortex_api.TCPTransport import TCPTransport
        from kortex_api.UDPTransport import UDPTransport
    except ImportError as exc:
        raise BridgeError(INSTALL_HINT.format(python=sys.executable) + f" ({exc})") from exc
    return {"BaseClient": BaseClient, "BaseCyclicClient": BaseCyclicClient, "Base_pb2": Base_pb2,
            "Session_pb2": Session_pb2, "RouterClient": RouterClient, "SendOptions": RouterClientSendOptions,
            "SessionManager": SessionManager, "TCPTransport": TCPTransport, "UDPTransport": UDPTransport}


@contextlib.contextmanager
def kortex_connection(ip: str, username: str, password: str) -> Iterator[tuple[Any, Any, Any]]:
    """``(BaseClient, BaseCyclicClient, Base_pb2)`` on the arm at ``ip``, in single-level servoing."""
    k = import_kortex()
    routers, sessions, transports = [], [], []
    try:
        for port, transport_class in ((TCP_PORT, k["TCPTransport"]), (UDP_PORT, k["UDPTransport"])):
            transport = transport_class()
            router = k["RouterClient"](transport, k["RouterClient"].basicErrorCallback)
            transport.connect(ip, port)
            transports.append(transport)
            info = k["Session_pb2"].CreateSessionInfo()
            info.username, info.password = username, password
            info.session_inactivity_timeout = 10000  # ms
            info.connection_inactivity_timeout = 2000  # ms
            session = k["SessionManager"](router)
            session.CreateSession(info)
            sessions.append(session)
            routers.append(router)
        base = k["BaseClient"](routers[0])
        base_cyclic = k["BaseCyclicClient"](routers[1])
        mode = k["Base_pb2"].ServoingModeInformation()
        mode.servoing_mode = k["Base_pb2"].SINGLE_LEVEL_SERVOING
        base.SetServoingMode(mode)
        yield base, base_cyclic, k["Base_pb2"]
    finally:
        for session in sessions:
            options = k["SendOptions"]()
            options.timeout_ms = 1000
            with contextlib.suppress(Exception):
                session.CloseSession(options)
        for transport in transports:
            with contextlib.suppress(Exception):
                transport.disconnect()


def _fake_connection() -> contextlib.AbstractContextManager[tuple[Any, Any, Any]]:
    try:
        from typetele.devices.kinova import kortex_fake
    except ImportError:  # run as a script beside kortex_fake.py
        import kortex_fake  # type: ignore[no-redef]
    return contextlib.nullcontext(kortex_fake.fake_kortex())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Serve one Kinova Gen3 arm to TypeTele over a local socket.")
    parser.add_argument("--ip", default="192.168.1.10", help="the arm's address")
    parser.add_argument("--username", default="admin")
    parser.add_argument("--password", default="admin")
    parser.add_argument("--listen", default="127.0.0.1:0", help="HOST:PORT to listen on (port 0: any free one)")
    parser.add_argument("--watchdog", type=float, default=0.2, help="no twist for this long -> Stop(), s")
    parser.add_argument("--fake", action="store_true", help="serve a simulated arm (no kortex_api needed)")
    args = parser.parse_args(argv)
    host, _, port = args.listen.rpartition(":")
    try:
        connection = _fake_connection() if args.fake else kortex_connection(
            args.ip, args.username, args.password)
        with connection as (base, base_cyclic, messages):
            bridge = KortexBridge(base, base_cyclic, messages, watchdog_s=args.watchdog)
            server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            server.bind((host or "127.0.0.1", int(port or 0)))
            server.listen(1)
            bound_host, bound_port = server.getsockname()[:2]
            print(f"READY {bound_host} {bound_port}", flush=True)
            bridge.start_watchdog()
            stop = threading.Event()
            signal.signal(signal.SIGTERM, lambda *_: stop.set())  # a terminated bridge stops the arm first
            try:
                serve(bridge, server, stop)
            except KeyboardInterrupt:
                pass
            finally:
                stop.set()
                server.close()
                bridge.close()
    except BridgeError as exc:
        print(f"bridge: error: {exc}", file=sys.stderr, flush=True)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
