"""The per-hand calibration table between the hand model's joints and a LEAP hand's motors.

A table (JSON, ``calibration/<hand>.json`` in this package, or a file of the same form)
lists each motor: its ``id``, the model ``joint`` it drives, a ``sign`` (+1 or -1) and
an ``offset_rad``, so that ``motor angle = sign * model angle + offset_rad``. The
shipped tables put the LEAP hand's flat pose (pi rad on every motor) at the model's zero.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt

from typetele.devices.errors import CalibrationTableError

FloatArray = npt.NDArray[np.float64]

#: The calibration tables shipped with the package, by hand model name.
BUILT_IN = ("leap_left", "leap_right")


@dataclass(frozen=True)
class JointMap:
    """Motor <-> model joint conversion of one hand.

    Attributes:
        hand: hand model name (``leap_right``...).
        joint_names: model joints in the model's order, (n,).
        motor_ids: the motor driving each model joint, (n,).
        sign: +1 or -1 per model joint, (n,).
        offset: motor angle at the model's zero per model joint, (n,) rad.
        source: where the table was read from.
    """

    hand: str
    joint_names: tuple[str, ...]
    motor_ids: tuple[int, ...]
    sign: FloatArray
    offset: FloatArray
    source: str = ""

    def to_motor(self, q: FloatArray) -> FloatArray:
        """Model joint angles (n,) rad (model order) -> motor angles (n,) rad (same order)."""
        return self.sign * np.asarray(q, dtype=np.float64) + self.offset

    def to_model(self, motor: FloatArray) -> FloatArray:
        """Motor angles (n,) rad (model order) -> model joint angles (n,) rad."""
        return (np.asarray(motor, dtype=np.float64) - self.offset) * self.sign

    def rate_to_model(self, motor_rate: FloatArray) -> FloatArray:
        """Motor velocities or efforts (n,) -> model sign convention (n,)."""
        return np.asarray(motor_rate, dtype=np.float64) * self.sign


def load_joint_map(hand_or_path: str | Path, *, joint_names: tuple[str, ...] | None = None) -> JointMap:
    """Read a calibration table: a built-in name (``leap_right``, ``leap_left``) or a JSON file.

    Args:
        hand_or_path: the table.
        joint_names: the hand model's joint order; default that of the table's ``hand`` model.

    Raises:
        CalibrationTableError: naming the file, the field and what is valid.
    """
    text, source = _read(hand_or_path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CalibrationTableError(source, "(file)", f"not valid JSON: {exc}") from exc
    if not isinstance(doc, dict):
        raise CalibrationTableError(source, "(file)", "must be a JSON object with 'hand' and 'motors'")
    hand = doc.get("hand")
    if not isinstance(hand, str):
        raise CalibrationTableError(source, "hand", "must be a hand model name, e.g. 'leap_right'")
    if joint_names is None:
        from typetele.robots.hands import load_hand

        joint_names = load_hand(hand).joint_names
    motors = doc.get("motors")
    if not isinstance(motors, list) or not motors:
        raise CalibrationTableError(source, "motors", "must be a non-empty list of {id, joint, sign, offset_rad}")
    by_joint: dict[str, tuple[int, float, float]] = {}
    seen_ids: set[int] = set()
    for k, entry in enumerate(motors):
        field = f"motors[{k}]"
        if not isinstance(entry, dict):
            raise CalibrationTableError(source, field, "must be an object {id, joint, sign, offset_rad}")
        dxl_id, joint = entry.get("id"), entry.get("joint")
        sign, offset = entry.get("sign"), entry.get("offset_rad")
        if not isinstance(dxl_id, int) or isinstance(dxl_id, bool) or not 0 <= dxl_id <= 252:
            raise CalibrationTableError(source, f"{field}.id", f"{dxl_id!r} is not a motor ID 0-252")
        if dxl_id in seen_ids:
            raise CalibrationTableError(source, f"{field}.id", f"motor {dxl_id} is listed twice")
        if joint not in joint_names:
            raise CalibrationTableError(source, f"{field}.joint",
                                        f"{joint!r} is not a joint of {hand}; valid: {', '.join(joint_names)}")
        if joint in by_joint:
            raise CalibrationTableError(source, f"{field}.joint", f"joint {joint!r} is listed twice")
        if sign not in (1, -1):
            raise CalibrationTableError(source, f"{field}.sign", f"{sign!r} must be 1 or -1")
        if not isinstance(offset, (int, float)) or isinstance(offset, bool) or not np.isfinite(offset):
            raise CalibrationTableError(source, f"{field}.offset_rad", f"{offset!r} must be a finite number, rad")
        seen_ids.add(dxl_id)
        by_joint[joint] = (dxl_id, float(sign), float(offset))
    absent = [j for j in joint_names if j not in by_joint]
    if absent:
        raise CalibrationTableError(source, "motors", f"no motor for joint(s) {', '.join(absent)}")
    return JointMap(
        hand=hand,
        joint_names=tuple(joint_names),
        motor_ids=tuple(by_joint[j][0] for j in joint_names),
        sign=np.array([by_joint[j][1] for j in joint_names]),
        offset=np.array([by_joint[j][2] for j in joint_names]),
        source=source,
    )


def _read(hand_or_path: str | Path) -> tuple[str, str]:
    name = str(hand_or_path)
    if name in BUILT_IN:
        resource = resources.files("typetele.devices.leap").joinpath("calibration", f"{name}.json")
        return resource.read_text(encoding="utf-8"), f"calibration table {name}"
    path = Path(hand_or_path)
    if not path.is_file():
        raise CalibrationTableError(name, "(file)", f"no such file; built-in tables: {', '.join(BUILT_IN)}")
    return path.read_text(encoding="utf-8"), str(path)
