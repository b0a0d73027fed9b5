"""The whole chain on real recordings: two pick_place demonstrations (simulator, camera, recorder), `policy train`
with the ci preset, `policy rollout` closed loop with a video, `dataset view` and `dataset export`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.policy import PolicyError

pytestmark = pytest.mark.slow


def _last_json(output: str) -> dict:
    return json.loads(output.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def trained(pick_place_demos: Path, tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("policy") / "ci"
    result = CliRunner().invoke(app, ["policy", "train", "--data", str(pick_place_demos), "--preset", "ci",
                                      "--out", str(out), "--threads", "1", "--json"])
    assert result.exit_code == 0, result.output
    return out, _last_json(result.output)


def test_the_ci_policy_overfits_the_two_demonstrations(pick_place_demos: Path, trained) -> None:
    from typetele.policy.checkpoint import load_policy
    from typetele.policy.config import preset
    from typetele.policy.dataset import DemoDataset, StepSampler
    from typetele.policy.wrist_rotation import decode

    out, summary = trained
    assert summary["steps"] == preset("ci").steps and summary["episodes"] == 2
    assert summary["final_loss"] < summary["first_loss"] / 5
    model, info = load_policy(out)
    data = DemoDataset(pick_place_demos, info.config)
    windows = np.arange(0, len(data), 5)
    batch = data.batch(windows, StepSampler(len(data), len(windows), 4096, info.config.num_points, 0).points_for(0))
    pred = model.predict(torch.from_numpy(batch.points), torch.from_numpy(batch.state),
                         generator=torch.Generator().manual_seed(0))["action_pred"].numpy()
    # compared in the recorded (44,) layout: the network sees the wrists as 6-D rotation columns
    pred, target, actions = (decode(a, info.config.rotation) for a in (pred, batch.action, data.action))
    # the EMA policy's chunks follow the demonstrations' far better than their mean does: the right hand's
    # closing (learned first) and the right wrist's path (learned last; 500 steps only start on it)
    hand = np.abs(pred[..., 28:44] - target[..., 28:44]).mean()
    hand_mean = np.abs(actions[:, 28:44].mean(0) - target[..., 28:44]).mean()
    assert hand < 0.35 * hand_mean, (hand, hand_mean)
    wrist = np.median(np.linalg.norm(pred[..., 6:9] - target[..., 6:9], axis=-1))
    wrist_mean = np.median(np.linalg.norm(actions[:, 6:9].mean(0) - target[..., 6:9], axis=-1))
    assert wrist < 0.75 * wrist_mean, (wrist, wrist_mean)
    assert info.meta["observation"]["width"] == 160 and info.meta["task"] == "pick_place"


def test_rollout_runs_closed_loop_with_a_video(trained, tmp_path: Path) -> None:
    out, _ = trained
    videos = tmp_path / "videos"
    result = CliRunner().invoke(app, ["policy", "rollout", "--checkpoint", str(out), "--task", "pick_place",
                                      "--seeds", "100", "--video", str(videos), "--max-seconds", "2", "--threads", "1",
                                      "--json"])
    assert result.exit_code == 0, result.output
    report = _last_json(result.output)
    (run,) = report["results"]
    assert run["seed"] == 100 and run["frames"] == 30 and run["inferences"] == 2  # 15 actions per chunk
    assert report["inference_hz"] > 0 and report["successes"] == 0  # 2 s are too short to put the ball away
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(run["video"])
    meta = next(reader)
    assert tuple(meta["size"]) == (320, 120) and sum(1 for _ in reader) == 30  # camera beside the cloud


def test_the_policy_moves_the_wrist_as_the_demonstrations_do(trained) -> None:
    """Closed loop: in its first 2 s the right palm goes the way the demonstrations go (towards the ball)."""
    from typetele.policy.checkpoint import load_policy
    from typetele.policy.rollout import ChunkRunner, SimPolicyRig

    out, _ = trained
    model, info = load_policy(out)
    rig = SimPolicyRig("pick_place", info.meta["observation"], info.meta["fps"])
    try:
        samples: list[np.ndarray] = []
        rig.run(ChunkRunner(model, seed=0), 101, limit_s=2.0,
                on_frame=lambda t: samples.append(rig.sim.rig.world_T_palm("right").pos.copy()))
        start, end = samples[0], samples[-1]
    finally:
        rig.close()
    demo_direction = np.array([0.485, -0.21, 0.953]) - np.array([0.36, -0.26, 1.03])  # the recorded approach
    moved = end - start
    assert np.linalg.norm(moved) > 0.05
    assert float(moved @ demo_direction) / (np.linalg.norm(moved) * np.linalg.norm(demo_direction)) > 0.6


def test_a_non_finite_action_stops_the_robot(trained) -> None:
    from typetele.policy.checkpoint import load_policy
    from typetele.policy.rollout import ChunkRunner, SimPolicyRig

    out, _ = trained
    model, info = load_policy(out)
    with torch.no_grad():
        model.unet.final[1].bias.fill_(float("nan"))
    rig = SimPolicyRig("pick_place", info.meta["observation"], info.meta["fps"])
    try:
        with pytest.raises(PolicyError, match=r"non-finite action at t = 0\.00 s; the robot was stopped"):
            rig.run(ChunkRunner(model), 102, limit_s=1.0)
        assert rig.estop.engaged
        before = {s: rig.sim.rig.world_T_palm(s).pos.copy() for s in ("left", "right")}
        rig.sim.advance(0.5)
        for side, pos in before.items():
            assert np.linalg.norm(rig.sim.rig.world_T_palm(side).pos - pos) < 2e-3  # zero twist: the arms hold
    finally:
        rig.close()


def test_dataset_view_shows_the_point_clouds(pick_place_demos: Path, tmp_path: Path) -> None:
    import imageio_ffmpeg

    from typetele.record.video import write_episode_video

    rgb = write_episode_video(pick_place_demos, 0, tmp_path / "rgb.mp4", view="rgb")  # what the demo writes
    out = tmp_path / "view.mp4"
    result = CliRunner().invoke(app, ["dataset", "view", str(pick_place_demos), "--episode", "0", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes() != rgb.read_bytes()
    frames = imageio_ffmpeg.read_frames(str(out))
    meta = next(frames)
    assert tuple(meta["size"]) == (320, 120)
    first = np.frombuffer(next(frames), np.uint8).reshape(120, 320, 3)
    cloud_half = first[:, 160:].astype(int)
    assert (np.abs(cloud_half - cloud_half[0, 0]).sum(axis=2) > 60).mean() > 0.01  # points drawn on the background


def test_lerobot_export_reads_back_as_the_store(pick_place_demos: Path, tmp_path: Path) -> None:
    import imageio_ffmpeg
    import pyarrow.parquet as pq

    from typetele.record.reader import DatasetReader

    out = tmp_path / "lerobot"
    result = CliRunner().invoke(app, ["dataset", "export", str(pick_place_demos), "--format", "lerobot",
                                      "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    store = DatasetReader(pick_place_demos)
    eps = store.episodes()
    total, fps = store.num_frames, 15
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == fps and info["total_episodes"] == 2
    assert info["total_frames"] == total and info["total_tasks"] == 1 and info["splits"] == {"train": "0:2"}
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    features = info["features"]
    assert features["observation.state"] == {"dtype": "float32", "shape": [44],
                                             "names": store.metadata["state_fields"]}
    assert features["observation.point_cloud"]["shape"] == [4096, 3]
    video_feature = features["observation.images.front"]
    assert video_feature["dtype"] == "video" and video_feature["shape"] == [120, 160, 3]
    assert video_feature["info"]["video.codec"] == "h264" and video_feature["info"]["video.fps"] == fps
    for name in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert features[name]["shape"] == [1]

    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")
    assert data.num_rows == total
    column = lambda name: np.asarray(data.column(name).to_pylist())  # noqa: E731
    for name, array in (("observation.state", "state"), ("action", "action"), ("observation.type_code", "type_code"),
                        ("observation.point_cloud", "point_cloud"), ("recorded_timestamp", "timestamp")):
        stored = np.concatenate([e.array(array) for e in eps])
        np.testing.assert_array_equal(column(name), stored, err_msg=name)
    frame_index = np.concatenate([np.arange(len(e)) for e in eps])
    np.testing.assert_array_equal(column("frame_index"), frame_index)
    np.testing.assert_allclose(column("timestamp"), frame_index / fps, rtol=1e-6)
    np.testing.assert_array_equal(column("episode_index"), np.repeat([0, 1], [len(e) for e in eps]))
    np.testing.assert_array_equal(column("index"), np.arange(total))
    assert set(column("task_index").tolist()) == {0}

    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [e["length"] for e in episodes] == [len(e) for e in eps]
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in episodes] == [(e.start, e.stop) for e in eps]
    assert episodes[0]["tasks"] == [store.metadata["plan"]["command"]]
    key = "videos/observation.images.front"
    assert episodes[0][f"{key}/from_timestamp"] == 0.0
    assert episodes[1][f"{key}/from_timestamp"] == pytest.approx(episodes[0][f"{key}/to_timestamp"])
    assert episodes[1][f"{key}/to_timestamp"] == pytest.approx(total / fps)
    np.testing.assert_allclose(episodes[1]["stats/observation.state/mean"], eps[1].array("state").mean(0), rtol=1e-5,
                               atol=1e-6)
    tasks = pq.read_table(out / "meta" / "tasks.parquet")
    assert tasks.to_pylist() == [{"task_index": 0, "task": store.metadata["plan"]["command"]}]
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]

    stats = json.loads((out / "meta" / "stats.json").read_text())
    state = np.concatenate([e.array("state") for e in eps]).astype(np.float64)
    for stat, value in (("min", state.min(0)), ("max", state.max(0)), ("mean", state.mean(0)),
                        ("std", state.std(0)), ("q50", np.quantile(state, 0.5, axis=0))):
        np.testing.assert_allclose(stats["observation.state"][stat], value, rtol=1e-6, atol=1e-7, err_msg=stat)
    assert stats["observation.state"]["count"] == [total]
    image_mean = np.asarray(stats["observation.images.front"]["mean"])
    assert image_mean.shape == (3, 1, 1) and np.all((image_mean > 0) & (image_mean < 1))

    video = out / "videos" / "observation.images.front" / "chunk-000" / "file-000.mp4"
    reader = imageio_ffmpeg.read_frames(str(video))
    assert tuple(next(reader)["size"]) == (160, 120)
    decoded = [np.frombuffer(f, np.uint8).reshape(120, 160, 3) for f in reader]
    assert len(decoded) == total
    images = store._data("img")
    for i in (0, len(eps[0]), total - 1):  # the first frame of each episode and the last
        assert np.abs(decoded[i].astype(int) - images[i].astype(int)).mean() < 6
    again = CliRunner().invoke(app, ["dataset", "export", str(pick_place_demos), "--format", "lerobot",
                                     "--out", str(out)])
    assert again.exit_code == 2 and "not an empty folder" in again.output


def test_a_demonstration_replayed_through_the_rollout_rig_does_the_task_again(pick_place_demos: Path,
                                                                               tmp_path: Path) -> None:
    """Episode 1 was recorded on seed 1 (the fixture's collection says so): its actions, one per frame, held as a
    rollout holds them, put the ball in the basket again; the store's task is the default and no other is taken."""
    result = CliRunner().invoke(app, ["policy", "replay", "--data", str(pick_place_demos), "--episode", "1",
                                      "--seed", "1", "--video", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    report = _last_json(result.output)
    assert report["task"] == "pick_place" and report["success"], report
    assert report["success_s"] <= report["recorded_s"] + 1.0  # about when the demonstration itself ended
    assert Path(report["video"]).is_file()
    wrong = CliRunner().invoke(app, ["policy", "replay", "--data", str(pick_place_demos), "--seed", "1",
                                     "--task", "kettle"])
    assert wrong.exit_code == 2 and "recorded 'pick_place', not 'kettle'" in wrong.output
    missing = CliRunner().invoke(app, ["policy", "replay", "--data", str(pick_place_demos), "--episode", "5",
                                       "--seed", "1"])
    assert missing.exit_code == 2 and "there is no episode 5" in missing.output


def test_a_replay_runner_plays_the_actions_in_order_and_holds_the_last() -> None:
    from typetele.policy.replay import ReplayRunner

    runner = ReplayRunner(np.arange(6, dtype=np.float32).reshape(3, 2))
    seen = [runner.act(None, None)[0] for _ in range(5)]
    assert seen == [0.0, 2.0, 4.0, 4.0, 4.0]
    runner.reset(7)
    assert runner.act(None, None)[0] == 0.0 and runner.inference_s == []
    with pytest.raises(PolicyError, match="needs"):
        ReplayRunner(np.zeros((0, 44)))


def test_interpolated_execution_replays_the_demonstration_and_still_stops_on_a_non_finite_action(
        pick_place_demos: Path) -> None:
    """With targets moved from each action towards the next over the frame, the replay does the task again; a NaN
    next action is never blended into a target: the frame before holds, the NaN frame stops the robot."""
    from typetele.policy.replay import ReplayRunner, replay_episode
    from typetele.policy.rollout import SimPolicyRig
    from typetele.policy.train import observation_settings
    from typetele.record.reader import DatasetReader

    report = replay_episode(pick_place_demos, 1, 1, execution="interpolate")
    assert report["success"] and report["execution"] == "interpolate", report
    reader = DatasetReader(pick_place_demos)
    actions = np.asarray(reader.episode(0).array("action"))[:20].copy()
    actions[8] = np.nan
    rig = SimPolicyRig("pick_place", observation_settings(reader.metadata, 512), reader.fps)
    try:
        with pytest.raises(PolicyError, match=r"non-finite action at t = 0\.5\d s; the robot was stopped"):
            rig.run(ReplayRunner(actions), 0, execution="interpolate")
        assert rig.estop.engaged
        with pytest.raises(PolicyError, match="unknown execution 'teleport'"):
            rig.run(ReplayRunner(actions), 0, execution="teleport")
    finally:
        rig.close()
