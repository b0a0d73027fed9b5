"""``typetele hw doctor``: check each device of a rig (or one LEAP port) and report ``{"devices": [...]}``.

Every device entry has ``kind``, ``port`` (serial device, ``ip:port`` or camera serial),
``ok``, ``read_hz`` (measured, or ``None`` where nothing is timed) and ``errors``.
"""

from __future__ import annotations

import socket
from typing import Any

from typetele.devices.errors import DeviceError
from typetele.devices.rig_file import ArmSpec, CameraSpec, RigSpec


def check_kinova(arm: ArmSpec, *, timeout: float = 1.0) -> dict[str, Any]:
    """Whether the arm's Kortex TCP port answers, and whether the bridge's Python has kortex_api."""
    from typetele.devices.kinova.bridge import TCP_PORT

    report: dict[str, Any] = {"kind": "kinova_gen3", "port": f"{arm.ip}:{TCP_PORT}", "side": arm.side, "ok": False,
                              "read_hz": None, "errors": [], "warnings": []}
    try:
        with socket.create_connection((arm.ip, TCP_PORT), timeout=timeout):
            pass
    except OSError as exc:
        report["errors"].append(f"the arm at {arm.ip}:{TCP_PORT} is not reachable: {exc}")
    if arm.bridge_python is None:
        report["warnings"].append(f"arms.{arm.side}.bridge_python is not set: the bridge would run under this "
                                  "Python")
    else:
        problem = _kortex_importable(arm.bridge_python)
        if problem:
            report["errors"].append(problem)
    report["ok"] = not report["errors"]
    return report


def _kortex_importable(python: str) -> str | None:
    import subprocess

    try:
        done = subprocess.run([python, "-c", "import kortex_api"], capture_output=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"the bridge's Python {python} cannot run: {exc}"
    if done.returncode != 0:
        return f"the bridge's Python {python} has no kortex_api: install the wheel there (see the bridge's help)"
    return None


def check_realsense(camera: CameraSpec) -> dict[str, Any]:
    """Whether pyrealsense2 is installed and the camera with the rig's serial is connected."""
    report: dict[str, Any] = {"kind": "realsense", "port": camera.serial, "ok": False, "read_hz": None,
                              "errors": [], "warnings": []}
    from typetele.devices.realsense import list_cameras

    try:
        cameras = list_cameras()
    except DeviceError as exc:
        report["errors"].append(str(exc))
        return report
    report["found"] = cameras
    serials = [c["serial"] for c in cameras]
    if not cameras:
        report["errors"].append("no RealSense camera is connected")
    elif camera.serial is not None and camera.serial not in serials:
        report["errors"].append(f"no camera with serial {camera.serial}; found {', '.join(serials)}")
    report["ok"] = not report["errors"]
    return report


def doctor_rig(rig: RigSpec, *, reboot: bool = False, read_seconds: float = 1.0) -> dict[str, Any]:
    """Check every device of ``rig``: hands, then arms, then the camera."""
    from typetele.devices.leap.doctor import check_leap
    from typetele.devices.leap.joint_map import load_joint_map

    devices = []
    for side, hand in rig.hands.items():
        ids = sorted(load_joint_map(hand.joint_map).motor_ids)
        devices.append({**check_leap(hand.port, ids=ids, reboot=reboot, read_seconds=read_seconds), "side": side})
    devices += [check_kinova(arm) for arm in rig.arms.values()]
    if rig.camera is not None:
        devices.append(check_realsense(rig.camera))
    return {"rig": rig.name, "devices": devices}


def doctor_leap(ports: list[str], *, reboot: bool = False, read_seconds: float = 1.0) -> dict[str, Any]:
    """Check LEAP hands on the given serial ports (IDs 0-15)."""
    from typetele.devices.leap.doctor import check_leap

    return {"devices": [check_leap(port, reboot=reboot, read_seconds=read_seconds) for port in ports]}
