"""The rig file (TOML): the shipped example loads, and every mistake is one line naming file, field and fix."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from typetele.devices.errors import RigFileError
from typetele.devices.rig_file import load_rig
from typetele.robots.hands import load_hand

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "rig.toml"

MINIMAL = """
[hands.right]
port = "/dev/ttyUSB0"
"""


def test_example_rig_loads() -> None:
    rig = load_rig(EXAMPLE)
    assert rig.name == "bimanual-gen3-leap"
    assert set(rig.hands) == set(rig.arms) == {"left", "right"}
    right = rig.hands["right"]
    assert right.variant == "lite" and right.current_limit_ma == 350 and right.joint_map == "leap_right"
    model = load_hand("leap_right")
    k = model.joint_names.index("th_cmc")
    assert right.joint_limits[k] == pytest.approx([-0.3, 1.9])
    others = [i for i in range(16) if i != k]
    assert np.array_equal(right.joint_limits[others], model.joint_limits[others])
    left_arm = rig.arms["left"]
    assert left_arm.ip == "192.168.1.10" and left_arm.watchdog_s == 0.2
    assert left_arm.world_T_base.pos == pytest.approx([0.0, 0.32, 0.0])
    assert left_arm.bridge_python.endswith("kortex-venv/bin/python") and "~" not in left_arm.bridge_python
    assert left_arm.workspace.contains(np.array([0.5, 0.0, 0.3]))
    cam = rig.camera
    assert cam.serial == "f0000000" and cam.color_size == (960, 540) and cam.depth_size == (1024, 768)
    assert np.linalg.norm(cam.world_T_camera.quat) == pytest.approx(1.0)
    assert rig.workspace.contains(np.array([0.5, 0.0, 0.1]))


def test_defaults_of_a_minimal_rig(tmp_path) -> None:
    path = tmp_path / "one_hand.toml"
    path.write_text(MINIMAL)
    rig = load_rig(path)
    hand = rig.hands["right"]
    assert rig.name == "one_hand" and rig.arms == {} and rig.camera is None
    assert (hand.variant, hand.current_limit_ma, hand.joint_map) == ("lite", 350, "leap_right")


def test_full_variant_defaults_to_550_ma(tmp_path) -> None:
    path = tmp_path / "rig.toml"
    path.write_text(MINIMAL + 'variant = "full"\n')
    assert load_rig(path).hands["right"].current_limit_ma == 550


def test_joint_map_file_beside_the_rig(tmp_path) -> None:
    from importlib import resources

    table = resources.files("typetele.devices.leap").joinpath("calibration", "leap_right.json").read_text()
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "mine.json").write_text(table)
    path = tmp_path / "rig.toml"
    path.write_text(MINIMAL + 'joint_map = "maps/mine.json"\n')
    assert load_rig(path).hands["right"].joint_map == str(tmp_path / "maps" / "mine.json")


ARM = """
[arms.left]
ip = "192.168.1.10"
base_in_world = { pos = [0.0, 0.3, 0.0], quat = [1.0, 0.0, 0.0, 0.0] }
"""


@pytest.mark.parametrize(("text", "field", "words"), [
    (MINIMAL + 'variant = "big"\n', "hands.right.variant", "'big' is not valid; valid: lite, full"),
    (MINIMAL + "speed = 3\n", "hands.right.speed", "unknown key; valid here: kind, port"),
    ("[hands.middle]\nport = 'x'\n", "hands.middle", "unknown key; valid here: left, right"),
    ("[hands.right]\nvariant = 'lite'\n", "hands.right.port", "missing"),
    (MINIMAL + "current_limit_ma = 9000\n", "hands.right.current_limit_ma", "outside [1, 2000]"),
    (MINIMAL + 'joint_map = "leap_middle"\n', "hands.right.joint_map", "built-in: leap_left, leap_right"),
    (MINIMAL + "joint_limits = { if_mcp = [-1.0, 1.0] }\n", "hands.right.joint_limits.if_mcp",
     "within the model's [-0.314, 2.23] rad"),
    (MINIMAL + "joint_limits = { if_knee = [0.0, 1.0] }\n", "hands.right.joint_limits.if_knee",
     "valid: if_mcp, if_rot"),
    (ARM.replace("192.168.1.10", "robot.local"), "arms.left.ip", "is not an IP address"),
    (ARM.replace("quat = [1.0, 0.0, 0.0, 0.0]", "quat = [1.0, 1.0, 0.0, 0.0]"), "arms.left.base_in_world.quat",
     "must be a unit quaternion [w, x, y, z], norm is 1.4142"),
    (ARM.replace("pos = [0.0, 0.3, 0.0]", "pos = [0.0, 0.3]"), "arms.left.base_in_world.pos",
     "must be a list of 3 finite numbers"),
    (ARM + "workspace = { lower = [0.5, 0, 0], upper = [0.2, 1, 1] }\n", "arms.left.workspace",
     "needs lower < upper"),
    (ARM + "watchdog_s = 5\n", "arms.left.watchdog_s", "outside [0.01, 2]"),
    ("[camera]\nserial = 123\ncamera_in_world = { pos = [0, 0, 1] }\n", "camera.serial", "as a string"),
    ("[camera]\nserial = 'f1'\n", "camera.camera_in_world", "missing"),
    ("[camera]\ncamera_in_world = { pos = [0, 0, 1] }\ncolor_size = [960]\n", "camera.color_size",
     "[width, height] in pixels"),
    ("[rig]\nname = 'empty'\n", "(file)", "describes no device"),
    ("hands = 3\n", "hands", "must be a table"),
    ("[hands.right\n", "(file)", "not valid TOML"),
])
def test_mistakes_are_one_line_with_file_and_field(tmp_path, text: str, field: str, words: str) -> None:
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(RigFileError) as info:
        load_rig(path)
    message = str(info.value)
    assert message.startswith(f"{path}: field {field!r}: "), message
    assert words in message, message
    assert "\n" not in message


def test_missing_file(tmp_path) -> None:
    with pytest.raises(RigFileError, match="no such file"):
        load_rig(tmp_path / "nope.toml")
