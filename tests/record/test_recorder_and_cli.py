"""Recorders on injected clocks, and ``typetele dataset info/view`` through the real typer app."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.record import (
    CropBox,
    DatasetReader,
    EpisodeWriter,
    FrameSources,
    PointCloudSampler,
    Recorder,
    RecorderConfig,
    SimTimeRecorder,
)

from .conftest import H, N, W, make_frame


class _Image:
    def __init__(self, value: int) -> None:
        self.rgb = np.full((H, W, 3), value % 256, dtype=np.uint8)
        rng = np.random.default_rng(value)
        self._points = rng.uniform(0, 1, (500, 3))

    def point_cloud(self, *, frame: str = "world", stride: int = 1) -> np.ndarray:
        return self._points[::stride]


def _sources(counter: list[int], fail_at: int | None = None) -> FrameSources:
    def camera() -> _Image:
        counter[0] += 1
        if counter[0] == fail_at:
            raise RuntimeError("camera unplugged")
        return _Image(counter[0])

    return FrameSources(camera=camera, state=lambda: np.full(44, counter[0]), action=lambda: np.zeros(44),
                        types=lambda: ("lateral_pinch", "tip_pinch"))


def _config(fps: float = 15.0) -> RecorderConfig:
    return RecorderConfig(fps=fps, sampler=PointCloudSampler(crop=CropBox(lo=[0, 0, 0], hi=[1, 1, 1]),
                                                             voxel_size=0.01, num_points=N))


def test_sim_time_recorder_holds_its_rate_in_simulated_time(tmp_path: Path) -> None:
    writer = EpisodeWriter(tmp_path / "d.zarr", num_points=N, rgb_shape=(H, W))
    recorder = SimTimeRecorder(writer, _sources([0]), _config())
    assert not recorder.poll(0.0)  # no episode open
    recorder.start_episode()
    for k in range(1001):  # 2 s of 2 ms steps
        recorder.poll(1.0 + k * 0.002)
    # a coarse step jumps over three frame times: one frame, the others counted as missed
    recorder.poll(3.0 + 0.27)
    assert recorder.end_episode() == 0
    stamps = DatasetReader(tmp_path / "d.zarr").episode(0).array("timestamp")
    assert len(stamps) == 31 + 1
    due = 1.0 + np.arange(31) / 15  # frame k at the first step at or after t0 + k / fps: no drift
    lateness = stamps[:31] - due
    assert np.all(lateness > -1e-9) and np.all(lateness < 0.002)
    assert recorder.status().missed == 3


def test_threaded_recorder_on_a_fake_clock(tmp_path: Path) -> None:
    now = [100.0]
    lock = threading.Lock()
    frames_seen = threading.Event()

    def clock() -> float:
        with lock:
            return now[0]

    def sleep(dt: float) -> None:
        with lock:
            now[0] += max(dt, 1e-3)
        if writer.episode_frames >= 20:
            frames_seen.set()

    writer = EpisodeWriter(tmp_path / "d.zarr", num_points=N, rgb_shape=(H, W), fps=10.0)
    recorder = Recorder(writer, _sources([0], fail_at=5), _config(10.0), clock=clock, sleep=sleep)
    recorder.start()
    recorder.start_episode()
    assert frames_seen.wait(30)
    recorder.stop()
    status = recorder.status()
    assert status.errors == 1 and "camera unplugged" in (status.last_error or "")
    index = recorder.end_episode()
    assert index == 0
    ep = DatasetReader(tmp_path / "d.zarr").episode(0)
    gaps = np.round(np.diff(ep.array("timestamp")), 6)
    assert set(gaps) <= {0.1, 0.2}  # every 0.1 s of the fake clock; one frame lost to the camera error
    assert ep.types()[0] == ("lateral_pinch", "tip_pinch")


def test_recorder_refuses_a_dataset_of_another_rate(tmp_path: Path) -> None:
    from typetele.record import FrameError

    writer = EpisodeWriter(tmp_path / "d.zarr", num_points=N, rgb_shape=(H, W), fps=30.0)
    with pytest.raises(FrameError, match=r"30\.0 fps"):
        SimTimeRecorder(writer, _sources([0]), _config(15.0))


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    path = tmp_path / "d.zarr"
    writer = EpisodeWriter(path, num_points=N, rgb_shape=(H, W))
    for e, length in enumerate((12, 9)):
        writer.start_episode()
        for i in range(length):
            writer.add_frame(make_frame(i, episode=e))
        writer.end_episode()
    return path


def test_dataset_info_cli(dataset: Path) -> None:
    result = CliRunner().invoke(app, ["dataset", "info", str(dataset), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["num_episodes"] == 2 and summary["num_frames"] == 21
    assert [e["frames"] for e in summary["episodes"]] == [12, 9]
    assert summary["arrays"]["img"]["shape"] == [21, H, W, 3]
    assert summary["metadata"]["type_ids"] == ["tip_pinch"]
    bad = CliRunner().invoke(app, ["dataset", "info", str(dataset.parent / "missing.zarr")])
    assert bad.exit_code == 2 and "no zarr group" in bad.output


def test_dataset_view_writes_an_mp4_with_every_frame(dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "ep1.mp4"
    result = CliRunner().invoke(app, ["dataset", "view", str(dataset), "--episode", "1", "--out", str(out),
                                      "--view", "rgb"])
    assert result.exit_code == 0, result.output
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = sum(1 for _ in reader)
    assert frames == 9 and tuple(meta["size"]) == (W, H)
    both = tmp_path / "both.mp4"
    result = CliRunner().invoke(app, ["dataset", "view", str(dataset), "--episode", "1", "--out", str(both)])
    assert result.exit_code == 0, result.output
    reader = imageio_ffmpeg.read_frames(str(both))
    assert tuple(next(reader)["size"]) == (2 * W, H) and sum(1 for _ in reader) == 9
    bad = CliRunner().invoke(app, ["dataset", "view", str(dataset), "--episode", "7", "--out", str(out)])
    assert bad.exit_code == 2 and "out of range" in bad.output


def test_recorder_refuses_a_dataset_of_other_shapes(tmp_path: Path) -> None:
    from typetele.record import FrameError

    writer = EpisodeWriter(tmp_path / "d.zarr", num_points=2 * N, rgb_shape=(H, W))
    with pytest.raises(FrameError, match=f"samples {N} points per cloud but the dataset .* holds {2 * N}"):
        SimTimeRecorder(writer, _sources([0]), _config())
    no_rgb = EpisodeWriter(tmp_path / "e.zarr", num_points=N, rgb_shape=None)
    with pytest.raises(FrameError, match=r"records RGB but the dataset .* has no RGB images"):
        SimTimeRecorder(no_rgb, _sources([0]), _config())


def test_demo_refuses_to_append_another_camera_size(tmp_path: Path) -> None:
    """An existing demo dataset of 24x32 images and ``--width 64 --height 48``: exit 2, one line, nothing recorded."""
    from typetele.record import RecordFrame

    store = tmp_path / "out" / "dataset.zarr"
    writer = EpisodeWriter(store, rgb_shape=(H, W))  # the demo's rate and cloud size, another camera
    writer.start_episode()
    for i in range(3):
        frame = make_frame(i)
        writer.add_frame(RecordFrame(point_cloud=np.zeros((4096, 3)), state=frame.state, action=frame.action,
                                     types=frame.types, timestamp=frame.timestamp, rgb=frame.rgb))
    writer.end_episode()
    result = CliRunner().invoke(app, ["demo", "--out", str(tmp_path / "out"), "--width", "64", "--height", "48",
                                      "--episodes", "1", "--max-seconds", "0.5", "--no-video", "--no-json"])
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert result.exit_code == 2, result.output
    assert len(lines) == 1 and "24x32" in lines[0] and "48x64" in lines[0], result.output
    reader = DatasetReader(store)
    assert reader.num_episodes == 1 and reader.num_frames == 3 and reader.uncommitted_frames == 0
