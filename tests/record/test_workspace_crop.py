"""The default crop on a real rendered frame: the table is gone and pick_place's tennis ball gets its share.

The scene is the real task scene rendered by the simulated L515 (640x480, EGL), sampled
by the recorder's default :class:`PointCloudSampler` (4096 points).
"""

from __future__ import annotations

import numpy as np
import pytest

from typetele.record import CropBox, PointCloudSampler
from typetele.record.cloud_view import CloudView
from typetele.sim.constants import TABLE_Z


@pytest.fixture(scope="module")
def pick_place_start():
    from typetele.sim.tasks import make_task
    from typetele.teleop.rig import SimRig

    task = make_task("pick_place")
    sim = SimRig(task, fast_render=True)
    try:
        frames = []
        for seed in (0, 1):
            sim.reset(seed)
            frame = sim.rig.camera.read()
            frames.append((frame.point_cloud(frame="world"), task.layout["ball"].copy(), frame.rgb))
    finally:
        sim.close()
    return frames


def _near(points: np.ndarray, centre: np.ndarray, radius: float) -> int:
    return int((np.linalg.norm(points - centre, axis=1) < radius).sum())


def test_the_ball_gets_over_100_of_4096_points_and_the_table_none(pick_place_start) -> None:
    from typetele.sim.tasks.pick_place import BALL_R

    for seed, (world, ball, _) in enumerate(pick_place_start):
        cloud = PointCloudSampler(seed=seed)(world)
        assert cloud.shape == (4096, 3)
        assert _near(cloud, ball, BALL_R + 0.004) >= 100
        assert int((cloud[:, 2] < TABLE_Z + 0.005).sum()) == 0  # no table top
        assert float(cloud[:, 2].max()) <= TABLE_Z + 0.45 + 1e-6
        # what the old crop (the whole table and 0.7 m above) gave: the table's points crowd the ball out
        table = CropBox(lo=[-0.16, -0.85, TABLE_Z - 0.02], hi=[1.0, 0.85, TABLE_Z + 0.7])
        old = PointCloudSampler(crop=table, seed=seed)(world)
        assert _near(old, ball, BALL_R + 0.004) < 40 and int((old[:, 2] < TABLE_Z + 0.005).sum()) > 2000


def test_the_cloud_view_draws_the_cloud_not_the_camera_image(pick_place_start) -> None:
    world, _, _ = pick_place_start[0]
    picture = CloudView().render(PointCloudSampler()(world), 240, 320)
    assert picture.shape == (240, 320, 3) and picture.dtype == np.uint8
    drawn = np.any(picture != picture[0, 0], axis=2)
    assert 0.01 < drawn.mean() < 0.5  # the points, on a plain background
    assert np.all(CloudView().render(np.zeros((0, 3)), 24, 32) == picture[0, 0])
