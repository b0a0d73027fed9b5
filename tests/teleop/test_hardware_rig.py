"""A Rig of real drivers from a rig file: the LEAP drivers on two emulated hands (ptys) and the Kortex bridges
in their ``--fake`` mode (the Kortex test double; no arm or kortex_api can run here)."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.devices.errors import DeviceError, RigFileError
from typetele.devices.leap.emulator import EmulatedLeapHand
from typetele.devices.rig_file import load_rig
from typetele.teleop.hardware_rig import HardwareRig


def rig_file(tmp_path, left_port: str, right_port: str):
    path = tmp_path / "rig.toml"
    path.write_text(f"""
[hands.left]
port = "{left_port}"
[hands.right]
port = "{right_port}"
variant = "full"
[arms.left]
ip = "192.168.1.10"
watchdog_s = 0.1
base_in_world = {{ pos = [0.0, 0.3, 0.0], quat = [1.0, 0.0, 0.0, 0.0] }}
[arms.right]
ip = "192.168.1.11"
base_in_world = {{ pos = [0.0, -0.3, 0.0], quat = [0.0, 0.0, 0.0, 1.0] }}
""")
    return load_rig(path)


@pytest.mark.slow
def test_rig_of_real_drivers_starts_and_stops_together(tmp_path) -> None:
    with EmulatedLeapHand() as left, EmulatedLeapHand() as right:
        hardware = HardwareRig(rig_file(tmp_path, left.port, right.port), fake_arms=True)
        rig = hardware.start()
        try:
            assert np.allclose(rig.hands["left"].read_joints(), 0.0, atol=1e-3)
            assert {right.motor(i).get("goal_current") for i in range(16)} == {550}
            palm = rig.world_T_palm("right")
            tool = rig.arms["right"].read_pose()
            assert palm.pos == pytest.approx(np.array([-tool.pos[0], -0.3 - tool.pos[1], tool.pos[2]]))
            rig.arms["left"].send_twist(np.array([0.02, 0.0, 0.0]), np.zeros(3))
            arms = dict(rig.arms)
        finally:
            hardware.stop()
        assert hardware.rig is None and hardware.arms == {} and hardware.hands == {}
        assert all(m.get("torque_enable") == 0 for m in (*left.motors, *right.motors))
        for arm in arms.values():
            assert arm.process is None  # the bridge processes ended (they Stop() the arm on SIGTERM)


def test_a_device_that_fails_stops_those_already_started(tmp_path) -> None:
    with EmulatedLeapHand() as left, EmulatedLeapHand(missing=[4]) as right:
        hardware = HardwareRig(rig_file(tmp_path, left.port, right.port), fake_arms=True)
        with pytest.raises(DeviceError, match=r"motor\(s\) 4 did not answer"):
            hardware.start()
        assert hardware.hands == {} and hardware.arms == {}
        assert all(m.get("torque_enable") == 0 for m in left.motors)


def test_a_session_needs_both_sides(tmp_path) -> None:
    path = tmp_path / "rig.toml"
    path.write_text('[hands.right]\nport = "/dev/ttyUSB0"\n')
    with pytest.raises(RigFileError, match=r"needs both hands and both arms; missing hands\.left, arms\.left"):
        HardwareRig(load_rig(path))
