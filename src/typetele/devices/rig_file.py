"""The rig file: a TOML description of the real robot (ports, addresses, extrinsics, maps and limits).

Sections (see ``examples/rig.toml``): ``[rig]`` (``name``), ``[hands.<side>]`` (a LEAP
hand: ``port``, ``variant``, ``joint_map``, ``current_limit_ma``, ``joint_limits``),
``[arms.<side>]`` (a Kinova Gen3: ``ip``, ``bridge_python``, ``username``, ``password``,
``watchdog_s``, ``base_in_world``, ``workspace`` in the arm's base frame), ``[camera]``
(a RealSense: ``serial``, sizes, ``fps``, ``camera_in_world``, ``depth_range_m``) and
``[workspace]`` (a world-frame box, the point-cloud crop). Poses are
``{ pos = [x, y, z] (m), quat = [w, x, y, z] }``; angles are rad. Every problem is one
:class:`~typetele.devices.errors.RigFileError` naming the file, the field and what is valid.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.control.safety import WorkspaceBox
from typetele.devices.errors import CalibrationTableError, RigFileError
from typetele.devices.robot import Pose

FloatArray = npt.NDArray[np.float64]
SIDES = ("left", "right")
HAND_KINDS = ("leap",)
ARM_KINDS = ("kinova_gen3",)
CAMERA_KINDS = ("realsense",)


@dataclass(frozen=True)
class HandSpec:
    """A LEAP hand: serial ``port``, ``variant`` (lite/full), calibration ``joint_map`` (name or path),
    goal current ``current_limit_ma`` (mA), ``joint_limits`` (n, 2) rad in model order."""

    side: str
    port: str
    variant: str
    joint_map: str
    current_limit_ma: int
    joint_limits: FloatArray
    kind: str = "leap"


@dataclass(frozen=True)
class ArmSpec:
    """A Kinova Gen3: ``ip``, the bridge's Python, Kortex login, bridge watchdog (s), ``world_T_base``,
    and the ``workspace`` box of wrist targets in the arm's base frame (m)."""

    side: str
    ip: str
    bridge_python: str | None
    username: str
    password: str
    watchdog_s: float
    world_T_base: Pose
    workspace: WorkspaceBox | None
    kind: str = "kinova_gen3"


@dataclass(frozen=True)
class CameraSpec:
    """A RealSense: ``serial``, stream sizes (w, h), ``fps``, ``world_T_camera`` (optical frame), depth range (m)."""

    serial: str | None
    depth_size: tuple[int, int]
    color_size: tuple[int, int]
    fps: int
    world_T_camera: Pose
    depth_range: tuple[float, float]
    kind: str = "realsense"


@dataclass(frozen=True)
class RigSpec:
    """A whole rig as read from ``source``."""

    name: str
    source: str
    hands: dict[str, HandSpec] = field(default_factory=dict)
    arms: dict[str, ArmSpec] = field(default_factory=dict)
    camera: CameraSpec | None = None
    workspace: WorkspaceBox | None = None


def load_rig(path: str | Path) -> RigSpec:
    """Read and check a rig file."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise RigFileError(source, "(file)", "no such file")
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise RigFileError(source, "(file)", f"not valid TOML: {exc}") from exc
    return parse_rig(doc, source=source, base_dir=path.parent)


def parse_rig(doc: dict[str, Any], *, source: str = "<rig>", base_dir: Path | None = None) -> RigSpec:
    """Check a parsed rig document (``base_dir``: where relative paths in it start)."""
    r = _Reader(source, base_dir or Path.cwd())
    r.keys(doc, "", ("rig", "hands", "arms", "camera", "workspace"))
    rig = r.table(doc, "rig", required=False)
    r.keys(rig, "rig", ("name",))
    name = r.string(rig, "rig.name", default=Path(source).stem)
    hands_doc = r.table(doc, "hands", required=False)
    arms_doc = r.table(doc, "arms", required=False)
    r.keys(hands_doc, "hands", SIDES)
    r.keys(arms_doc, "arms", SIDES)
    hands = {side: r.hand(r.table(hands_doc, f"hands.{side}"), side) for side in SIDES if side in hands_doc}
    arms = {side: r.arm(r.table(arms_doc, f"arms.{side}"), side) for side in SIDES if side in arms_doc}
    camera = r.camera(r.table(doc, "camera")) if "camera" in doc else None
    workspace = r.box(r.table(doc, "workspace"), "workspace") if "workspace" in doc else None
    if not hands and not arms and camera is None:
        raise RigFileError(source, "(file)", "describes no device; add [hands.<side>], [arms.<side>] or [camera]")
    return RigSpec(name=name, source=source, hands=hands, arms=arms, camera=camera, workspace=workspace)


class _Reader:
    """Field checks that raise :class:`RigFileError` with the dotted field name."""

    def __init__(self, source: str, base_dir: Path) -> None:
        self.source, self.base_dir = source, base_dir

    def fail(self, field_name: str, problem: str) -> RigFileError:
        return RigFileError(self.source, field_name, problem)

    # ------------------------------------------------------------ primitives
    def keys(self, table: dict[str, Any], where: str, valid: tuple[str, ...]) -> None:
        for key in table:
            if key not in valid:
                name = f"{where}.{key}" if where else key
                raise self.fail(name, f"unknown key; valid here: {', '.join(valid)}")

    def table(self, doc: dict[str, Any], name: str, *, required: bool = True) -> dict[str, Any]:
        key = name.rsplit(".", 1)[-1]
        value = doc.get(key)
        if value is None:
            if required:
                raise self.fail(name, "missing table")
            return {}
        if not isinstance(value, dict):
            raise self.fail(name, f"must be a table, got {type(value).__name__}")
        return value

    def _get(self, table: dict[str, Any], name: str, default: Any) -> Any:
        key = name.rsplit(".", 1)[-1]
        if key not in table:
            if default is _REQUIRED:
                raise self.fail(name, "missing")
            return default
        return table[key]

    def string(self, table: dict[str, Any], name: str, *, default: Any = None) -> Any:
        value = self._get(table, name, _REQUIRED if default is None else default)
        if not isinstance(value, str) or not value.strip():
            raise self.fail(name, f"must be a non-empty string, got {value!r}")
        return value

    def optional_string(self, table: dict[str, Any], name: str) -> str | None:
        value = self._get(table, name, None)
        if value is None:
            return None
        if not isinstance(value, str) or not value.strip():
            raise self.fail(name, f"must be a non-empty string, got {value!r}")
        return value

    def choice(self, table: dict[str, Any], name: str, valid: tuple[str, ...], *, default: str | None = None) -> str:
        value = self._get(table, name, _REQUIRED if default is None else default)
        if value not in valid:
            raise self.fail(name, f"{value!r} is not valid; valid: {', '.join(valid)}")
        return value

    def number(self, table: dict[str, Any], name: str, *, default: Any = None, low: float = -math.inf,
               high: float = math.inf, integer: bool = False) -> Any:
        value = self._get(table, name, _REQUIRED if default is None else default)
        ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok_type or not math.isfinite(value):
            raise self.fail(name, f"must be {'an integer' if integer else 'a number'}, got {value!r}")
        if not low <= value <= high:
            raise self.fail(name, f"{value} is outside [{low:g}, {high:g}]")
        return value

    def vector(self, value: Any, name: str, n: int) -> FloatArray:
        if (not isinstance(value, list) or len(value) != n
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
                or not all(math.isfinite(v) for v in value)):
            raise self.fail(name, f"must be a list of {n} finite numbers, got {value!r}")
        return np.array(value, dtype=np.float64)

    def pose(self, table: dict[str, Any], name: str) -> Pose:
        value = self._get(table, name, _REQUIRED)
        if not isinstance(value, dict):
            raise self.fail(name, "must be { pos = [x, y, z] (m), quat = [w, x, y, z] }")
        self.keys(value, name, ("pos", "quat"))
        pos = self.vector(value.get("pos"), f"{name}.pos", 3)
        quat = self.vector(value.get("quat", [1.0, 0.0, 0.0, 0.0]), f"{name}.quat", 4)
        if abs(np.linalg.norm(quat) - 1.0) > 1e-3:
            raise self.fail(f"{name}.quat", f"must be a unit quaternion [w, x, y, z], norm is "
                                            f"{np.linalg.norm(quat):.4f}")
        return Pose(pos, quat)

    def box(self, table: dict[str, Any], name: str) -> WorkspaceBox:
        self.keys(table, name, ("lower", "upper"))
        lower = self.vector(self._get(table, f"{name}.lower", _REQUIRED), f"{name}.lower", 3)
        upper = self.vector(self._get(table, f"{name}.upper", _REQUIRED), f"{name}.upper", 3)
        if np.any(lower >= upper):
            raise self.fail(name, f"needs lower < upper on every axis, got {lower.tolist()} and {upper.tolist()}")
        return WorkspaceBox(lower, upper)

    def size(self, table: dict[str, Any], name: str, default: tuple[int, int]) -> tuple[int, int]:
        value = self._get(table, name, list(default))
        if (not isinstance(value, list) or len(value) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value)):
            raise self.fail(name, f"must be [width, height] in pixels, got {value!r}")
        return int(value[0]), int(value[1])

    # ------------------------------------------------------------ devices
    def hand(self, t: dict[str, Any], side: str) -> HandSpec:
        where = f"hands.{side}"
        self.keys(t, where, ("kind", "port", "variant", "joint_map", "current_limit_ma", "joint_limits"))
        self.choice(t, f"{where}.kind", HAND_KINDS, default="leap")
        port = self.string(t, f"{where}.port")
        from typetele.devices.leap.driver import CURRENT_LIMIT_MA

        variant = self.choice(t, f"{where}.variant", tuple(CURRENT_LIMIT_MA), default="lite")
        joint_map = self.string(t, f"{where}.joint_map", default=f"leap_{side}")
        from typetele.devices.leap.joint_map import BUILT_IN, load_joint_map

        if joint_map not in BUILT_IN:
            joint_map = str((self.base_dir / joint_map).resolve())
        try:
            table = load_joint_map(joint_map)
        except CalibrationTableError as exc:
            raise self.fail(f"{where}.joint_map", f"{exc} (built-in: {', '.join(BUILT_IN)})") from exc
        current = self.number(t, f"{where}.current_limit_ma", default=CURRENT_LIMIT_MA[variant], low=1,
                              high=2000, integer=True)
        from typetele.robots.hands import load_hand

        limits = load_hand(table.hand).joint_limits.copy()
        overrides = t.get("joint_limits", {})
        if not isinstance(overrides, dict):
            raise self.fail(f"{where}.joint_limits", "must be a table: joint = [low, high] (rad)")
        for joint, value in overrides.items():
            name = f"{where}.joint_limits.{joint}"
            if joint not in table.joint_names:
                raise self.fail(name, f"not a joint of {table.hand}; valid: {', '.join(table.joint_names)}")
            low, high = self.vector(value, name, 2)
            k = table.joint_names.index(joint)
            model_low, model_high = limits[k]
            if not model_low <= low < high <= model_high:
                raise self.fail(name, f"[{low}, {high}] must be increasing and within the model's "
                                      f"[{model_low}, {model_high}] rad")
            limits[k] = (low, high)
        return HandSpec(side=side, port=port, variant=variant, joint_map=joint_map, current_limit_ma=int(current),
                        joint_limits=limits)

    def arm(self, t: dict[str, Any], side: str) -> ArmSpec:
        where = f"arms.{side}"
        self.keys(t, where, ("kind", "ip", "bridge_python", "username", "password", "watchdog_s", "base_in_world",
                             "workspace"))
        self.choice(t, f"{where}.kind", ARM_KINDS, default="kinova_gen3")
        ip = self.string(t, f"{where}.ip")
        import ipaddress

        try:
            ipaddress.ip_address(ip)
        except ValueError as exc:
            raise self.fail(f"{where}.ip", f"{ip!r} is not an IP address (e.g. 192.168.1.10)") from exc
        python = self.optional_string(t, f"{where}.bridge_python")
        if python is not None:  # relative to the rig file; not resolved (a venv's python is a symlink)
            python = str(self.base_dir / Path(python).expanduser())
        workspace = self.box(self.table(t, f"{where}.workspace"), f"{where}.workspace") if "workspace" in t else None
        return ArmSpec(
            side=side, ip=ip, bridge_python=python,
            username=self.string(t, f"{where}.username", default="admin"),
            password=self.string(t, f"{where}.password", default="admin"),
            watchdog_s=float(self.number(t, f"{where}.watchdog_s", default=0.2, low=0.01, high=2.0)),
            world_T_base=self.pose(t, f"{where}.base_in_world"),
            workspace=workspace,
        )

    def camera(self, t: dict[str, Any]) -> CameraSpec:
        self.keys(t, "camera", ("kind", "serial", "depth_size", "color_size", "fps", "camera_in_world",
                                "depth_range_m"))
        self.choice(t, "camera.kind", CAMERA_KINDS, default="realsense")
        serial = t.get("serial")
        if serial is not None and not (isinstance(serial, str) and serial.strip()):
            raise self.fail("camera.serial", f"must be the serial number as a string (quote it), got {serial!r}")
        near, far = self.vector(t.get("depth_range_m", [0.01, 3.0]), "camera.depth_range_m", 2)
        if not 0 <= near < far:
            raise self.fail("camera.depth_range_m", f"needs 0 <= near < far, got [{near}, {far}]")
        return CameraSpec(
            serial=serial,
            depth_size=self.size(t, "camera.depth_size", (1024, 768)),
            color_size=self.size(t, "camera.color_size", (960, 540)),
            fps=int(self.number(t, "camera.fps", default=30, low=1, high=120, integer=True)),
            world_T_camera=self.pose(t, "camera.camera_in_world"),
            depth_range=(float(near), float(far)),
        )


_REQUIRED = object()
