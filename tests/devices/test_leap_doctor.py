"""``hw doctor`` checks of a LEAP hand's bus, against the emulated hand through the real dynamixel-sdk."""

from __future__ import annotations

import os

from typetele.devices.leap.doctor import check_leap, latency_timer_ms
from typetele.devices.leap.emulator import EmulatedLeapHand

KEYS = {"kind", "port", "ok", "read_hz", "errors"}


def test_healthy_hand(leap_hand: EmulatedLeapHand) -> None:
    report = check_leap(leap_hand.port, read_seconds=0.2)
    assert set(report) >= KEYS
    assert report["kind"] == "leap" and report["port"] == leap_hand.port
    assert report["ok"] and report["errors"] == []
    assert report["motors_found"] == list(range(16)) and report["motors_missing"] == []
    assert report["read_hz"] > 0
    assert report["latency_timer"] == "unknown" and report["latency_timer_ms"] is None  # a pty has none
    assert {m["return_delay_us"] for m in report["motors"]} == {0}


def test_missing_motor_and_error_bits_then_reboot() -> None:
    with EmulatedLeapHand(missing=[7], hardware_errors={3: 0x20, 11: 0x04 | 0x01}) as hand:
        report = check_leap(hand.port, read_seconds=0.1)
        assert not report["ok"]
        assert report["motors_missing"] == [7] and len(report["motors_found"]) == 15
        joined = " | ".join(report["errors"])
        assert "motor(s) 7 did not answer (15 of 16 found)" in joined
        assert "motor 3 hardware error: overload" in joined
        assert "motor 11 hardware error: input_voltage, overheating" in joined
        by_id = {m["id"]: m for m in report["motors"]}
        assert by_id[3]["hardware_error"] == ["overload"] and by_id[0]["hardware_error"] == []

        fixed = check_leap(hand.port, reboot=True, read_seconds=0.1)
        assert fixed["rebooted"] == [3, 11]
        assert all(m["hardware_error"] == [] for m in fixed["motors"])
        assert fixed["errors"] == ["motor(s) 7 did not answer (15 of 16 found)"]


def test_slow_return_delay_is_a_warning() -> None:
    with EmulatedLeapHand(return_delay=250) as hand:
        report = check_leap(hand.port, read_seconds=0.1)
        assert report["ok"]
        assert {m["return_delay_us"] for m in report["motors"]} == {500}
        assert any("return delay time is not 0" in w for w in report["warnings"])


def test_no_hand_on_the_port() -> None:
    with EmulatedLeapHand(ids=()) as hand:
        report = check_leap(hand.port, read_seconds=0.1)
    assert not report["ok"] and report["read_hz"] is None
    assert report["errors"][0].startswith("no motor answered at 4000000 bit/s")


def test_unopenable_port() -> None:
    report = check_leap("/nonexistent/ttyUSB9")
    assert not report["ok"] and "cannot open the serial port /nonexistent/ttyUSB9" in report["errors"][0]


def test_latency_timer_from_sysfs(tmp_path) -> None:
    """A sysfs tree made here stands in for /sys/bus/usb-serial (no USB adapter can be attached here)."""
    (tmp_path / "ttyUSB0").mkdir()
    (tmp_path / "ttyUSB0" / "latency_timer").write_text("16\n")
    link = tmp_path / "usb-FTDI_hand-if00-port0"
    os.symlink("ttyUSB0", link)  # like /dev/serial/by-id/... -> ../../ttyUSB0
    assert latency_timer_ms(str(link), sysfs=tmp_path) == 16
    assert latency_timer_ms("/dev/pts/99", sysfs=tmp_path) is None
    report = check_leap(str(link), sysfs=tmp_path)
    assert report["latency_timer"] == "16 ms"
    assert any("latency timer is 16 ms" in w and "echo 1" in w for w in report["warnings"])
