"""Training windows from a real zarr store written by the recorder: padding, point subsets, batches, bad data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from typetele.policy import PolicyError
from typetele.policy.config import preset
from typetele.policy.dataset import DemoDataset, StepSampler, split_episodes
from typetele.record import EpisodeWriter, RecordFrame


def _store(path: Path, lengths, *, state_of=None, points: int = 16) -> Path:
    """Episodes whose state and action at global frame k are k (so windows show which rows they took)."""
    with EpisodeWriter(path, fps=15, num_points=points, rgb_shape=None) as writer:
        k = 0
        for n in lengths:
            writer.start_episode()
            for i in range(n):
                state = np.full(44, float(k), np.float32) if state_of is None else state_of(k)
                cloud = np.stack([np.arange(points), np.full(points, k), np.zeros(points)], axis=1)
                writer.add_frame(RecordFrame(point_cloud=cloud, state=state, action=state + 0.5, types=(None, None),
                                             timestamp=i / 15))
                k += 1
            writer.end_episode()
    return path


def test_windows_are_edge_padded_within_each_episode(tmp_path: Path) -> None:
    cfg = preset("ci").replace(num_points=8)
    data = DemoDataset(_store(tmp_path / "d.zarr", (5, 7)), cfg)
    assert len(data) == 12  # one window per frame
    obs = data.frame_indices(np.arange(12), cfg.n_obs_steps)
    act = data.frame_indices(np.arange(12), cfg.horizon)
    np.testing.assert_array_equal(obs[0], [0, 0])  # the first frame repeated before the episode
    np.testing.assert_array_equal(obs[1], [0, 1])
    np.testing.assert_array_equal(act[0], [0, 0, 1, 2, 3, 4] + [4] * 10)  # the last frame repeated after it
    np.testing.assert_array_equal(obs[5], [5, 5])  # the second episode starts afresh
    np.testing.assert_array_equal(act[11], [10, 11] + [11] * 14)
    assert act.max() == 11 and not np.any(act[:5] >= 5)  # no window crosses into the other episode


def test_batches_take_the_same_points_for_every_step_and_the_right_rows(tmp_path: Path) -> None:
    cfg = preset("ci").replace(num_points=8)
    data = DemoDataset(_store(tmp_path / "d.zarr", (5, 7)), cfg)
    sampler = StepSampler(len(data), 4, 16, 8, seed=3)
    windows, points = sampler.windows_for(0), sampler.points_for(0)
    batch = data.batch(windows, points)
    assert batch.points.shape == (4, 2, 8, 3) and batch.state.shape == (4, 2, 50) and batch.action.shape == (4, 16, 50)
    for b in range(4):
        assert len(set(points[b].tolist())) == 8
        np.testing.assert_array_equal(batch.points[b, 0, :, 0], batch.points[b, 1, :, 0])  # same points both steps
        np.testing.assert_array_equal(batch.points[b, :, 0, 1], data.frame_indices(windows[b : b + 1], 2)[0])
        np.testing.assert_array_equal(batch.action[b, :, 0], data.frame_indices(windows[b : b + 1], 16)[0] + 0.5)


def test_step_sampler_is_a_function_of_seed_and_step_and_shuffles_whole_epochs() -> None:
    a, b = StepSampler(10, 4, 32, 8, seed=1), StepSampler(10, 4, 32, 8, seed=1)
    np.testing.assert_array_equal(a.windows_for(7), b.windows_for(7))
    np.testing.assert_array_equal(a.points_for(7), b.points_for(7))
    assert not np.array_equal(a.windows_for(0), StepSampler(10, 4, 32, 8, seed=2).windows_for(0))
    first_epoch = np.concatenate([a.windows_for(k) for k in range(3)])[:10]
    assert sorted(first_epoch.tolist()) == list(range(10))  # every window once per epoch


def test_split_holds_out_seeded_episodes() -> None:
    train, held = split_episodes(10, 0.2, seed=4)
    assert len(held) == 2 and sorted(train + held) == list(range(10))
    assert split_episodes(10, 0.2, seed=4) == (train, held)
    assert split_episodes(10, 0.0, seed=4) == (list(range(10)), [])
    assert split_episodes(1, 0.5, seed=4) == ([0], [])


def test_bad_data_is_refused_with_the_array_named(tmp_path: Path) -> None:
    cfg = preset("ci").replace(num_points=8)

    def bad(k: int) -> np.ndarray:
        state = np.full(44, float(k), np.float32)
        if k == 3:
            state[5] = np.nan
        return state

    with pytest.raises(PolicyError, match=r"data/state has non-finite values in 1 frame.*frame 3"):
        DemoDataset(_store(tmp_path / "nan.zarr", (5,), state_of=bad), cfg)
    with pytest.raises(PolicyError, match="clouds of 16 points, but the policy takes 64"):
        DemoDataset(_store(tmp_path / "few.zarr", (5,)), preset("ci"))
    with EpisodeWriter(tmp_path / "empty.zarr", fps=15, num_points=16, rgb_shape=None):
        pass
    with pytest.raises(PolicyError, match="no committed episode"):
        DemoDataset(tmp_path / "empty.zarr", cfg)


def test_a_wrist_rotation_crossing_the_wrap_is_counted(tmp_path: Path) -> None:
    def turning(k: int) -> np.ndarray:
        state = np.zeros(44, np.float32)
        angle = 3.0 + 0.05 * k  # passes pi at k = 3: the rotation vector flips to the other side
        wrapped = angle if angle <= np.pi else angle - 2 * np.pi
        state[9:12] = [wrapped, 0, 0]
        return state

    store = _store(tmp_path / "wrap.zarr", (6,), state_of=turning)
    recorded = DemoDataset(store, preset("ci").replace(num_points=8, rotation="rotvec"))
    assert recorded.wrap_crossings() == 2  # once in the state, once in the action
    assert recorded.state_dim == 44 and np.abs(np.diff(recorded.state[:, 9])).max() > 6.0
    continuous = DemoDataset(store, preset("ci").replace(num_points=8))  # the default: the 6-D form
    assert continuous.wrap_crossings() == 0 and continuous.state_dim == continuous.action_dim == 50
    assert np.abs(np.diff(continuous.state, axis=0)).max() < 0.1  # 0.05 rad a frame, no jump at pi
