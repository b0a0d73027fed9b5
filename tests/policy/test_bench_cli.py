"""``typetele bench policy`` end to end on one task with both systems, tiny settings, and its argument checks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.policy.bench import PAPER_TABLE2, PolicyBenchConfig


def test_the_paper_table_and_the_seed_split() -> None:
    ours = [PAPER_TABLE2[t]["type_guided"] for t in PAPER_TABLE2]
    theirs = [PAPER_TABLE2[t]["retargeting"] for t in PAPER_TABLE2]
    assert ours == [10, 10, 6, 9, 9, 9, 9, 9, 8] and theirs == [10, 3, 1, 1, None, None, None, None, None]
    config = PolicyBenchConfig(tasks=["kettle", "pick_place"], systems=["retargeting", "type_guided"], demos=4,
                               rollouts=3, seed=5)
    assert config.ordered() == (["pick_place", "kettle"], ["type_guided", "retargeting"])  # the paper's order
    assert config.rollout_seeds() == [17, 18, 19]  # after the 3 x 4 seeds demonstrations may use
    assert not set(config.rollout_seeds()) & set(range(5, 5 + config.attempts))


@pytest.mark.parametrize(("args", "message"), [
    (["--tasks", "juggling"], "unknown task 'juggling'"),
    (["--systems", "telepathy"], "unknown system 'telepathy'"),
    (["--preset", "huge"], "unknown policy preset 'huge'"),
    (["--demos", "3", "--max-attempts", "2"], "below --demos 3"),
])
def test_bad_arguments_get_one_line(args, message, tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["bench", "policy", "--out", str(tmp_path), *args])
    assert result.exit_code == 2 and message in result.output


@pytest.mark.slow
def test_bench_policy_trains_rolls_out_and_reports_in_the_papers_order(pick_place_demos: Path, tmp_path: Path) -> None:
    """The two recorded demonstrations stand in the bench's folder, so it trains and rolls out without recording."""
    import shutil

    out = tmp_path / "bench"
    shutil.copytree(pick_place_demos, out / "pick_place" / "type_guided" / "demos.zarr")
    result = CliRunner().invoke(app, [
        "bench", "policy", "--tasks", "pick_place", "--systems", "type_guided", "--demos", "2", "--rollouts", "2",
        "--preset", "ci", "--seed", "0", "--json", "--steps", "10", "--width", "160", "--height", "120",
        "--rollout-seconds", "1", "--threads", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "reusing the 2 demonstrations" in result.output and "retrieving the plans" not in result.output
    rows = json.loads(result.output.strip().splitlines()[-1])["results"]
    assert rows == [{"task": "pick_place", "system": "type_guided", "successes": 0, "rollouts": 2, "demos": 2,
                     "train_s": rows[0]["train_s"]}] and rows[0]["train_s"] > 0
    assert "| Pick and Place | type_guided | 0/2 | 10 | 2 |" in result.output  # the paper's count beside ours
    report = json.loads((out / "results.json").read_text())
    assert report["rollout_seeds"] == [6, 7]  # after the 3 x 2 seeds the demonstrations may use
    assert [r["seed"] for r in report["details"][0]["rollouts"]] == [6, 7]
    assert len(list((out / "pick_place" / "type_guided" / "videos").glob("*.mp4"))) == 2
    assert f"rollout pictures: {out / 'rollouts.png'}" in result.output and (out / "rollouts.png").is_file()


def test_a_system_without_its_demonstrations_gets_a_dash() -> None:
    from typetele.policy.bench import markdown_table

    rows = [{"task": "scissors", "system": "type_guided", "successes": 7, "rollouts": 10, "demos": 20, "train_s": 9.5},
            {"task": "scissors", "system": "retargeting", "successes": None, "rollouts": 0, "demos": 0,
             "train_s": None}]
    table = markdown_table(rows).splitlines()
    assert table[2] == "| Use Scissors | type_guided | 7/10 | 9 | 20 | 10 | - |"
    assert table[3] == "| Use Scissors | retargeting | - | - | 0 | - | - |"


def _collect(path: Path, n: int, *, seed: int, max_attempts: int, collector_class=None):  # type: ignore[no-untyped-def]
    """``collect`` of pick_place with the baseline into ``path``: (the collection, what it said)."""
    from typetele.policy.demos import DemoCollector, DemoSettings

    from .conftest import PICK_PLACE_PLAN

    said: list[str] = []
    collector = (collector_class or DemoCollector)({"pick_place": PICK_PLACE_PLAN}, DemoSettings(width=160, height=120))
    try:
        result = collector.collect("pick_place", "retargeting", n, path, seed=seed, max_attempts=max_attempts,
                                   log=said.append)
    finally:
        collector.close()
    return result, said


@pytest.mark.slow
def test_the_collector_records_only_successful_demonstrations(tmp_path: Path) -> None:
    """The baseline on pick_place seed 0: its trial (the experiment's own path) decides whether it is recorded."""
    from typetele.record.reader import DatasetReader

    result, said = _collect(tmp_path / "d.zarr", 1, seed=0, max_attempts=1)
    assert result.tried == [0] and DatasetReader(tmp_path / "d.zarr").num_episodes == len(result.demo_seeds)
    if result.demo_seeds:  # the baseline succeeded: one whole, successful episode
        assert result.complete and "demonstration 1/1 recorded" in said[-1]
    else:
        assert not result.complete and "the trial failed; not recorded" in said[-1]


def test_the_collector_stops_once_the_seeds_left_cannot_make_up_the_rest(tmp_path: Path) -> None:
    """A system whose every trial fails (the trial replaced by a refusal: a test double for a system
    that cannot do the task) is given up on as soon as the seeds left are fewer than the demonstrations
    missing, not after every one of its ``max_attempts``."""
    from typetele.policy.demos import DemoCollector

    class Hopeless(DemoCollector):
        def screen(self, task: str, system: str, seed: int) -> bool:
            return False

    result, said = _collect(tmp_path / "d.zarr", 3, seed=10, max_attempts=5, collector_class=Hopeless)
    assert result.tried == [10, 11, 12] and not result.complete
    assert "cannot make up 3, stopping" in said[-1]


def test_training_after_a_collection_gets_back_the_threads_the_retrieval_encoder_took() -> None:
    """Loading the sentence encoder sets torch to one thread; the bench's collection must not leave it so."""
    import torch

    from typetele.policy.bench import torch_threads_kept
    from typetele.retrieval.embedding import SentenceEmbedder

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        with torch_threads_kept():
            SentenceEmbedder().load()
            assert torch.get_num_threads() == 1  # what the encoder sets for itself
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_the_screen_and_the_recording_use_the_same_operator_model(monkeypatch: pytest.MonkeyPatch) -> None:
    """A seed is screened by the operator model that will record it: a screen by the practised operator
    (who retries grasps) passed seeds the scripted one then failed to record, and failed seeds it could."""
    import typetele.experiment.trial as trial_module
    import typetele.teleop.episode as episode_module
    from typetele.policy.demos import DemoCollector, DemoSettings, PolicyError

    from .conftest import PICK_PLACE_PLAN

    with pytest.raises(PolicyError, match="unknown operator 'clumsy'"):
        DemoSettings(operator="clumsy")
    used: dict[str, str] = {}

    class Seen(Exception):
        pass

    def fake_trial(context, spec):  # type: ignore[no-untyped-def]
        used["screen"] = spec.operator
        raise Seen

    def fake_session(*args, operator: str = "scripted", **kwargs):  # type: ignore[no-untyped-def]
        used["record"] = operator
        raise Seen

    monkeypatch.setattr(trial_module, "run_trial", fake_trial)
    monkeypatch.setattr(episode_module, "operator_session", fake_session)
    for operator in ("practised", "scripted"):
        used.clear()
        collector = DemoCollector({"pick_place": PICK_PLACE_PLAN},
                                  DemoSettings(width=160, height=120, operator=operator))
        try:
            with pytest.raises(Seen):
                collector.screen("pick_place", "type_guided", 0)
            with pytest.raises(Seen):
                collector.record("pick_place", "type_guided", 0, writer=None)
        finally:
            collector.close()
        assert used == {"screen": operator, "record": operator}
    assert DemoSettings().operator == "scripted"


def test_the_results_name_the_seed_of_each_demonstration(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Trials replaced by a test double (seed 1 alone succeeds; nothing is simulated): the cell that could not
    collect its two demonstrations is '-', and its details say which seed made the one it did record."""
    import typetele.experiment.runner as runner_module
    from typetele.policy.bench import run_policy_bench
    from typetele.policy.demos import DemoCollector

    from .conftest import PICK_PLACE_PLAN

    monkeypatch.setattr(runner_module, "retrieve_plans", lambda tasks: {"pick_place": PICK_PLACE_PLAN})
    monkeypatch.setattr(DemoCollector, "screen", lambda self, task, system, seed: seed == 1)
    monkeypatch.setattr(DemoCollector, "record", lambda self, task, system, seed, writer: True)
    report = run_policy_bench(PolicyBenchConfig(tasks=["pick_place"], systems=["type_guided"], demos=2, rollouts=1,
                                                max_attempts=3, out=tmp_path, width=32, height=24))
    assert report["results"] == [{"task": "pick_place", "system": "type_guided", "successes": None, "rollouts": 0,
                                  "demos": 1, "train_s": None}]
    assert report["details"][0]["demo_seeds"] == [1]
    assert json.loads((tmp_path / "results.json").read_text())["details"][0]["demo_seeds"] == [1]
    assert not (tmp_path / "rollouts.png").exists()  # no rollout, no sheet


def test_the_commands_take_the_rollouts_executions_by_name(tmp_path: Path) -> None:
    from typetele.cli.policy_cmds import EXECUTION_NAMES
    from typetele.policy.rollout import EXECUTIONS

    assert EXECUTION_NAMES == EXECUTIONS
    for command in (["policy", "rollout", "--checkpoint", str(tmp_path), "--task", "pick_place", "--seeds", "1"],
                    ["policy", "replay", "--data", str(tmp_path), "--seed", "1"],
                    ["bench", "policy", "--out", str(tmp_path)]):
        refused = CliRunner().invoke(app, [*command, "--execution", "teleport"])
        assert refused.exit_code == 2 and "'teleport' is not one of hold, interpolate" in refused.output, command
