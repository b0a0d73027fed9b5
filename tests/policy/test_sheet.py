"""The rollout sheet of a bench run: which rollout it shows, which frames, and where it finds the videos.

The videos are real H.264 files written by the recorder's own writer; each frame's grey level
encodes its index, so the sheet's pixels say which frame of which video it drew.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.policy.errors import PolicyError
from typetele.policy.sheet import LABEL_W, ROW_H, moment_indices, write_bench_sheet
from typetele.record.video import write_mp4

GREY_STEP = 20  # grey level per frame index
RED = (200, 30, 30)


def _video(path: Path, frames: int, *, red: bool = False) -> None:
    shape = (48, 64, 3)
    pictures = [np.full(shape, RED if red else GREY_STEP * i, np.uint8) for i in range(frames)]
    assert write_mp4(pictures, path, 15.0) == frames


def _results(root: Path) -> Path:
    """A bench folder: pick_place type_guided with a failed then a successful rollout, and a '-' cell."""
    videos = root / "pick_place" / "type_guided" / "videos"
    _video(videos / "pick_place_seed0006.mp4", 10, red=True)
    _video(videos / "pick_place_seed0007.mp4", 12)
    # recorded relative to where the bench ran, which is not where the sheet is drawn
    recorded = "elsewhere/out/pick_place/type_guided/videos/"
    results = {"results": [], "rollout_seeds": [6, 7], "details": [
        {"task": "pick_place", "system": "type_guided", "rollouts": [
            {"seed": 6, "success": False, "success_s": None, "video": recorded + "pick_place_seed0006.mp4"},
            {"seed": 7, "success": True, "success_s": 0.7, "video": recorded + "pick_place_seed0007.mp4"}]},
        {"task": "scissors", "system": "retargeting", "demos": 0},
    ]}
    path = root / "results.json"
    path.write_text(json.dumps(results))
    return path


def test_moments_run_from_the_first_frame_to_the_last() -> None:
    assert moment_indices(12) == [0, 4, 7, 11]
    assert moment_indices(2) == [0, 1] and moment_indices(1) == [0] and moment_indices(0) == []


def test_the_sheet_shows_the_first_success_at_four_moments(tmp_path: Path) -> None:
    written = write_bench_sheet(_results(tmp_path))
    assert written == tmp_path / "rollouts.png"
    sheet = np.asarray(Image.open(written).convert("RGB")).astype(int)
    cell_w = round(64 * ROW_H / 48)
    assert sheet.shape == (ROW_H, LABEL_W + 4 * cell_w, 3)  # one row: the '-' cell has nothing to show
    for column, index in enumerate(moment_indices(12)):
        centre = sheet[ROW_H // 2, LABEL_W + column * cell_w + cell_w // 2]
        assert np.all(np.abs(centre - GREY_STEP * index) <= 10), (column, centre)  # grey: seed 7, not red seed 6


def test_a_run_without_videos_draws_nothing_and_says_why(tmp_path: Path) -> None:
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"details": [{"task": "spray", "system": "retargeting", "demos": 0}]}))
    assert write_bench_sheet(path) is None
    result = CliRunner().invoke(app, ["policy", "sheet", str(path)])
    assert result.exit_code == 1 and "has a video" in result.output
    assert not (tmp_path / "rollouts.png").exists()


def test_a_missing_video_or_a_broken_results_file_is_named(tmp_path: Path) -> None:
    path = _results(tmp_path)
    (tmp_path / "pick_place" / "type_guided" / "videos" / "pick_place_seed0007.mp4").unlink()
    with pytest.raises(PolicyError, match=r"pick_place_seed0007\.mp4 not found"):
        write_bench_sheet(path)
    path.write_text("{not json")
    with pytest.raises(PolicyError, match="cannot read the bench results"):
        write_bench_sheet(path)
    for wrong in ([1, 2], {"details": [{"task": "pick_place"}]}, {"details": [{"task": "x", "system": "y",
                                                                              "rollouts": "all"}]}):
        path.write_text(json.dumps(wrong))
        with pytest.raises(PolicyError, match=r"is not the results\.json of `typetele bench policy`"):
            write_bench_sheet(path)


def test_the_command_writes_where_it_is_told(tmp_path: Path) -> None:
    out = tmp_path / "pictures" / "table2.png"
    result = CliRunner().invoke(app, ["policy", "sheet", str(_results(tmp_path)), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.is_file() and Image.open(out).size[1] == ROW_H


def test_several_runs_make_one_sheet_in_the_papers_order(tmp_path: Path) -> None:
    first = _results(tmp_path / "pick_place_run")
    scissors = tmp_path / "scissors_run"
    _video(scissors / "scissors" / "type_guided" / "videos" / "scissors_seed0060.mp4", 6, red=True)
    later = scissors / "results.json"
    later.write_text(json.dumps({"details": [{"task": "scissors", "system": "type_guided", "rollouts": [
        {"seed": 60, "success": True, "success_s": 0.3, "video": "gone/scissors_seed0060.mp4"}]}]}))
    out = tmp_path / "table2.png"
    assert write_bench_sheet([later, first], out) == out  # given scissors first, drawn after pick and place
    sheet = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert sheet.shape[0] == 2 * ROW_H
    x = LABEL_W + round(64 * ROW_H / 48) // 2
    assert np.all(np.abs(sheet[ROW_H // 2, x] - 0) <= 10)  # pick_place seed 7's first frame: black
    assert np.all(np.abs(sheet[ROW_H + ROW_H // 2, x] - np.array(RED)) <= 16)  # then the scissors row
