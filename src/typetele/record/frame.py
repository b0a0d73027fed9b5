"""One recorded frame, and the 44-value layout of its proprioception and action.

State and action share one layout (world frame, SI units)::

    [ 0: 3] left arm wrist position x, y, z           m
    [ 3: 6] left arm wrist orientation, rotation vector (axis * angle)  rad
    [ 6: 9] right arm wrist position                  m
    [ 9:12] right arm wrist orientation, rotation vector  rad
    [12:28] left hand 16 joints, model order          rad
    [28:44] right hand 16 joints, model order         rad

The orientation is a rotation vector (not Euler angles): it has no gimbal lock and
no angle-order convention; :func:`unpack_poses` turns it back into wxyz quaternions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.devices.robot import Pose
from typetele.record.errors import FrameError

FloatArray = npt.NDArray[np.float64]
F32Array = npt.NDArray[np.float32]

SIDES = ("left", "right")
N_HAND_JOINTS = 16
STATE_DIM = 2 * 6 + 2 * N_HAND_JOINTS  # 44
N_POINTS = 4096
#: Name of each of the 44 values, in order (hand joints as j00..j15 of the model's order).
STATE_FIELDS: tuple[str, ...] = (
    *(f"{side}_arm_{axis}" for side in SIDES for axis in ("x", "y", "z", "rx", "ry", "rz")),
    *(f"{side}_hand_j{i:02d}" for side in SIDES for i in range(N_HAND_JOINTS)),
)


def fits_recording(n_joints: int) -> bool:
    """Whether a hand with ``n_joints`` joints fits the (44,) recording layout (:data:`N_HAND_JOINTS` a hand)."""
    return n_joints == N_HAND_JOINTS


def state_fields(hand_joint_names: Sequence[str] | None = None) -> tuple[str, ...]:
    """The 44 field names, with the hand joints named by ``hand_joint_names`` (16) when given."""
    if hand_joint_names is None:
        return STATE_FIELDS
    if len(hand_joint_names) != N_HAND_JOINTS:
        raise FrameError(f"hand_joint_names: expected {N_HAND_JOINTS} names, got {len(hand_joint_names)}")
    return (*STATE_FIELDS[:12], *(f"{side}_hand_{n}" for side in SIDES for n in hand_joint_names))


def pack_state(left_arm: Pose, right_arm: Pose, left_hand: npt.ArrayLike, right_hand: npt.ArrayLike) -> F32Array:
    """(44,) float32 in the layout above from two wrist poses (world) and two (16,) rad joint vectors."""
    from typetele.control.rotations import quat_to_rotvec

    hands = [np.asarray(h, dtype=np.float64).reshape(-1) for h in (left_hand, right_hand)]
    for side, q in zip(SIDES, hands, strict=True):
        if q.shape != (N_HAND_JOINTS,):
            raise FrameError(f"{side} hand: expected {N_HAND_JOINTS} joint angles (rad), got {q.shape[0]}")
    parts = [left_arm.pos, quat_to_rotvec(left_arm.quat), right_arm.pos, quat_to_rotvec(right_arm.quat), *hands]
    return np.concatenate(parts).astype(np.float32)


def unpack_poses(state: npt.ArrayLike) -> tuple[Pose, Pose, FloatArray, FloatArray]:
    """Inverse of :func:`pack_state`: (left wrist, right wrist, left (16,) rad, right (16,) rad)."""
    from typetele.control.rotations import quat_from_rotvec

    s = np.asarray(state, dtype=np.float64).reshape(-1)
    if s.shape != (STATE_DIM,):
        raise FrameError(f"state: expected {STATE_DIM} values, got {s.shape[0]}")
    left = Pose(s[0:3], quat_from_rotvec(s[3:6]))
    right = Pose(s[6:9], quat_from_rotvec(s[9:12]))
    return left, right, s[12:28].copy(), s[28:44].copy()


@dataclass(frozen=True, eq=False)
class RecordFrame:
    """One frame of a demonstration.

    Attributes:
        point_cloud: (N, 3) float32 m, world frame, cropped and sampled (N = 4096 by default).
        state: (44,) float32 measured proprioception, layout in the module docstring.
        action: (44,) float32 commanded targets, same layout.
        types: (left, right) manipulation type ids; ``None`` for a hand without a type.
        timestamp: s, on the recorder's clock (simulated time for the sim recorder).
        rgb: (H, W, 3) uint8, or ``None`` when RGB is not recorded.
    """

    point_cloud: F32Array
    state: F32Array
    action: F32Array
    types: tuple[str | None, str | None]
    timestamp: float
    rgb: npt.NDArray[np.uint8] | None = None

    def __post_init__(self) -> None:
        pc = np.asarray(self.point_cloud, dtype=np.float32)
        if pc.ndim != 2 or pc.shape[1] != 3:
            raise FrameError(f"point_cloud: expected (N, 3) metres, got shape {pc.shape}")
        object.__setattr__(self, "point_cloud", pc)
        for name in ("state", "action"):
            value = np.asarray(getattr(self, name), dtype=np.float32).reshape(-1)
            if value.shape != (STATE_DIM,):
                raise FrameError(f"{name}: expected {STATE_DIM} values, got {value.shape[0]}")
            object.__setattr__(self, name, value)
        if len(self.types) != 2:
            raise FrameError(f"types: expected (left, right), got {self.types!r}")
        if self.rgb is not None:
            rgb = np.asarray(self.rgb)
            if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
                raise FrameError(f"rgb: expected (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
        if not np.isfinite(self.timestamp):
            raise FrameError(f"timestamp: expected a finite time in s, got {self.timestamp!r}")
