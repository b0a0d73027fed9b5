"""A trial that breaks is an error with its message, never a physics failure; rows count them.

The broken device is the operator's real glove with its ``latest`` made to raise after a
second of the trial (pytest's monkeypatch): no real glove can be made to fail on cue.
Everything else is the real trial: MuJoCo, the session's device thread, the observer.
"""

from __future__ import annotations

import pytest

from typetele.experiment.report import markdown_table, summarize
from typetele.experiment.runner import retrieve_plans
from typetele.experiment.trial import TrialContext, TrialResult, TrialSpec, run_trial
from typetele.teleop.scripted_operator import OperatorHand


@pytest.fixture(scope="module")
def context():
    ctx = TrialContext(retrieve_plans(["pick_place"]))
    yield ctx
    ctx.close()


def test_a_device_that_raises_ends_the_trial_as_an_error(context, monkeypatch):
    real = OperatorHand.latest

    def failing(self):
        elapsed = self.operator.elapsed()
        if elapsed is not None and elapsed > 1.0:
            raise OSError("glove unplugged")
        return real(self)

    monkeypatch.setattr(OperatorHand, "latest", failing)
    result, image = run_trial(context, TrialSpec("pick_place", "type_guided", 1000, "scripted"))
    assert not result.success and result.failure is None and not image  # no failure frames for an error
    assert result.error is not None and "glove unplugged" in result.error and "OSError" in result.error
    assert 1.0 < result.duration_s < 3.0  # it stopped when the glove died, not at the script's end


def test_an_exception_inside_the_trial_is_reported_with_its_message(context, monkeypatch):
    from typetele.mapping.interpolation import InterpolationMapper

    def broken(self, frame):
        raise ValueError("mapper exploded")

    monkeypatch.setattr(InterpolationMapper, "map", broken)
    result, _ = run_trial(context, TrialSpec("pick_place", "type_guided", 1001, "practised"))
    assert result.error == "ValueError: mapper exploded" and result.failure is None
    assert result.as_dict()["error"] == "ValueError: mapper exploded"


def test_rows_count_errors_and_corrections():
    trials = [TrialResult("spray", "type_guided", 0, True, 8.0, 1.0, corrections=1),
              TrialResult("spray", "type_guided", 1, False, 2.0, 1.0, corrections=1, error="OSError: gone"),
              TrialResult("spray", "retargeting", 0, True, 9.0, 1.0)]
    rows = summarize(trials, ["spray"])
    tg, rt = rows
    assert (tg["errors"], tg["corrections"], tg["trials"], tg["success_rate"]) == (1, 2, 2, 0.5)
    assert tg["failures"] == {}  # an error is not a failure kind
    assert (rt["errors"], rt["corrections"]) == (0, 0)
    assert "| spray | type_guided | 50.0% | 86.9% | 10.0 | 8.00 | 2 | 2 | 1 | – |" in markdown_table(rows)
