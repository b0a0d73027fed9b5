"""Protocols of the robot-side devices: an arm taking Cartesian twists, a PD hand, an RGB-D camera.

The simulated devices in :mod:`typetele.sim` and the real drivers (Kinova Kortex,
LEAP Dynamixel, RealSense) implement these. Poses are in the arm's base frame,
positions in metres, quaternions wxyz, joint vectors in the hand model's order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from typetele.core.pose import Pose

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (image ``width`` x ``height``)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> FloatArray:
        """(3, 3) camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class RGBDFrame:
    """One camera frame.

    Attributes:
        rgb: (H, W, 3) uint8.
        depth: (H, W) float32 metres along the optical axis; 0 where nothing was hit.
        intrinsics: the pinhole model of both images (they are registered).
        world_T_camera: camera pose, optical frame (x right, y down, z forward).
        stamp: capture time, s.
    """

    rgb: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32]
    intrinsics: CameraIntrinsics
    world_T_camera: Pose
    stamp: float

    def point_cloud(self, *, frame: str = "world", stride: int = 1) -> npt.NDArray[np.float32]:
        """(N, 3) points of the valid depth pixels, in ``"world"`` or ``"camera"`` (optical) frame."""
        k = self.intrinsics
        depth = self.depth[::stride, ::stride].astype(np.float64)
        v, u = np.mgrid[0 : self.depth.shape[0] : stride, 0 : self.depth.shape[1] : stride]
        valid = depth > 0
        z = depth[valid]
        x = (u[valid] + 0.5 - k.cx) / k.fx * z
        y = (v[valid] + 0.5 - k.cy) / k.fy * z
        points = np.stack([x, y, z], axis=1)
        if frame == "world":
            from typetele.core.rotations import quat_to_matrix

            points = points @ quat_to_matrix(self.world_T_camera.quat).T + self.world_T_camera.pos
        elif frame != "camera":
            from typetele.errors import UnknownNameError

            raise UnknownNameError("point cloud frame", frame, ("camera", "world"))
        return points.astype(np.float32)


@runtime_checkable
class ArmDriver(Protocol):
    """An arm under Cartesian velocity control (Kinova's twist interface).

    A driver should also have ``stop()`` (:class:`StoppableArmDriver`); one without it is
    stopped with a zero twist only.
    """

    def send_twist(self, linear: FloatArray, angular: FloatArray) -> None:
        """Command the tool frame's twist in the base frame: linear (3,) m/s, angular (3,) rad/s."""
        ...

    def read_pose(self) -> Pose:
        """The tool (wrist) pose ``base_T_tool`` now."""
        ...


@runtime_checkable
class StoppableArmDriver(ArmDriver, Protocol):
    """An :class:`ArmDriver` that can also brake at once (what a halted controller calls)."""

    def stop(self) -> None:
        """Stop the arm at once and hold it where it is (zero twist; on a Kinova, ``Base.Stop()``)."""
        ...


@runtime_checkable
class HandDriver(Protocol):
    """A hand under joint position PD control."""

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    def command(self, q: FloatArray) -> None:
        """Set PD targets, (n_joints,) rad."""
        ...

    def read_joints(self) -> FloatArray:
        """Measured joint angles, (n_joints,) rad."""
        ...

    def read_effort(self) -> FloatArray:
        """A current-like effort per joint, (n_joints,) N m (simulated: actuator torque)."""
        ...


@runtime_checkable
class Camera(Protocol):
    """An RGB-D camera."""

    @property
    def intrinsics(self) -> CameraIntrinsics: ...

    def read(self) -> RGBDFrame:
        """The latest registered RGB and depth images."""
        ...
