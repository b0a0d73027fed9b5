"""`typetele demo` end to end for one short episode: dataset, video and the summary JSON."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from typetele.cli.main import app


def test_demo_writes_dataset_video_and_summary(tmp_path):
    from typetele.record import DatasetReader

    out = tmp_path / "demo"
    result = CliRunner().invoke(app, ["demo", "--episodes", "1", "--max-seconds", "1.0", "--fps", "5",
                                      "--width", "160", "--height", "120", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["task"] == "pick_place" and len(summary["episodes"]) == 1
    episode = summary["episodes"][0]
    assert episode["frames"] == 5 and episode["fps"] == 5.0 and isinstance(episode["success"], bool)
    assert summary["plan"]["steps"][0]["right"] == "power_sphere_grasp"
    from typetele.sim.workspace import table_workspace

    for side in ("left", "right"):  # the demo's sessions bound the arms by the table's box
        assert summary["workspace"][side]["lower"] == table_workspace(side).lower.tolist()
        assert summary["workspace"][side]["upper"] == table_workspace(side).upper.tolist()
    reader = DatasetReader(out / "dataset.zarr")
    assert reader.num_episodes == 1 and len(reader.episode(0)) == 5 and reader.has_rgb
    frame = reader.frame(0, 4)
    assert frame.types == (None, "power_sphere_grasp") and frame.rgb.shape == (120, 160, 3)
    video = out / "videos" / "episode_000.mp4"
    assert video.stat().st_size > 1000 and episode["video"] == str(video)
    assert json.loads((out / "summary.json").read_text())["episodes"][0]["frames"] == 5
