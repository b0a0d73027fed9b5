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


def _sphere_mesh(radius: float, n_lon: int = 300, n_lat: int = 150) -> tuple[np.ndarray, np.ndarray]:
    """A dense UV sphere (poles excluded), outward-facing triangles."""
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 2)[1:-1]
    lo, la = np.meshgrid(lon, lat)
    vert = radius * np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_lat - 1), np.arange(n_lon), indexing="ij")
    a, b = i * n_lon + j, i * n_lon + (j + 1) % n_lon
    c, d = a + n_lon, b + n_lon
    face = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    return vert, face


@pytest.fixture(scope="module")
def object_scene():
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], castshadow=True)
    mat = spec.add_material(name="shiny", reflectance=0.3)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1], material=mat.name)
    vert, face = _sphere_mesh(0.15)
    spec.add_mesh(name="ball", uservert=vert.ravel().tolist(), userface=face.ravel().tolist())
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="ball", pos=[0.1, 0, 0.15],
                            rgba=[0.8, 0.2, 0.2, 1])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.08, 0.08, 0.08], pos=[-0.25, 0.1, 0.08])
    # 1 m away, looking down at 45 degrees
    spec.worldbody.add_camera(name="l515", pos=[0, -0.8, 0.8], xyaxes=[1, 0, 0, 0, 0.7071, 0.7071], fovy=55.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _reference_depth(model, data) -> np.ndarray:
    """Depth from MuJoCo's own depth render (a separate pass), 0 outside the L515 range."""
    renderer = mujoco.Renderer(model, height=480, width=640)
    renderer.enable_depth_rendering()
    renderer.update_scene(data, camera="l515")
    depth = renderer.render()
    renderer.close()
    depth[(depth < 0.25) | (depth > 9.0)] = 0.0
    return depth


@pytest.mark.parametrize("options", [{"quality": True}, {"mesh_resolution": 0.0}, {}])
def test_one_pass_rgbd_matches_a_separate_depth_render(object_scene, options):
    model, data = object_scene
    camera = SimCamera(model, data, "l515", **options)
    try:
        frame = camera.read()
    finally:
        camera.close()
    reference = _reference_depth(model, data)
    assert frame.rgb.std() > 10 and len(np.unique(frame.rgb.reshape(-1, 3), axis=0)) > 50  # not blank
    valid = (frame.depth > 0) & (reference > 0)
    assert valid.mean() > 0.9
    if options != {}:
        assert np.array_equal(frame.depth > 0, reference > 0)
    error = np.abs(frame.depth - reference)[valid]
    if options == {}:  # simplified meshes: silhouettes may move by a pixel
        assert np.mean(error < 1e-3) > 0.98 and np.median(error) < 2e-4
    else:
        assert error.max() < 1e-3


def test_simplified_sphere_stays_on_its_surface():
    from typetele.sim.camera import simplify_mesh

    vert, face = _sphere_mesh(0.15)
    slot, position, new, cluster = simplify_mesh(vert, face, 4e-3)
    assert len(new) < 0.5 * len(face) and len(cluster) == len(vert)
    assert np.isin(new, slot).all()
    np.testing.assert_allclose(np.linalg.norm(position, axis=1), 0.15, atol=1e-3)
