"""The scripted operator completes every task through the full session, with type-guided mapping."""

from __future__ import annotations

import pytest

from typetele.experiment.runner import retrieve_plans
from typetele.experiment.trial import TrialContext, TrialSpec, run_trial
from typetele.sim.tasks import TASKS


@pytest.fixture(scope="module")
def context():
    ctx = TrialContext(retrieve_plans(list(TASKS)))
    yield ctx
    ctx.close()


@pytest.mark.parametrize("task", list(TASKS))
def test_the_operator_completes_the_task(context, task):
    result, _ = run_trial(context, TrialSpec(task, "type_guided", 7))  # a seed the scripted proofs do not use
    assert result.success, f"{task}: {result.failure}"
    assert result.duration_s <= 1.5 * TASKS[task].time_limit
