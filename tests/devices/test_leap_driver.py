"""The real LEAP hand driver, unchanged, on dynamixel-sdk against the emulated hand (a pty)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from typetele.devices.errors import DeviceError
from typetele.devices.leap.control_table import RAD_PER_TICK
from typetele.devices.leap.driver import LeapHandDriver
from typetele.devices.leap.emulator import EmulatedLeapHand
from typetele.devices.robot import HandDriver
from typetele.robots.hands import load_hand


def wait_for(predicate, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return bool(predicate())


def test_start_configures_every_motor_as_leap_hand_api_does(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port).start(thread=False)
    try:
        assert isinstance(driver, HandDriver)
        for dxl_id in range(16):
            m = leap_hand.motor(dxl_id)
            side = dxl_id in (0, 4, 8)
            assert m.get("operating_mode") == 5
            assert m.get("torque_enable") == 1
            assert m.get("position_p_gain") == (450 if side else 600)
            assert m.get("position_i_gain") == 0
            assert m.get("position_d_gain") == (150 if side else 200)
            assert m.get("goal_current") == 350
    finally:
        driver.stop()
    assert all(leap_hand.motor(i).get("torque_enable") == 0 for i in range(16))


def test_full_hand_gets_550_ma(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port, variant="full").start(thread=False)
    driver.stop()
    assert {leap_hand.motor(i).get("goal_current") for i in range(16)} == {550}


def test_flat_hand_reads_zero_and_the_map_applies(leap_hand: EmulatedLeapHand) -> None:
    # motor 0 is the index finger's side joint (model joint if_rot, index 1), motor 1 its flexion (if_mcp, 0)
    leap_hand.motor(0).place(2048 + 100)
    leap_hand.motor(1).place(2048 - 50)
    driver = LeapHandDriver(leap_hand.port).start(thread=False)
    try:
        q = driver.read_joints()
        names = driver.joint_names
        assert names == load_hand("leap_right").joint_names
        assert q[names.index("if_rot")] == pytest.approx(100 * RAD_PER_TICK)
        assert q[names.index("if_mcp")] == pytest.approx(-50 * RAD_PER_TICK)
        others = [k for k, n in enumerate(names) if n not in ("if_rot", "if_mcp")]
        assert np.allclose(q[others], 0.0, atol=RAD_PER_TICK)
    finally:
        driver.stop()


def test_command_reaches_the_right_motors_with_pi_offset(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port).start(thread=False)
    try:
        names = driver.joint_names
        q = np.zeros(16)
        q[names.index("if_mcp")] = 0.5
        q[names.index("th_ipl")] = -0.4
        driver.command(q)
        driver.step()
        assert leap_hand.motor(1).get("goal_position") == round((math.pi + 0.5) / RAD_PER_TICK)
        assert leap_hand.motor(15).get("goal_position") == round((math.pi - 0.4) / RAD_PER_TICK)
        assert leap_hand.motor(0).get("goal_position") == 2048
        time.sleep(0.3)
        driver.step()
        assert driver.read_joints() == pytest.approx(q, abs=2 * RAD_PER_TICK)
    finally:
        driver.stop()


def test_left_table_turns_the_thumb_base_the_other_way(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port, joint_map="leap_left").start(thread=False)
    try:
        q = np.zeros(16)
        q[driver.joint_names.index("th_cmc")] = 0.3
        driver.command(q)
        driver.step()
        assert leap_hand.motor(12).get("goal_position") == round((math.pi - 0.3) / RAD_PER_TICK)
    finally:
        driver.stop()


def test_targets_are_clipped_and_bad_ones_refused(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port).start(thread=False)
    try:
        names = driver.joint_names
        q = np.zeros(16)
        q[names.index("if_mcp")] = 10.0
        driver.command(q)
        driver.step()
        high = load_hand("leap_right").joint_limits[names.index("if_mcp"), 1]
        assert leap_hand.motor(1).get("goal_position") == round((math.pi + high) / RAD_PER_TICK)
        with pytest.raises(DeviceError, match="finite"):
            driver.command(np.full(16, np.nan))
        with pytest.raises(DeviceError, match=r"\(16,\)"):
            driver.command(np.zeros(15))
    finally:
        driver.stop()


def test_missing_motor_refuses_to_start() -> None:
    with EmulatedLeapHand(missing=[7]) as hand:
        with pytest.raises(DeviceError, match=r"motor\(s\) 7 did not answer \(15 of 16"):
            LeapHandDriver(hand.port).start(thread=False)
        assert all(m.get("torque_enable") == 0 for m in hand.motors)


def test_motor_in_error_refuses_to_start_or_is_rebooted() -> None:
    with EmulatedLeapHand(hardware_errors={3: 0x20}) as hand:
        with pytest.raises(DeviceError, match=r"3 \(overload\).*--reboot"):
            LeapHandDriver(hand.port).start(thread=False)
        driver = LeapHandDriver(hand.port, reboot_on_error=True).start(thread=False)
        try:
            assert hand.motor(3).hardware_error == 0 and hand.motor(3).torque_on
            assert driver.status()["ok"]
        finally:
            driver.stop()


def test_error_bit_during_operation_is_reported(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port).start(thread=False)
    try:
        driver.step()
        assert driver.status()["ok"]
        leap_hand.motor(5).latch_hardware_error(0x04)  # overheating
        driver.step()
        status = driver.status()
        assert not status["ok"]
        assert status["faults"] == {5: "motor 5 hardware error: overheating"}
        assert driver.read_joints().shape == (16,)  # the others are still read
    finally:
        driver.stop()


def test_silent_motor_becomes_a_fault_and_recovers(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port, max_silent_cycles=3).start(thread=False)
    try:
        motor = leap_hand.bus.motors.pop(9)
        before = driver.read_joints()
        for _ in range(3):
            driver.step()
        assert "motor 9 stopped answering" in driver.status()["faults"][9]
        assert driver.read_joints()[driver.map.motor_ids.index(9)] == before[driver.map.motor_ids.index(9)]
        leap_hand.bus.motors[9] = motor
        assert wait_for(lambda: (driver.step(), 9 not in driver.status()["faults"])[1], timeout=2.0)
    finally:
        driver.stop()


def test_corrupted_replies_keep_the_last_values(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port).start(thread=False)
    try:
        before = driver.read_joints()
        leap_hand.bus.corrupt_replies = 4
        driver.step()
        assert any("corrupted" in e for e in driver.status()["errors"])
        assert np.allclose(driver.read_joints(), before, atol=RAD_PER_TICK)
    finally:
        driver.stop()


def test_bus_thread_tracks_the_target(leap_hand: EmulatedLeapHand) -> None:
    driver = LeapHandDriver(leap_hand.port, rate_hz=100.0, max_silent_cycles=100).start()  # a loaded CPU: lost replies
    try:
        target = np.clip(np.full(16, 0.4), driver.limits[:, 0], driver.limits[:, 1])
        driver.command(target)
        assert wait_for(lambda: np.allclose(driver.read_joints(), target, atol=0.01))
        assert driver.status()["ok"] and driver.status()["cycles"] > 1
    finally:
        driver.stop()
    assert all(m.get("torque_enable") == 0 for m in leap_hand.motors)


def test_lost_port_stops_the_thread_with_a_clear_message() -> None:
    hand = EmulatedLeapHand().start()
    driver = LeapHandDriver(hand.port).start()
    try:
        hand.stop()  # the adapter is unplugged
        assert wait_for(lambda: not driver.status()["ok"])
        with pytest.raises(DeviceError, match="bus thread stopped"):
            driver.read_joints()
        with pytest.raises(DeviceError, match="bus thread stopped"):
            driver.command(np.zeros(16))
    finally:
        driver.stop()


def test_unknown_port_is_a_clear_error() -> None:
    with pytest.raises(DeviceError, match="cannot open the serial port /nonexistent/tty"):
        LeapHandDriver("/nonexistent/tty").start()
