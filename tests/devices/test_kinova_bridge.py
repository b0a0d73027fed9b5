"""The Kortex bridge's logic against a test double of the Kortex API (no arm and no kortex_api can run here).

The double (``kortex_fake``) follows Kinova's documented Python API by name and unit:
``Base_pb2.TwistCommand`` (linear m/s, angular deg/s, ``duration`` ignored),
``BaseClient.SendTwistCommand``/``Stop``/``ApplyEmergencyStop`` and
``BaseCyclicClient.RefreshFeedback().base.tool_pose_*`` (m, Euler deg).
"""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import pytest

from typetele.control.rotations import quat_from_matrix
from typetele.devices.kinova import kortex_fake
from typetele.devices.kinova.bridge import KortexBridge, quat_from_euler_xyz_deg
from typetele.devices.kinova.client import BRIDGE_SCRIPT


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def setup():
    clock = Clock()
    base, cyclic, messages = kortex_fake.fake_kortex(clock=clock)
    return KortexBridge(base, cyclic, messages, watchdog_s=0.2, clock=clock), base, clock


def test_twist_goes_out_in_base_frame_with_degrees_per_second(setup) -> None:
    bridge, base, _ = setup
    bridge.twist([0.05, -0.02, 0.01], [0.1, 0.0, -math.pi / 4])
    name, sent = base.calls[-1]
    assert name == "SendTwistCommand"
    assert sent["reference_frame"] == kortex_fake.CARTESIAN_REFERENCE_FRAME_BASE and sent["duration"] == 0
    assert sent["linear"] == pytest.approx((0.05, -0.02, 0.01))
    assert sent["angular"] == pytest.approx((math.degrees(0.1), 0.0, -45.0))


def test_fast_twists_are_scaled_down(setup) -> None:
    bridge, base, _ = setup
    bridge.twist([3.0, 4.0, 0.0], [0.0, 0.0, 10.0])
    sent = base.calls[-1][1]
    assert np.linalg.norm(sent["linear"]) == pytest.approx(bridge.max_linear)
    assert sent["linear"][0] / sent["linear"][1] == pytest.approx(0.75)
    assert sent["angular"][2] == pytest.approx(math.degrees(bridge.max_angular))


def test_watchdog_calls_stop_when_twists_stop(setup) -> None:
    bridge, base, clock = setup
    bridge.twist([0.05, 0, 0], [0, 0, 0])
    for t in (0.05, 0.1, 0.15):  # fresh twists keep it going
        clock.t = t
        bridge.twist([0.05, 0, 0], [0, 0, 0])
        assert not bridge.check_watchdog()
    clock.t = 0.3
    assert not bridge.check_watchdog() and base.count("Stop") == 0
    clock.t = 0.36
    assert bridge.check_watchdog()
    assert base.count("Stop") == 1 and not base.moving()
    assert bridge.status()["last_stop_reason"].startswith("watchdog: no twist for 0.21")
    clock.t = 1.0
    assert not bridge.check_watchdog() and base.count("Stop") == 1  # a resting arm is not stopped again


def test_watchdog_thread_stops_a_forgotten_arm() -> None:
    base, cyclic, messages = kortex_fake.fake_kortex()
    bridge = KortexBridge(base, cyclic, messages, watchdog_s=0.05)
    bridge.start_watchdog()
    try:
        bridge.twist([0.02, 0, 0], [0, 0, 0])
        deadline = time.monotonic() + 5.0
        while base.count("Stop") == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert base.count("Stop") == 1 and not base.moving()
    finally:
        bridge.close()


def test_pose_feedback_becomes_metres_and_wxyz(setup) -> None:
    bridge, base, _ = setup
    rx, ry, rz = 20.0, -35.0, 110.0  # Kortex tool_pose_theta_*, deg, extrinsic X-Y-Z
    c, s = np.cos(np.radians([rx, ry, rz])), np.sin(np.radians([rx, ry, rz]))
    rot_x = np.array([[1, 0, 0], [0, c[0], -s[0]], [0, s[0], c[0]]])
    rot_y = np.array([[c[1], 0, s[1]], [0, 1, 0], [-s[1], 0, c[1]]])
    rot_z = np.array([[c[2], -s[2], 0], [s[2], c[2], 0], [0, 0, 1]])
    expected = quat_from_matrix(rot_z @ rot_y @ rot_x)
    base.pos, base.quat = [0.4, -0.1, 0.3], list(expected)
    feedback = kortex_fake.FakeBaseCyclicClient(base).RefreshFeedback().base
    assert (feedback.tool_pose_theta_x, feedback.tool_pose_theta_y, feedback.tool_pose_theta_z) == pytest.approx(
        (rx, ry, rz))
    pose = bridge.pose()
    assert pose["pos"] == pytest.approx([0.4, -0.1, 0.3])
    assert abs(np.dot(pose["quat"], expected)) == pytest.approx(1.0)
    assert quat_from_euler_xyz_deg(rx, ry, rz) == pytest.approx(list(expected * np.sign(expected[0])))


def test_pose_integrates_the_twist_like_the_arm(setup) -> None:
    bridge, _, clock = setup
    start = bridge.pose()
    bridge.twist([0.1, 0.0, 0.0], [0.0, 0.0, math.radians(30)])
    clock.t = 0.1
    bridge.twist([0.1, 0.0, 0.0], [0.0, 0.0, math.radians(30)])
    clock.t = 0.2
    pose = bridge.pose()
    assert pose["pos"][0] - start["pos"][0] == pytest.approx(0.02)
    turned = 2 * math.degrees(math.acos(min(1.0, abs(np.dot(pose["quat"], start["quat"])))))
    assert turned == pytest.approx(6.0, abs=1e-6)


def test_bad_twist_stops_the_arm_and_is_refused(setup) -> None:
    bridge, base, _ = setup
    bridge.twist([0.05, 0, 0], [0, 0, 0])
    reply = bridge.handle({"op": "twist", "linear": [float("nan"), 0, 0], "angular": [0, 0, 0]})
    assert not reply["ok"] and "finite" in reply["error"]
    assert base.count("Stop") == 1 and not base.moving()
    assert not bridge.handle({"op": "twist", "linear": [0, 0], "angular": [0, 0, 0]})["ok"]


def test_failed_send_stops_the_arm(setup) -> None:
    bridge, base, _ = setup
    bridge.twist([0.05, 0, 0], [0, 0, 0])
    base.fail_next = RuntimeError("KServerException: session lost")
    reply = bridge.handle({"op": "twist", "linear": [0.05, 0, 0], "angular": [0, 0, 0]})
    assert not reply["ok"] and "session lost" in reply["error"]
    assert base.count("Stop") == 1


def test_requests(setup) -> None:
    bridge, base, _ = setup
    assert bridge.handle({"op": "hello"}) == {"ok": True, "protocol": 1, "watchdog_s": 0.2}
    assert bridge.handle({"op": "estop"})["ok"] and base.count("ApplyEmergencyStop") == 1
    assert "unknown op 'fly'" in bridge.handle({"op": "fly"})["error"]
    assert not bridge.handle([1, 2])["ok"]


def test_missing_kortex_api_says_how_to_install() -> None:
    """The real bridge script under this Python, which has no kortex_api."""
    done = subprocess.run([sys.executable, str(BRIDGE_SCRIPT), "--ip", "127.0.0.1"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert "kortex_api is not installed" in done.stderr
    assert "pip install protobuf==3.20.3 kortex_api-2.6.0.post3-py3-none-any.whl" in done.stderr
    assert "READY" not in done.stdout
