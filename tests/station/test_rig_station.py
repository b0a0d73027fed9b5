"""A robot station serving a rig file's real drivers: the LEAP driver on two emulated hands (ptys) and the
Kortex bridges in their ``--fake`` mode (the Kortex test double; no arm or kortex_api can run here).

An operator that goes silent must make the station call ``Stop()`` on each Kinova
itself; the bridges' own watchdogs are set long here so that they cannot be the ones.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from typetele.devices.leap.emulator import EmulatedLeapHand
from typetele.station.robot_station import RobotStation, StationConfig
from typetele.station.robots import open_station_robot
from typetele.station.transport import parse_endpoint

pytestmark = pytest.mark.slow


def test_a_silent_operator_makes_the_station_stop_each_kinova(tmp_path, raw_client) -> None:
    with EmulatedLeapHand() as left, EmulatedLeapHand() as right:
        path = tmp_path / "rig.toml"
        path.write_text(f"""
[rig]
name = "bench"
[hands.left]
port = "{left.port}"
[hands.right]
port = "{right.port}"
[arms.left]
ip = "192.168.1.10"
watchdog_s = 2.0
base_in_world = {{ pos = [0.0, 0.3, 0.0], quat = [1.0, 0.0, 0.0, 0.0] }}
workspace = {{ lower = [-0.8, -0.8, -0.2], upper = [0.8, 0.8, 0.9] }}
[arms.right]
ip = "192.168.1.11"
watchdog_s = 2.0
base_in_world = {{ pos = [0.0, -0.3, 0.0], quat = [0.0, 0.0, 0.0, 1.0] }}
""")
        served = open_station_robot(str(path), fake_arms=True, camera=False)
        try:
            assert served.name == "rig bench" and set(served.rig.workspace or {}) == {"left"}
            with RobotStation(served.rig, parse_endpoint("tcp://127.0.0.1:0"),
                              config=StationConfig(watchdog_s=0.2)) as station:
                raw = raw_client(station.url)
                raw.send("hello", {"client": "operator", "version": 1})
                welcome = raw.replies(2.0, count=1)[0]
                assert welcome["kind"] == "welcome" and set(welcome["workspace"]) == {"left"}
                arm = served.rig.arms["left"]
                start = arm.read_pose().pos
                for _ in range(30):
                    raw.send("twist", {"side": "left"}, {"linear": [0.05, 0.0, 0.0], "angular": np.zeros(3)})
                    time.sleep(0.01)
                target = np.zeros(16)
                target[2] = 0.4
                raw.send("hand", {"side": "right"}, {"q": target})
                assert arm.status()["moving"]
                deadline = time.monotonic() + 3.0  # now silent, as a killed operator is
                while not station.stats()["link_losses"] and time.monotonic() < deadline:
                    time.sleep(0.01)
                status = {s: a.status() for s, a in served.rig.arms.items()}
                moved = arm.read_pose().pos - start
                hand = served.rig.hands["right"]
                deadline = time.monotonic() + 3.0  # the bus thread takes the last target to the motors
                while abs(hand.read_joints()[2] - 0.4) > 0.05 and time.monotonic() < deadline:
                    time.sleep(0.02)
                time.sleep(0.3)
                joints = hand.read_joints()
                assert station.stats()["commands"]["hand"] == 1
        finally:
            served.close()
    assert station.stats()["link_losses"]
    assert not status["left"]["moving"] and status["left"]["last_stop_reason"] == "client asked"
    assert status["right"]["stops"] >= 1  # every arm is stopped, the idle one too
    assert moved[0] > 0.005
    assert joints[2] == pytest.approx(0.4, abs=0.05)  # the hand holds its last target
