"""Pose is always a rigid transform: NaN, inf, zero quaternions and overflow are refused, and the bottom
layer imports nothing above it."""

import ast
from pathlib import Path

import numpy as np
import pytest

import typetele
from typetele.core.pose import Pose, PoseError, pose_problem
from typetele.errors import TypeteleError


@pytest.mark.parametrize(("pos", "quat", "what"), [
    ([np.nan, 0.0, 0.0], [1, 0, 0, 0], "position"),
    ([0.0, np.inf, 0.0], [1, 0, 0, 0], "position"),
    ([0.0, 0.0, float("1e400")], [1, 0, 0, 0], "position"),
    ([0.0, 0.0, 0.0], [np.nan, 0, 0, 0], "quaternion"),
    ([0.0, 0.0, 0.0], [1, -np.inf, 0, 0], "quaternion"),
    ([0.0, 0.0, 0.0], [0, 0, 0, 0], "zero"),
    ([0.0, 0.0, 0.0], [1e-9, 0, 0, 0], "zero"),
])
def test_a_pose_refuses_what_is_no_rigid_transform(pos, quat, what):
    with pytest.raises(PoseError, match=what) as info:
        Pose(pos, quat)
    assert isinstance(info.value, TypeteleError) and isinstance(info.value, ValueError)
    assert pose_problem(pos, quat) is not None


def test_wrong_shapes_are_a_pose_error():
    with pytest.raises(PoseError, match="3 numbers"):
        Pose([0.0, 0.0], [1, 0, 0, 0])
    with pytest.raises(PoseError, match="4 numbers"):
        Pose([0.0, 0.0, 0.0], "wxyz")


def test_valid_poses_are_normalised_and_own_their_numbers():
    huge = Pose([1e300, -1e300, 0.0], [1e300, 1e300, 0.0, 0.0])  # finite: scaled before normalising
    np.testing.assert_allclose(huge.quat, [np.sqrt(0.5), np.sqrt(0.5), 0, 0])
    pos = np.array([0.1, 0.2, 0.3])
    pose = Pose(pos, [2.0, 0.0, 0.0, 0.0])
    pos[0] = np.nan  # the caller's array changes afterwards: the pose does not
    assert np.isfinite(pose.pos).all() and pose.quat[0] == 1.0
    assert pose_problem([0, 0, 0], [1, 0, 0, 0]) is None


def test_composition_that_overflows_is_refused_not_carried():
    a = Pose([1.7e308, 0.0, 0.0], [1, 0, 0, 0])
    with pytest.raises(PoseError, match="not finite"):
        a.compose(a)  # 1.7e308 + 1.7e308 = inf


def test_old_import_paths_name_the_same_objects():
    from typetele import core
    from typetele.control import rotations as old_rotations
    from typetele.core import rotations
    from typetele.devices import robot

    for name in ("Pose", "PoseError", "ArmDriver", "HandDriver", "Camera", "CameraIntrinsics", "RGBDFrame"):
        assert getattr(robot, name) is getattr(core, name)
    assert old_rotations.quat_mul is rotations.quat_mul


def test_control_and_core_import_nothing_above_them():
    """core/ imports only typetele.errors and itself; control/ adds nothing but core/ and itself."""
    root = Path(typetele.__file__).parent
    allowed = {"core": ("typetele.core", "typetele.errors"),
               "control": ("typetele.core", "typetele.errors", "typetele.control")}
    for package, prefixes in allowed.items():
        for path in (root / package).glob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = [node.module or ""] if isinstance(node, ast.ImportFrom) else (
                    [a.name for a in node.names] if isinstance(node, ast.Import) else [])
                for name in names:
                    if name.startswith("typetele"):
                        assert name.startswith(prefixes), f"{package}/{path.name} imports {name}"
