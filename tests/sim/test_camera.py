"""The simulated L515: intrinsics, metric depth of a known plane, point cloud in the world frame."""

import mujoco
import numpy as np
import pytest

from typetele.sim.camera import SimCamera, l515_intrinsics


@pytest.fixture(scope="module")
def plane_camera():
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1], rgba=[0.5, 0.5, 0.5, 1])
    # 1.2 m above the floor plane, looking straight down
    spec.worldbody.add_camera(name="l515", pos=[0.3, -0.2, 1.2], quat=[1, 0, 0, 0], fovy=55.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = SimCamera(model, data, "l515", clock=lambda: 7.0)
    yield camera
    camera.close()


def test_intrinsics_match_the_l515_depth_stream():
    k = l515_intrinsics()
    assert (k.width, k.height) == (640, 480)
    assert k.fx == k.fy and 440 < k.fx < 480
    fov_h = np.degrees(2 * np.arctan(k.width / 2 / k.fx))
    assert fov_h == pytest.approx(70.0, abs=1.5)


def test_depth_of_a_known_plane(plane_camera):
    frame = plane_camera.read()
    assert frame.rgb.shape == (480, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (480, 640)
    np.testing.assert_allclose(frame.depth, 1.2, atol=2e-3)  # depth is along the optical axis
    assert frame.stamp == 7.0


def test_point_cloud_lies_on_the_plane_in_the_world_frame(plane_camera):
    frame = plane_camera.read()
    world = frame.point_cloud(stride=8)
    assert world.shape[1] == 3 and len(world) == 60 * 80
    np.testing.assert_allclose(world[:, 2], 0.0, atol=3e-3)
    # the footprint is centred under the camera and as wide as the field of view
    assert world[:, 0].mean() == pytest.approx(0.3, abs=0.01)
    assert world[:, 1].mean() == pytest.approx(-0.2, abs=0.01)
    half_width = 1.2 * np.tan(np.radians(35.0))
    assert np.ptp(world[:, 0]) == pytest.approx(2 * half_width, rel=0.03)
    camera_frame = frame.point_cloud(frame="camera", stride=8)
    np.testing.assert_allclose(camera_frame[:, 2], 1.2, atol=2e-3)
