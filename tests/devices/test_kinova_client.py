"""KinovaArm over a real socket to a real bridge process serving the Kortex test double (``bridge.py --fake``).

No arm and no kortex_api can run here, so the bridge's ``--fake`` mode stands in for the
Kortex connection; the bridge process, its socket, its watchdog and this client are real.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from typetele.control.arm_controller import ArmControlConfig, ArmController
from typetele.devices.errors import DeviceError
from typetele.devices.kinova.client import BRIDGE_SCRIPT, KinovaArm, LineSocketTransport, wait_until
from typetele.devices.robot import ArmDriver, Pose


@pytest.fixture
def arm():
    arm = KinovaArm.spawn("127.0.0.1", fake=True, watchdog_s=0.1)
    yield arm
    arm.close()


def test_twists_move_the_arm_and_the_pose_comes_back(arm: KinovaArm) -> None:
    assert isinstance(arm, ArmDriver)
    start = arm.read_pose()
    for _ in range(20):
        arm.send_twist(np.array([0.05, 0.0, -0.02]), np.zeros(3))
        time.sleep(0.01)
    arm.stop()
    moved = arm.read_pose().pos - start.pos
    assert moved[0] > 0.005 and moved[2] < -0.002 and abs(moved[1]) < 1e-9
    assert moved[0] / -moved[2] == pytest.approx(2.5, rel=0.05)
    assert arm.status()["last_stop_reason"] == "client asked"


def test_watchdog_stops_the_arm_when_twists_stop(arm: KinovaArm) -> None:
    arm.send_twist(np.array([0.05, 0.0, 0.0]), np.zeros(3))
    assert wait_until(lambda: not arm.status()["moving"], timeout=5.0)
    assert arm.status()["last_stop_reason"].startswith("watchdog: no twist")
    resting = arm.read_pose().pos
    time.sleep(0.1)
    assert np.allclose(arm.read_pose().pos, resting)


def test_killing_the_client_mid_motion_stops_the_arm() -> None:
    bridge = subprocess.Popen([sys.executable, str(BRIDGE_SCRIPT), "--fake",
                               "--listen", "127.0.0.1:0", "--watchdog", "5.0"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        _, host, port = bridge.stdout.readline().decode().split()
        client = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
            import json, socket, sys
            s = socket.create_connection(("{host}", {port}))
            f = s.makefile("rb")
            s.sendall(json.dumps({{"op": "twist", "linear": [0.05, 0, 0], "angular": [0, 0, 0]}}).encode() + b"\\n")
            assert json.loads(f.readline())["ok"]
            print("moving", flush=True)
            import time; time.sleep(60)
        """)], stdout=subprocess.PIPE)
        assert client.stdout.readline().strip() == b"moving"
        os.kill(client.pid, signal.SIGKILL)  # long before the 5 s watchdog
        client.wait(10)
        link = LineSocketTransport(host, int(port))
        try:
            assert wait_until(lambda: link.request({"op": "status"})["last_stop_reason"] == "client disconnected",
                              timeout=3.0)
            assert not link.request({"op": "status"})["moving"]
        finally:
            link.close()
    finally:
        bridge.terminate()
        bridge.wait(10)
        bridge.stdout.close()
        bridge.stderr.close()


def test_non_finite_twist_stops_and_raises(arm: KinovaArm) -> None:
    arm.send_twist(np.array([0.05, 0.0, 0.0]), np.zeros(3))
    with pytest.raises(DeviceError, match="finite"):
        arm.send_twist(np.array([np.nan, 0.0, 0.0]), np.zeros(3))
    status = arm.status()
    assert not status["moving"] and status["last_stop_reason"] == "non-finite twist"


def test_dead_bridge_is_a_clear_error(arm: KinovaArm) -> None:
    arm.process.kill()
    arm.process.wait(10)
    with pytest.raises(DeviceError, match=r"Kortex bridge at 127\.0\.0\.1:"):
        arm.read_pose()


def test_bridge_that_cannot_start_says_why() -> None:
    with pytest.raises(DeviceError, match=r"did not start: .*kortex_api is not installed"):
        KinovaArm.spawn("127.0.0.1", python=sys.executable)


def test_arm_controller_drives_the_bridge_to_a_target(arm: KinovaArm) -> None:
    controller = ArmController(arm, ArmControlConfig(rate_hz=50.0, stale_after=1.0))
    start = arm.read_pose()
    target = Pose(start.pos + np.array([0.03, -0.02, 0.01]), start.quat)
    controller.start()
    try:
        def close_enough() -> bool:
            controller.set_target(target)
            return bool(np.linalg.norm(arm.read_pose().pos - target.pos) < 0.003)

        assert wait_until(close_enough, timeout=15.0, interval=0.02)
    finally:
        controller.stop()
    assert not arm.status()["moving"]  # the controller leaves the arm with a zero twist
