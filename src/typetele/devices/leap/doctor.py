"""Checks of a LEAP hand's bus for ``typetele hw doctor``: motors, error bits, latency timer, read rate.

Reads top out near 30 Hz unless the USB serial adapter's latency timer is 1 ms and
every motor's Return Delay Time is 0 (LEAP_Hand_API's README; LEAP_Hand_API#8), so
both are reported. Nothing is written except a REBOOT of motors in error when asked.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from typetele.devices.errors import DeviceError
from typetele.devices.leap.bus import DynamixelBus
from typetele.devices.leap.control_table import (
    ALERT_BIT,
    PRESENT_BLOCK_ADDRESS,
    PRESENT_BLOCK_SIZE,
    RETURN_DELAY_UNIT_S,
    hardware_error_names,
)

SYSFS_USB_SERIAL = Path("/sys/bus/usb-serial/devices")


def latency_timer_ms(port: str, sysfs: Path = SYSFS_USB_SERIAL) -> int | None:
    """The USB serial adapter's latency timer behind ``port``, ms; ``None`` when unknown (a pty, no sysfs)."""
    tty = os.path.basename(os.path.realpath(port))
    path = sysfs / tty / "latency_timer"
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


def check_leap(port: str, *, ids: Sequence[int] = tuple(range(16)), baudrate: int = 4_000_000,
               reboot: bool = False, read_seconds: float = 1.0, sysfs: Path = SYSFS_USB_SERIAL) -> dict[str, Any]:
    """Check one LEAP hand's bus.

    Returns ``{"kind": "leap", "port", "ok", "read_hz", "errors": [...], "warnings": [...],
    "motors_found", "motors_missing", "motors": [{"id", "model", "hardware_error", "return_delay_us"}],
    "latency_timer_ms", "latency_timer", "rebooted"}``. ``ok`` means every motor answers and none is in
    error; ``read_hz`` is the measured rate of 16-motor sync reads of current, velocity and position.
    """
    report: dict[str, Any] = {"kind": "leap", "port": port, "ok": False, "read_hz": None, "errors": [],
                              "warnings": [], "baudrate": baudrate, "motors_found": [], "motors_missing": [],
                              "motors": [], "rebooted": []}
    errors, warnings = report["errors"], report["warnings"]
    latency = latency_timer_ms(port, sysfs)
    report["latency_timer_ms"] = latency
    report["latency_timer"] = "unknown" if latency is None else f"{latency} ms"
    if latency is not None and latency > 1:
        tty = os.path.basename(os.path.realpath(port))
        warnings.append(f"latency timer is {latency} ms: reads top out near {1000 // (2 * latency)} Hz; set it "
                        f"to 1 ms: echo 1 | sudo tee {sysfs / tty / 'latency_timer'}")
    try:
        bus = DynamixelBus(port, baudrate).open()
    except DeviceError as exc:
        errors.append(str(exc))
        return report
    try:
        _check_motors(bus, list(ids), report, reboot)
        if report["motors_found"]:
            report["read_hz"] = _read_rate(bus, report["motors_found"], read_seconds, report)
    except DeviceError as exc:
        errors.append(str(exc))
    finally:
        bus.close()
    report["ok"] = not errors
    return report


def _check_motors(bus: DynamixelBus, ids: list[int], report: dict[str, Any], reboot: bool) -> None:
    errors, warnings = report["errors"], report["warnings"]
    found = bus.scan(ids)
    in_error = [i for i, (model, err) in found.items() if model is not None and err & ALERT_BIT]
    if reboot and in_error:
        for dxl_id in in_error:
            answered, _ = bus.reboot(dxl_id)
            if answered:
                report["rebooted"].append(dxl_id)
        time.sleep(0.2)  # the motors restart
        found.update(bus.scan(in_error))
    report["motors_found"] = [i for i, (model, _) in found.items() if model is not None]
    report["motors_missing"] = [i for i, (model, _) in found.items() if model is None]
    if not report["motors_found"]:
        errors.append(f"no motor answered at {bus.baudrate} bit/s: check the hand's power supply, the cable, "
                      "the port and the motors' baud rate")
        return
    if report["motors_missing"]:
        errors.append(f"motor(s) {', '.join(map(str, report['motors_missing']))} did not answer "
                      f"({len(report['motors_found'])} of {len(ids)} found)")
    slow = []
    for dxl_id in report["motors_found"]:
        model, status = found[dxl_id]
        bits, _ = bus.read(dxl_id, "hardware_error_status")
        delay, _ = bus.read(dxl_id, "return_delay_time")
        names = hardware_error_names(bits) if bits else []
        if status & ALERT_BIT and not names:
            names = ["unknown"]
        delay_us = None if delay is None else round(delay * RETURN_DELAY_UNIT_S * 1e6)
        report["motors"].append({"id": dxl_id, "model": model, "hardware_error": names,
                                 "return_delay_us": delay_us})
        if names:
            hint = "" if reboot else " (reboot it with --reboot once the cause is gone)"
            errors.append(f"motor {dxl_id} hardware error: {', '.join(names)}{hint}")
        if delay_us:
            slow.append(dxl_id)
    if slow:
        warnings.append(f"return delay time is not 0 on motor(s) {', '.join(map(str, slow))}: set register 9 "
                        "to 0 (torque off) for faster reads")


def _read_rate(bus: DynamixelBus, ids: list[int], seconds: float, report: dict[str, Any]) -> float:
    """Sync reads of the present block per second over about ``seconds``; incomplete ones are a warning
    (a noisy cable, or a busy host) unless none completes."""
    count, failed = 0, 0
    start = time.perf_counter()
    while True:
        result = bus.sync_read(PRESENT_BLOCK_ADDRESS, PRESENT_BLOCK_SIZE, ids)
        count += 1
        failed += bool(result.missing or result.corrupt)
        elapsed = time.perf_counter() - start
        if elapsed >= seconds or count >= 2000:
            break
    report["read_failures"] = failed
    if failed == count:
        report["errors"].append(f"none of {count} sync reads of {len(ids)} motors completed")
    elif failed:
        report["warnings"].append(f"{failed} of {count} sync reads were incomplete or corrupted")
    return round(count / elapsed, 1)
