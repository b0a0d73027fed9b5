"""The Kinova Gen3 as an :class:`~typetele.devices.robot.ArmDriver`: a client of the Kortex bridge process.

The bridge (:mod:`typetele.devices.kinova.bridge`) runs in its own Python with
``kortex_api``; this side speaks to it through a :class:`BridgeTransport`, which any
request/reply link can implement (here: JSON lines over a local TCP socket). The
bridge converts units at the Kortex boundary and stops the arm by itself when twists
stop coming or this client goes away.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from typetele.devices.errors import DeviceError
from typetele.devices.robot import Pose

FloatArray = npt.NDArray[np.float64]
BRIDGE_SCRIPT = Path(__file__).with_name("bridge.py")


class BridgeTransport(Protocol):
    """A request/reply link to the bridge: one JSON-able dict in, one dict out."""

    def request(self, message: dict[str, Any]) -> dict[str, Any]: ...

    def close(self) -> None: ...


class LineSocketTransport:
    """JSON lines over TCP (``TCP_NODELAY``), one request in flight at a time (thread-safe).

    Args:
        host, port: where the bridge listens.
        timeout: seconds to wait for a reply before :class:`DeviceError`.
    """

    def __init__(self, host: str, port: int, *, timeout: float = 1.0) -> None:
        self.address = f"{host}:{port}"
        try:
            self._sock = socket.create_connection((host, port), timeout=timeout)
        except OSError as exc:
            raise DeviceError(f"cannot reach the Kortex bridge at {self.address}: {exc}") from exc
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock.settimeout(timeout)
        self._file = self._sock.makefile("rb")
        self._lock = threading.Lock()
        self._closed = False

    def request(self, message: dict[str, Any]) -> dict[str, Any]:
        with self._lock:
            if self._closed:
                raise DeviceError(f"the link to the Kortex bridge at {self.address} is closed")
            try:
                self._sock.sendall(json.dumps(message).encode() + b"\n")
                line = self._file.readline()
            except OSError as exc:
                raise DeviceError(f"the Kortex bridge at {self.address} did not answer {message.get('op')!r}: "
                                  f"{exc}") from exc
        if not line:
            raise DeviceError(f"the Kortex bridge at {self.address} closed the link")
        try:
            return json.loads(line)
        except ValueError as exc:
            raise DeviceError(f"the Kortex bridge at {self.address} sent a bad line: {line[:80]!r}") from exc

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            with contextlib.suppress(OSError):
                self._file.close()
                self._sock.close()


class KinovaArm:
    """One Gen3 arm under Cartesian twist control through the bridge.

    The tool pose is Kortex's, so configure the arm's tool frame at the palm (the
    project drives the palm). Use :meth:`spawn` to start a bridge, or pass a transport.

    Args:
        transport: the link to a running bridge.
        name: for messages.
        process: the bridge process, ended by :meth:`close`.
    """

    def __init__(self, transport: BridgeTransport, *, name: str = "kinova",
                 process: subprocess.Popen[bytes] | None = None) -> None:
        self.transport = transport
        self.name = name
        self.process = process
        hello = self._call({"op": "hello"})
        self.watchdog_s = float(hello.get("watchdog_s", 0.0))

    @classmethod
    def spawn(cls, ip: str, *, python: str | os.PathLike[str] | None = None, username: str = "admin",
              password: str = "admin", watchdog_s: float = 0.2, fake: bool = False, name: str = "kinova",
              start_timeout: float = 20.0) -> KinovaArm:
        """Start ``bridge.py`` under ``python`` (the Kortex environment's interpreter) and connect.

        ``fake=True`` serves the simulated arm of ``kortex_fake.py`` (for trying the link; ``python``
        may then be this interpreter).
        """
        exe = str(Path(python).expanduser()) if python is not None else sys.executable
        args = [exe, str(BRIDGE_SCRIPT), "--ip", ip, "--username", username, "--password", password,
                "--listen", "127.0.0.1:0", "--watchdog", str(watchdog_s)]
        if fake:
            args.append("--fake")
        try:
            process = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE)
        except OSError as exc:
            raise DeviceError(f"cannot start the Kortex bridge with {exe}: {exc}") from exc
        host, port = _wait_ready(process, start_timeout, name)
        try:
            return cls(LineSocketTransport(host, port), name=name, process=process)
        except BaseException:
            process.terminate()
            raise

    # ------------------------------------------------------------ ArmDriver
    def send_twist(self, linear: FloatArray, angular: FloatArray) -> None:
        """Base-frame twist of the tool: linear (3,) m/s, angular (3,) rad/s."""
        lin = np.asarray(linear, dtype=np.float64).reshape(3)
        ang = np.asarray(angular, dtype=np.float64).reshape(3)
        if not (np.all(np.isfinite(lin)) and np.all(np.isfinite(ang))):
            self.stop("non-finite twist")
            raise DeviceError(f"{self.name}: twist must be finite, got {lin}, {ang}")
        self._call({"op": "twist", "linear": lin.tolist(), "angular": ang.tolist()})

    def read_pose(self) -> Pose:
        """The tool pose ``base_T_tool`` (m, wxyz)."""
        reply = self._call({"op": "pose"})
        return Pose(np.array(reply["pos"], dtype=np.float64), np.array(reply["quat"], dtype=np.float64))

    # ------------------------------------------------------------ more
    def stop(self, reason: str = "client asked") -> None:
        """``Base.Stop()`` now."""
        self._call({"op": "stop", "reason": reason})

    def estop(self) -> None:
        """``Base.ApplyEmergencyStop()``."""
        self._call({"op": "estop"})

    def status(self) -> dict[str, Any]:
        """The bridge's counters: ``moving``, ``twists``, ``stops``, ``last_stop_reason``, ``watchdog_s``."""
        return self._call({"op": "status"})

    def close(self) -> None:
        """Stop the arm, drop the link and end the bridge process if this client started it."""
        with contextlib.suppress(DeviceError):
            self.stop("client closing")
        self.transport.close()
        if self.process is not None:
            self.process.terminate()
            try:
                self.process.wait(5.0)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5.0)
            for stream in (self.process.stdout, self.process.stderr):
                if stream is not None:
                    stream.close()
            self.process = None

    def __enter__(self) -> KinovaArm:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _call(self, message: dict[str, Any]) -> dict[str, Any]:
        reply = self.transport.request(message)
        if not reply.get("ok"):
            raise DeviceError(f"{self.name}: the Kortex bridge refused {message['op']!r}: {reply.get('error')}")
        return reply


def _wait_ready(process: subprocess.Popen[bytes], timeout: float, name: str) -> tuple[str, int]:
    """Read the bridge's ``READY host port`` line; a bridge that exits or stays silent is an error."""
    assert process.stdout is not None and process.stderr is not None
    found: list[str] = []

    def read_line() -> None:
        found.append(process.stdout.readline().decode(errors="replace"))  # type: ignore[union-attr]

    reader = threading.Thread(target=read_line, daemon=True)
    reader.start()
    reader.join(timeout)
    line = found[0].strip() if found else ""
    if line.startswith("READY "):
        _, host, port = line.split()
        return host, int(port)
    if process.poll() is None:
        process.kill()
    try:
        stderr = process.stderr.read().decode(errors="replace").strip()
    except (OSError, ValueError):
        stderr = ""
    last = stderr.splitlines()[-1] if stderr else f"no READY line within {timeout:.0f} s"
    raise DeviceError(f"{name}: the Kortex bridge did not start: {last}")


def wait_until(predicate: Any, timeout: float, interval: float = 0.01) -> bool:
    """Poll ``predicate()`` until it is true or ``timeout`` s pass; whether it became true."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())
