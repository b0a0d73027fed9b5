"""The 44-value state layout and the iDP3 point-cloud sampler."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.devices.robot import Pose
from typetele.record import (
    STATE_FIELDS,
    CropBox,
    FrameError,
    PointCloudSampler,
    RecordFrame,
    pack_state,
    sample_points,
    state_fields,
    unpack_poses,
    voxel_downsample,
)


def test_only_sixteen_joint_hands_fit_the_recording() -> None:
    from typetele.record.frame import fits_recording
    from typetele.robots.hands import load_hand

    assert fits_recording(load_hand("leap_right").n_joints) and fits_recording(load_hand("allegro_left").n_joints)
    assert not fits_recording(load_hand("shadow_right").n_joints)
    assert not fits_recording(load_hand("inspire_right").n_joints)
    with pytest.raises(FrameError):  # a 12-joint hand's vector does not pack
        pack_state(Pose([0, 0, 1], [1, 0, 0, 0]), Pose([0, 0, 1], [1, 0, 0, 0]), np.zeros(12), np.zeros(16))


def test_state_round_trips_poses_and_joints() -> None:
    left = Pose([0.1, 0.2, 0.9], [np.cos(0.4), 0.0, np.sin(0.4), 0.0])
    right = Pose([0.3, -0.2, 1.0], [0.5, 0.5, -0.5, 0.5])
    ql, qr = np.linspace(0, 1, 16), np.linspace(-1, 0, 16)
    state = pack_state(left, right, ql, qr)
    assert state.shape == (44,) and state.dtype == np.float32
    np.testing.assert_allclose(state[3:6], [0.0, 0.8, 0.0], atol=1e-6)  # rotation vector: 0.8 rad about y
    l2, r2, ql2, qr2 = unpack_poses(state)
    np.testing.assert_allclose(l2.pos, left.pos, atol=1e-6)
    assert abs(abs(float(r2.quat @ right.quat)) - 1.0) < 1e-6
    np.testing.assert_allclose(ql2, ql, atol=1e-6)
    np.testing.assert_allclose(qr2, qr, atol=1e-6)


def test_state_fields_name_44_values_in_layout_order() -> None:
    assert len(STATE_FIELDS) == 44 and len(set(STATE_FIELDS)) == 44
    assert STATE_FIELDS[:3] == ("left_arm_x", "left_arm_y", "left_arm_z")
    assert STATE_FIELDS[12] == "left_hand_j00" and STATE_FIELDS[28] == "right_hand_j00"
    named = state_fields([f"q{i}" for i in range(16)])
    assert named[12] == "left_hand_q0" and named[43] == "right_hand_q15"
    with pytest.raises(FrameError, match="16 names"):
        state_fields(["a"])


def test_record_frame_rejects_wrong_shapes() -> None:
    with pytest.raises(FrameError, match="44"):
        RecordFrame(point_cloud=np.zeros((8, 3)), state=np.zeros(43), action=np.zeros(44), types=(None, None),
                    timestamp=0.0)
    with pytest.raises(FrameError, match="uint8"):
        RecordFrame(point_cloud=np.zeros((8, 3)), state=np.zeros(44), action=np.zeros(44), types=(None, None),
                    timestamp=0.0, rgb=np.zeros((4, 4, 3)))
    with pytest.raises(FrameError, match=r"\(N, 3\)"):
        RecordFrame(point_cloud=np.zeros((8, 4)), state=np.zeros(44), action=np.zeros(44), types=(None, None),
                    timestamp=0.0)


def test_crop_keeps_only_points_inside_the_box_and_drops_nan() -> None:
    box = CropBox(lo=[0, 0, 0], hi=[1, 1, 1])
    pts = np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5], [0.5, -0.1, 0.5], [1, 1, 1], [np.nan, 0.5, 0.5]])
    np.testing.assert_array_equal(box.crop(pts), [[0.5, 0.5, 0.5], [1, 1, 1]])
    with pytest.raises(FrameError, match="exceed"):
        CropBox(lo=[0, 0, 0], hi=[1, 0, 1])


def test_voxel_downsample_gives_one_centroid_per_voxel_independent_of_order() -> None:
    rng = np.random.default_rng(0)
    a = np.array([0.0101, 0.0101, 0.0101]) + rng.uniform(0, 0.008, (50, 3))  # all in voxel (1,1,1) of 1 cm
    b = np.array([0.0501, 0.0201, 0.0001]) + rng.uniform(0, 0.008, (30, 3))
    points = np.concatenate([a, b])
    out = voxel_downsample(points, 0.01)
    assert out.shape == (2, 3)
    expected = sorted([tuple(a.mean(0)), tuple(b.mean(0))])
    np.testing.assert_allclose(sorted(map(tuple, out)), expected, atol=1e-6)
    np.testing.assert_allclose(voxel_downsample(points[rng.permutation(80)], 0.01), out, atol=1e-6)
    with pytest.raises(FrameError, match="voxel_size"):
        voxel_downsample(points, 0.0)


def test_sampling_is_exact_seeded_and_pads() -> None:
    rng = np.random.default_rng(0)
    cloud = rng.random((5000, 3)).astype(np.float32)
    out = sample_points(cloud, 4096, np.random.default_rng(7))
    assert out.shape == (4096, 3) and out.dtype == np.float32
    assert len(np.unique(out, axis=0)) == 4096  # without replacement
    np.testing.assert_array_equal(out, sample_points(cloud, 4096, np.random.default_rng(7)))
    few = sample_points(cloud[:10], 64, np.random.default_rng(0))
    assert few.shape == (64, 3)
    assert set(map(tuple, few)) == set(map(tuple, cloud[:10]))  # all kept, padding repeats them
    np.testing.assert_array_equal(sample_points(np.zeros((0, 3)), 5, rng), np.zeros((5, 3)))


def test_sampler_crops_then_samples_in_the_box() -> None:
    rng = np.random.default_rng(1)
    cloud = rng.uniform(-2, 2, (100_000, 3))
    sampler = PointCloudSampler(crop=CropBox(lo=[0, 0, 0], hi=[1, 1, 1]), voxel_size=0.02, num_points=512, seed=3)
    out = sampler(cloud)
    assert out.shape == (512, 3)
    assert np.all(out >= 0) and np.all(out <= 1)
    again = PointCloudSampler(crop=CropBox(lo=[0, 0, 0], hi=[1, 1, 1]), voxel_size=0.02, num_points=512, seed=3)
    np.testing.assert_array_equal(again(cloud), out)
