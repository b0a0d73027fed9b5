"""LeRobot export of small synthetic stores: a store without RGB, refused inputs, and a failure mid-export.

(The full read-back of a real recording is in ``test_chain.py``.)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.export.lerobot import export_lerobot
from typetele.record import DatasetError, EpisodeWriter, RecordFrame

from .conftest import make_synthetic_store, synthetic_frame


def test_a_store_without_rgb_exports_frames_and_clouds_only(tmp_path: Path) -> None:
    store = make_synthetic_store(tmp_path / "d.zarr", (6, 4), rgb=False)
    summary = export_lerobot(store, tmp_path / "out")
    assert summary["video"] is False and summary["frames"] == 10
    info = json.loads((tmp_path / "out" / "meta" / "info.json").read_text())
    assert "observation.images.front" not in info["features"] and info["video_path"] is None
    assert not (tmp_path / "out" / "videos").exists()
    table = pq.read_table(tmp_path / "out" / "data" / "chunk-000" / "file-000.parquet")
    assert np.asarray(table.column("observation.point_cloud").to_pylist()).shape == (10, 128, 3)
    episodes = pq.read_table(tmp_path / "out" / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in episodes] == [(0, 6), (6, 10)]
    no_cloud = export_lerobot(store, tmp_path / "thin", point_cloud=False)
    assert no_cloud["point_cloud"] is False
    thin = pq.read_table(tmp_path / "thin" / "data" / "chunk-000" / "file-000.parquet")
    assert "observation.point_cloud" not in thin.column_names


def test_refused_inputs_get_one_line(tmp_path: Path) -> None:
    store = make_synthetic_store(tmp_path / "d.zarr", (4,))
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("mine")
    result = CliRunner().invoke(app, ["dataset", "export", str(store), "--format", "lerobot", "--out", str(full)])
    assert result.exit_code == 2 and "not an empty folder" in result.output and (full / "x").exists()
    result = CliRunner().invoke(app, ["dataset", "export", str(store), "--format", "rlds",
                                      "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "rlds" in result.output
    with EpisodeWriter(tmp_path / "odd.zarr", fps=12.5, num_points=8, rgb_shape=None) as writer:
        writer.start_episode()
        frame = synthetic_frame(0, 0, 1, np.random.default_rng(0), rgb=False)
        writer.add_frame(RecordFrame(point_cloud=frame.point_cloud[:8], state=frame.state, action=frame.action,
                                     types=(None, None), timestamp=0.0))
        writer.end_episode()
    with pytest.raises(DatasetError, match=r"12\.5 fps; a LeRobot dataset needs a whole number"):
        export_lerobot(tmp_path / "odd.zarr", tmp_path / "odd_out")


def test_a_failure_mid_export_leaves_no_dataset(tmp_path: Path, monkeypatch) -> None:
    """The video encoder is replaced by one that fails halfway (a test double for a killed ffmpeg or a full disk)."""
    store = make_synthetic_store(tmp_path / "d.zarr", (5, 5))

    def broken(frames, out, fps):
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_bytes(b"half a video")
        raise OSError("No space left on device")

    monkeypatch.setattr("typetele.record.video.write_mp4", broken)
    with pytest.raises(OSError, match="No space left"):
        export_lerobot(store, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]  # the build folder is gone too
