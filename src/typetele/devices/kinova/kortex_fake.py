"""A test double of the Kortex Python API for one Gen3 arm (no arm and no ``kortex_api`` can run here).

It follows the documented API that the bridge uses, by name and by unit:
``Base_pb2.TwistCommand`` (``reference_frame``, ``duration``, ``twist.linear_*`` m/s,
``twist.angular_*`` deg/s), ``BaseClient.SendTwistCommand`` / ``Stop`` /
``ApplyEmergencyStop`` / ``SetServoingMode``, and ``BaseCyclicClient.RefreshFeedback()``
whose ``base.tool_pose_{x,y,z}`` are metres and ``base.tool_pose_theta_{x,y,z}`` Euler
angles in degrees (extrinsic X-Y-Z). Like the real arm, a twist holds until the next
command or ``Stop()`` (its ``duration`` is ignored). The arm integrates the twist into
its pose on the clock. Standard library only (Python 3.8+): ``bridge.py --fake`` imports it beside itself.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

CARTESIAN_REFERENCE_FRAME_MIXED, CARTESIAN_REFERENCE_FRAME_BASE, CARTESIAN_REFERENCE_FRAME_TOOL = 1, 2, 3
SINGLE_LEVEL_SERVOING = 2


class Twist:
    def __init__(self) -> None:
        self.linear_x = self.linear_y = self.linear_z = 0.0
        self.angular_x = self.angular_y = self.angular_z = 0.0


class TwistCommand:
    """Stands for ``Base_pb2.TwistCommand``."""

    def __init__(self) -> None:
        self.reference_frame = 0
        self.duration = 0
        self.twist = Twist()


class ServoingModeInformation:
    def __init__(self) -> None:
        self.servoing_mode = 0


#: Stands for the ``Base_pb2`` module.
Base_pb2 = SimpleNamespace(
    TwistCommand=TwistCommand, ServoingModeInformation=ServoingModeInformation,
    CARTESIAN_REFERENCE_FRAME_MIXED=CARTESIAN_REFERENCE_FRAME_MIXED,
    CARTESIAN_REFERENCE_FRAME_BASE=CARTESIAN_REFERENCE_FRAME_BASE,
    CARTESIAN_REFERENCE_FRAME_TOOL=CARTESIAN_REFERENCE_FRAME_TOOL,
    SINGLE_LEVEL_SERVOING=SINGLE_LEVEL_SERVOING,
)


def _qmul(a: list[float], b: list[float]) -> list[float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw]


def _euler_xyz_deg(q: list[float]) -> tuple[float, float, float]:
    """Extrinsic X-Y-Z Euler angles, deg, of a wxyz quaternion, read off its matrix ``R = Rz Ry Rx``."""
    w, x, y, z = q
    r00 = 1 - 2 * (y * y + z * z)
    r10 = 2 * (x * y + w * z)
    r20 = 2 * (x * z - w * y)
    r21 = 2 * (y * z + w * x)
    r22 = 1 - 2 * (x * x + y * y)
    theta_y = -math.asin(max(-1.0, min(1.0, r20)))
    return math.degrees(math.atan2(r21, r22)), math.degrees(theta_y), math.degrees(math.atan2(r10, r00))


class FakeBaseClient:
    """Stands for ``BaseClient``: records every call and moves a simulated tool pose.

    Args:
        pos: initial tool position in the base frame, m.
        quat: initial tool orientation, wxyz.
        clock: monotonic time, s.
    """

    def __init__(self, pos: tuple[float, float, float] = (0.45, 0.0, 0.35),
                 quat: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 0.0),
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.lock = threading.Lock()
        self.pos = list(pos)
        self.quat = list(quat)
        self.linear = [0.0, 0.0, 0.0]  # m/s, base frame
        self.angular_deg = [0.0, 0.0, 0.0]  # deg/s, base frame
        self._t = clock()
        self.calls: list[tuple[str, Any]] = []
        self.servoing_mode: int | None = None
        self.estopped = False
        self.fail_next: Exception | None = None

    def _advance(self) -> None:
        now = self.clock()
        dt, self._t = now - self._t, now
        if dt <= 0:
            return
        self.pos = [self.pos[i] + self.linear[i] * dt for i in range(3)]
        w = [math.radians(a) for a in self.angular_deg]
        angle = math.sqrt(sum(c * c for c in w)) * dt
        if angle > 0:
            axis = [c * dt / angle for c in w]
            dq = [math.cos(angle / 2)] + [a * math.sin(angle / 2) for a in axis]
            q = _qmul(dq, self.quat)  # a base-frame angular velocity turns the tool from the left
            n = math.sqrt(sum(c * c for c in q))
            self.quat = [c / n for c in q]

    def SendTwistCommand(self, command: Any) -> None:
        with self.lock:
            if self.fail_next is not None:
                exc, self.fail_next = self.fail_next, None
                raise exc
            self._advance()
            t = command.twist
            self.calls.append(("SendTwistCommand", {
                "reference_frame": command.reference_frame, "duration": command.duration,
                "linear": (t.linear_x, t.linear_y, t.linear_z), "angular": (t.angular_x, t.angular_y, t.angular_z)}))
            if self.estopped:
                return
            if command.reference_frame != CARTESIAN_REFERENCE_FRAME_BASE:
                raise ValueError("this double integrates base-frame twists only")
            self.linear = [t.linear_x, t.linear_y, t.linear_z]
            self.angular_deg = [t.angular_x, t.angular_y, t.angular_z]

    def Stop(self) -> None:
        with self.lock:
            self._advance()
            self.calls.append(("Stop", None))
            self.linear, self.angular_deg = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]

    def ApplyEmergencyStop(self) -> None:
        with self.lock:
            self._advance()
            self.calls.append(("ApplyEmergencyStop", None))
            self.linear, self.angular_deg = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
            self.estopped = True

    def SetServoingMode(self, info: Any) -> None:
        self.servoing_mode = info.servoing_mode

    def count(self, name: str) -> int:
        with self.lock:
            return sum(1 for call, _ in self.calls if call == name)

    def moving(self) -> bool:
        with self.lock:
            return any(self.linear) or any(self.angular_deg)


class FakeBaseCyclicClient:
    """Stands for ``BaseCyclicClient``: ``RefreshFeedback()`` reports the double's tool pose."""

    def __init__(self, base: FakeBaseClient) -> None:
        self.base = base

    def RefreshFeedback(self) -> Any:
        with self.base.lock:
            self.base._advance()
            pos, quat = list(self.base.pos), list(self.base.quat)
        tx, ty, tz = _euler_xyz_deg(quat)
        return SimpleNamespace(base=SimpleNamespace(
            tool_pose_x=pos[0], tool_pose_y=pos[1], tool_pose_z=pos[2],
            tool_pose_theta_x=tx, tool_pose_theta_y=ty, tool_pose_theta_z=tz,
            fault_bank_a=0, fault_bank_b=0))


def fake_kortex(**kwargs: Any) -> tuple[FakeBaseClient, FakeBaseCyclicClient, Any]:
    """``(base, base_cyclic, Base_pb2)`` doubles, as the bridge's Kortex connection yields them."""
    base = FakeBaseClient(**kwargs)
    return base, FakeBaseCyclicClient(base), Base_pb2
