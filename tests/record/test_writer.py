"""The crash-safe writer and the reader: episodes land whole, a killed writer loses at most the open one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from typetele.record import DatasetError, DatasetReader, EpisodeWriter, FrameError

from .conftest import H, N, W, make_frame


def _write(path: Path, lengths: list[int], **kwargs) -> EpisodeWriter:
    writer = EpisodeWriter(path, num_points=N, rgb_shape=(H, W), **kwargs)
    for e, length in enumerate(lengths, start=writer.num_episodes):
        writer.start_episode()
        for i in range(length):
            writer.add_frame(make_frame(i, episode=e, types=("tip_pinch", None if i % 2 else "hook_grasp")))
        assert writer.end_episode() == e
    return writer


def _check_episode(reader: DatasetReader, e: int, length: int) -> None:
    ep = reader.episode(e)
    assert len(ep) == length
    np.testing.assert_array_equal(ep.array("state")[:, 0], 1000 * e + np.arange(length))
    np.testing.assert_array_equal(ep.array("action")[:, 5], -(1000 * e + np.arange(length)))


@pytest.mark.parametrize("codec", ["lossless", "jpeg"])
def test_episodes_read_back_in_the_replay_buffer_layout(tmp_path: Path, codec: str) -> None:
    path = tmp_path / "d.zarr"
    _write(path, [20, 5, 33], rgb_codec=codec)
    import zarr

    root = zarr.open_group(str(path), mode="r")
    assert root.metadata.zarr_format == 2  # what diffusion-policy / iDP3 (zarr 2) read
    np.testing.assert_array_equal(root["meta/episode_ends"][:], [20, 25, 58])
    assert root["meta/episode_ends"].dtype == np.int64
    assert root["data/point_cloud"].shape == (58, N, 3) and root["data/state"].shape == (58, 44)
    assert root["data/img"].shape == (58, H, W, 3) and root["data/img"].chunks == (1, H, W, 3)
    reader = DatasetReader(path)
    assert reader.num_episodes == 3 and reader.fps == 15.0
    assert reader.metadata["library_version"] and len(reader.metadata["state_fields"]) == 44
    assert reader.type_ids == ("tip_pinch", "hook_grasp")
    for e, length in enumerate([20, 5, 33]):
        _check_episode(reader, e, length)
    frame = reader.frame(1, 3)
    expected = make_frame(3, episode=1)
    np.testing.assert_array_equal(frame.point_cloud, expected.point_cloud)
    assert frame.types == ("tip_pinch", None) and frame.timestamp == pytest.approx(3 / 15)
    if codec == "lossless":
        np.testing.assert_array_equal(frame.rgb, expected.rgb)
    else:
        assert frame.rgb.shape == (H, W, 3) and frame.rgb.dtype == np.uint8


def test_reopen_appends_and_discard_leaves_nothing(tmp_path: Path) -> None:
    path = tmp_path / "d.zarr"
    _write(path, [7])
    writer = EpisodeWriter(path)  # shapes and rates come from the store
    writer.start_episode()
    for i in range(40):
        writer.add_frame(make_frame(i, episode=9))
    assert writer.discard_episode() == 40
    _write(path, [4])
    reader = DatasetReader(path)
    assert [len(e) for e in reader.episodes()] == [7, 4]
    assert reader._data("img").shape[0] == 11 and reader._data("point_cloud").shape[0] == 11
    _check_episode(reader, 1, 4)


def test_bad_use_raises_clear_errors(tmp_path: Path) -> None:
    path = tmp_path / "d.zarr"
    writer = _write(path, [3])
    with pytest.raises(DatasetError, match="no open episode"):
        writer.add_frame(make_frame(0))
    writer.start_episode()
    with pytest.raises(FrameError, match="rgb"):
        writer.add_frame(make_frame(0, rgb=False))
    with pytest.raises(DatasetError, match="already open"):
        writer.start_episode()
    assert writer.discard_episode() == 0
    writer.start_episode()
    assert writer.end_episode() is None  # an empty episode commits nothing
    with pytest.raises(DatasetError, match=r"cannot append at 30\.0 fps"):
        EpisodeWriter(path, fps=30.0)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "x.txt").write_text("x")
    with pytest.raises(DatasetError, match="not a TypeTele dataset"):
        EpisodeWriter(tmp_path / "other")
    with pytest.raises(DatasetError, match="out of range"):
        DatasetReader(path).episode(5)
    from typetele.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="lossless"):
        EpisodeWriter(tmp_path / "new.zarr", rgb_codec="png")


_CHILD = textwrap.dedent(
    """
    import os, signal, sys, time
    sys.path.insert(0, sys.argv[3])
    from conftest import H, N, W, make_frame
    from typetele.record import EpisodeWriter

    mode = sys.argv[2]

    def checkpoint(step):
        if mode == "commit" and step == "data_written" and writer.num_episodes == 2:
            os.kill(os.getpid(), signal.SIGKILL)  # after the data, before episode_ends

    writer = EpisodeWriter(sys.argv[1], num_points=N, rgb_shape=(H, W), rgb_codec="lossless", checkpoint=checkpoint)
    for e in range(100):
        writer.start_episode()
        for i in range(25):
            writer.add_frame(make_frame(i, episode=e))
            if e == 2 and i == 17:
                print("MID", flush=True)
                if mode == "mid":
                    time.sleep(60)  # the parent's SIGKILL lands here, after 18 frames of the open episode
        writer.end_episode()
        print("EPISODE", e, flush=True)
    """
)


@pytest.mark.parametrize("mode", ["mid", "commit"])
def test_sigkill_mid_episode_loses_only_that_episode(tmp_path: Path, mode: str) -> None:
    path = tmp_path / "d.zarr"
    script = tmp_path / "child.py"
    script.write_text(_CHILD)
    child = subprocess.Popen([sys.executable, str(script), str(path), mode, str(Path(__file__).parent)],
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None
    if mode == "mid":
        for line in child.stdout:
            if line.startswith("MID"):
                break
        os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=60)
    assert child.returncode == -signal.SIGKILL
    raw = json.loads((path / "data" / "img" / ".zarray").read_text())
    assert raw["shape"][0] > 50  # the killed episode's frames are on disk, past the committed end

    reader = DatasetReader(path)  # opens read-only, sees committed episodes only
    assert reader.num_episodes == 2
    writer = EpisodeWriter(path)  # repairs
    assert writer.recovered_frames == (18 if mode == "mid" else 25)
    assert not list(path.rglob("*.partial"))
    writer.start_episode()
    for i in range(6):
        writer.add_frame(make_frame(i, episode=2))
    writer.end_episode()
    reader = DatasetReader(path)
    assert [len(e) for e in reader.episodes()] == [25, 25, 6]
    assert reader._data("state").shape[0] == 56 and reader._data("img").shape[0] == 56
    for e, length in enumerate([25, 25, 6]):
        _check_episode(reader, e, length)
    np.testing.assert_array_equal(reader.frame(2, 5).rgb, make_frame(5, episode=2).rgb)


def test_open_drops_a_half_written_episode_end(tmp_path: Path) -> None:
    """episode_ends grown but its value not yet written reads as 0 (the fill value): dropped on open."""
    path = tmp_path / "d.zarr"
    _write(path, [5, 6])
    import zarr

    ends = zarr.open_group(str(path), mode="r+")["meta/episode_ends"]
    ends.resize((3,))
    ends[2] = 0
    assert DatasetReader(path).num_episodes == 2
    writer = EpisodeWriter(path)
    assert writer.num_episodes == 2 and writer.num_frames == 11


def test_appending_other_camera_or_cloud_sizes_is_refused_before_recording(tmp_path: Path) -> None:
    path = tmp_path / "d.zarr"
    _write(path, [5])
    before = sorted(p.relative_to(path) for p in path.rglob("*"))
    with pytest.raises(DatasetError, match=r"holds 24x32 \(HxW\) RGB images; cannot append 48x64 \(HxW\) RGB"):
        EpisodeWriter(path, rgb_shape=(2 * H, 2 * W))
    with pytest.raises(DatasetError, match=r"holds 24x32 .*; cannot append no RGB images"):
        EpisodeWriter(path, rgb_shape=None)
    with pytest.raises(DatasetError, match=f"holds {N} points per cloud; cannot append clouds of 4096"):
        EpisodeWriter(path, num_points=4096)
    assert sorted(p.relative_to(path) for p in path.rglob("*")) == before  # nothing written
    no_rgb = tmp_path / "no_rgb.zarr"
    EpisodeWriter(no_rgb, num_points=N, rgb_shape=None)
    with pytest.raises(DatasetError, match=r"holds no RGB images; cannot append 24x32"):
        EpisodeWriter(no_rgb, rgb_shape=(H, W))
    writer = EpisodeWriter(path, rgb_shape=(H, W), num_points=N)  # the same sizes append
    assert writer.num_episodes == 1 and writer.rgb_shape == (H, W)


def test_a_new_store_needs_a_free_path(tmp_path: Path) -> None:
    file = tmp_path / "d.zarr"
    file.write_text("x")
    with pytest.raises(DatasetError, match="is a file, not a dataset store"):
        EpisodeWriter(file)
    empty = tmp_path / "empty.zarr"
    empty.mkdir()
    _write(empty, [2])  # an empty folder is replaced by the new store
    assert DatasetReader(empty).num_episodes == 1
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no build folder left


def test_a_build_left_by_a_dead_creator_is_removed(tmp_path: Path) -> None:
    """The next creator of the same path removes a build whose process is gone, and keeps a live one's."""
    import os

    from typetele.record.store import BUILD_SUFFIX

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".d.zarr.{int(dead.stdout)}.abcd1234{BUILD_SUFFIX}"
    live = tmp_path / f".d.zarr.{os.getppid()}.abcd1234{BUILD_SUFFIX}"
    other = tmp_path / f".e.zarr.{int(dead.stdout)}.abcd1234{BUILD_SUFFIX}"
    for folder in (stale, live, other):
        (folder / "data").mkdir(parents=True)
    _write(tmp_path / "d.zarr", [1])
    assert not stale.exists() and live.exists() and other.exists()
