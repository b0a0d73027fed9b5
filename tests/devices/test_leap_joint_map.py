"""The per-hand calibration tables between the menagerie model's joints and the LEAP hand's motor IDs."""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np
import pytest

from typetele.devices.errors import CalibrationTableError
from typetele.devices.leap.joint_map import load_joint_map
from typetele.robots.hands import load_hand


@pytest.mark.parametrize("hand", ["leap_right", "leap_left"])
def test_tables_follow_leap_hand_api_ordering(hand: str) -> None:
    table = load_joint_map(hand)
    ids = dict(zip(table.joint_names, table.motor_ids, strict=True))
    assert table.joint_names == load_hand(hand).joint_names
    # LEAP_Hand_API: per finger MCP side, MCP forward, PIP, DIP; the model puts flexion first
    for finger, base in (("if", 0), ("mf", 4), ("rf", 8)):
        assert [ids[f"{finger}_{j}"] for j in ("rot", "mcp", "pip", "dip")] == [base, base + 1, base + 2, base + 3]
    assert [ids[j] for j in ("th_cmc", "th_axl", "th_mcp", "th_ipl")] == [12, 13, 14, 15]
    assert np.allclose(table.offset, math.pi)  # the real hand reads pi when flat


def test_conversion_round_trips_and_uses_the_sign() -> None:
    table = load_joint_map("leap_left")
    q = np.random.default_rng(1).uniform(-1, 1, 16)
    assert table.to_model(table.to_motor(q)) == pytest.approx(q)
    k = table.joint_names.index("th_cmc")
    assert table.to_motor(q)[k] == pytest.approx(math.pi - q[k])
    assert table.to_motor(np.zeros(16)) == pytest.approx(np.full(16, math.pi))


def _write(tmp_path, motors, hand="leap_right"):
    path = tmp_path / "table.json"
    path.write_text(json.dumps({"hand": hand, "motors": motors}))
    return path


def _right_motors():
    text = resources.files("typetele.devices.leap").joinpath("calibration", "leap_right.json").read_text()
    return json.loads(text)["motors"]


def test_a_table_file_of_your_own(tmp_path) -> None:
    motors = _right_motors()
    motors[0]["offset_rad"] = 3.0
    table = load_joint_map(_write(tmp_path, motors))
    assert table.offset[table.joint_names.index(motors[0]["joint"])] == 3.0


@pytest.mark.parametrize(("change", "field", "words"), [
    (lambda m: m[1].update(id=0), "motors[1].id", "listed twice"),
    (lambda m: m[2].update(joint="if_knuckle"), "motors[2].joint", "valid: if_mcp"),
    (lambda m: m[3].update(sign=2), "motors[3].sign", "must be 1 or -1"),
    (lambda m: m[4].update(offset_rad="pi"), "motors[4].offset_rad", "finite number"),
    (lambda m: m.pop(), "motors", "no motor for joint(s) th_ipl"),
])
def test_bad_tables_name_file_field_and_valid_values(tmp_path, change, field, words) -> None:
    motors = _right_motors()
    change(motors)
    path = _write(tmp_path, motors)
    with pytest.raises(CalibrationTableError) as info:
        load_joint_map(path)
    message = str(info.value)
    assert message.startswith(f"{path}: field {field!r}") and words in message
    assert "\n" not in message


def test_missing_and_broken_files(tmp_path) -> None:
    with pytest.raises(CalibrationTableError, match="no such file; built-in tables: leap_left, leap_right"):
        load_joint_map(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(CalibrationTableError, match="not valid JSON"):
        load_joint_map(bad)
