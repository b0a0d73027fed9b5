"""Trials of the experiment end to end: real physics, the real mappers, the CLI's interface."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.experiment.observer import View
from typetele.experiment.runner import retrieve_plans
from typetele.experiment.trial import TrialContext, TrialSpec, run_trial


@pytest.fixture(scope="module")
def context():
    ctx = TrialContext(retrieve_plans(["pick_place"]))
    yield ctx
    ctx.close()


def test_a_type_guided_trial_ends_at_its_success(context):
    result, images = run_trial(context, TrialSpec("pick_place", "type_guided", 0))
    assert result.success and result.failure is None and result.error is None and images == []
    assert 3.0 < result.duration_s < 15.0


def test_a_retargeting_trial_is_deterministic_and_explained(context):
    spec = TrialSpec("pick_place", "retargeting", 1)
    first, _ = run_trial(context, spec)
    again, images = run_trial(context, spec, views=[View(2.0, "early"), View(3.0, "at the ball", body="ball")])
    assert (first.success, first.duration_s) == (again.success, again.duration_s)
    assert len(images) == 2 and all(i.shape == (360, 480, 3) and i.std() > 5 for i in images)
    assert not (images[0] == images[1]).all()
    if not first.success:
        assert first.failure is not None and again.failure is not None
        assert first.failure.kind == again.failure.kind and first.failure.detail


def test_bench_teleop_prints_the_issues_json_and_writes_table_chart_frames(tmp_path):
    out = tmp_path / "bench"
    result = CliRunner().invoke(app, ["bench", "teleop", "--tasks", "pick_place", "--trials", "1", "--seed", "3",
                                      "--workers", "2", "--operator", "scripted", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.output.strip().splitlines()[-1])["results"]
    assert [(r["task"], r["system"]) for r in rows] == [("pick_place", "type_guided"), ("pick_place", "retargeting")]
    for row in rows:
        assert set(row) == {"task", "system", "success_rate", "t_all_s", "t_single_s", "trials", "corrections",
                            "errors"}
        assert row["trials"] == 1 and 0.0 <= row["success_rate"] <= 1.0 and row["t_all_s"] > 0
        assert row["errors"] == 0 and row["corrections"] == 0  # the plan's type is the task's
        assert (row["t_single_s"] is None) == (row["success_rate"] == 0.0)
    assert "| Pick and Place | type_guided |" in (out / "table.md").read_text()
    assert (out / "chart.png").stat().st_size > 10_000
    trials = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    kinds = {(t["system"], t["failure"]["kind"]) for t in trials if t["failure"]}
    assert {p.name for p in (out / "failures").glob("*.png")} == {f"{s}_{k}.png" for s, k in kinds}


def test_bench_teleop_refuses_an_unknown_task():
    result = CliRunner().invoke(app, ["bench", "teleop", "--tasks", "pick_plaice", "--trials", "1"])
    assert result.exit_code != 0 and "unknown task 'pick_plaice'" in result.output


def test_bench_teleop_refuses_an_unknown_operator():
    result = CliRunner().invoke(app, ["bench", "teleop", "--tasks", "pick_place", "--operator", "expert"])
    assert result.exit_code != 0 and "unknown operator 'expert'" in result.output
