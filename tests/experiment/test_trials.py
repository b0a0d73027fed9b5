"""Trials of the experiment end to end: real physics, the real mappers, the CLI's interface.

The CLI's run (two worker processes, one BLAS/OpenMP thread each, their own hash seeds) and
this process run the same two pick-and-place trials: a trial must come out the same in
any process, on any machine's thread count, which is what lets CI reproduce this machine's
outcomes and the failure frames re-run a failed trial.
"""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.experiment.observer import View
from typetele.experiment.runner import retrieve_plans
from typetele.experiment.trial import TrialContext, TrialSpec, run_trial

SEED = 0


@pytest.fixture(scope="module")
def context():
    ctx = TrialContext(retrieve_plans(["pick_place"]))
    yield ctx
    ctx.close()


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    """(printed rows, trials.jsonl records, out folder) of ``bench teleop`` on pick_place, one trial per system."""
    out = tmp_path_factory.mktemp("bench") / "out"
    with pytest.MonkeyPatch.context() as patch:
        for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # the workers inherit these
            patch.setenv(name, "1")
        result = CliRunner().invoke(app, ["bench", "teleop", "--tasks", "pick_place", "--trials", "1", "--seed",
                                          str(SEED), "--workers", "2", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.output.strip().splitlines()[-1])["results"]
    trials = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    return rows, {t["system"]: t for t in trials}, out


def _same_trial(here, there):
    """The two records agree on everything but the wall-clock time."""
    mine = json.loads(json.dumps(here.as_dict()))  # as the worker's record went through JSON
    return {k: v for k, v in mine.items() if k != "wall_s"} == {k: v for k, v in there.items() if k != "wall_s"}


def test_a_type_guided_trial_ends_at_its_success_as_in_a_worker_process(context, bench):
    result, images = run_trial(context, TrialSpec("pick_place", "type_guided", SEED))
    assert result.success and result.failure is None and result.error is None and images == []
    assert 3.0 < result.duration_s < 15.0
    assert _same_trial(result, bench[1]["type_guided"])


def test_a_retargeting_trial_is_deterministic_and_explained(context, bench):
    result, images = run_trial(context, TrialSpec("pick_place", "retargeting", SEED),
                               views=[View(2.0, "early"), View(3.0, "at the ball", body="ball")])
    assert _same_trial(result, bench[1]["retargeting"])  # the views change nothing
    assert len(images) == 2 and all(i.shape == (360, 480, 3) and i.std() > 5 for i in images)
    assert not (images[0] == images[1]).all()
    if not result.success:
        assert result.failure is not None and result.failure.kind and result.failure.detail


def test_bench_teleop_prints_the_issues_json_and_writes_table_chart_frames(bench):
    rows, trials, out = bench
    assert [(r["task"], r["system"]) for r in rows] == [("pick_place", "type_guided"), ("pick_place", "retargeting")]
    for row in rows:
        assert set(row) == {"task", "system", "success_rate", "t_all_s", "t_single_s", "trials", "corrections",
                            "errors"}
        assert row["trials"] == 1 and 0.0 <= row["success_rate"] <= 1.0 and row["t_all_s"] > 0
        assert row["errors"] == 0 and row["corrections"] == 0  # the plan's type is the task's
        assert (row["t_single_s"] is None) == (row["success_rate"] == 0.0)
    assert "| Pick and Place | type_guided |" in (out / "table.md").read_text()
    assert (out / "chart.png").stat().st_size > 10_000
    kinds = {(t["system"], t["failure"]["kind"]) for t in trials.values() if t["failure"]}
    assert {p.name for p in (out / "failures").glob("*.png")} == {f"{s}_{k}.png" for s, k in kinds}


def test_bench_teleop_refuses_an_unknown_task():
    result = CliRunner().invoke(app, ["bench", "teleop", "--tasks", "pick_plaice", "--trials", "1"])
    assert result.exit_code != 0 and "unknown task 'pick_plaice'" in result.output


def test_bench_teleop_refuses_an_unknown_operator():
    result = CliRunner().invoke(app, ["bench", "teleop", "--tasks", "pick_place", "--operator", "expert"])
    assert result.exit_code != 0 and "unknown operator 'expert'" in result.output
