"""The practised operator (the experiment's default) through the full session on every task, type-guided mapping.

Each task runs once, at seed 7 for every task (not a seed of the scripted proofs, and not
chosen per task), in one module-scoped set of trials that the tests below share. A trial is
deterministic (simulated time, devices polled inline), so CI gets the outcome this machine
gets; ``tests/experiment/test_trials.py`` checks that across processes.

Single trials are not all successes: on tuning seeds 0-9 the practised operator sprays the
plant in 2 of 10 trials (the index stalls short of the trigger's travel), and Table 1 (seeds
1000+) has spray at 60% and the new scissors at 10% (see docs/experiment.md), so requiring
every task at one seed would either fail or need a seed picked because it passes. Instead
every trial must run and explain itself, and the operator must complete
:data:`MIN_COMPLETED` of the nine tasks: a regression in the session, the mapping or the
operator on any two tasks fails it.
"""

from __future__ import annotations

import pytest

from typetele.experiment.observer import FAILURE_KINDS
from typetele.experiment.runner import retrieve_plans
from typetele.experiment.trial import TrialContext, TrialResult, TrialSpec, run_trial
from typetele.sim.tasks import TASKS

SEED = 7
MIN_COMPLETED = 8  # of the nine tasks, at SEED


@pytest.fixture(scope="module")
def trials() -> dict[str, TrialResult]:
    context = TrialContext(retrieve_plans(list(TASKS)))
    try:
        return {task: run_trial(context, TrialSpec(task, "type_guided", SEED, "practised"))[0] for task in TASKS}
    finally:
        context.close()


@pytest.mark.parametrize("task", list(TASKS))
def test_every_trial_runs_and_explains_its_outcome(trials, task):
    result = trials[task]
    assert result.error is None, result.error
    assert result.duration_s <= 1.5 * TASKS[task].time_limit
    if result.success:
        assert result.failure is None
    else:
        assert result.failure is not None and result.failure.kind in FAILURE_KINDS and result.failure.detail


def test_the_operator_completes_the_tasks(trials):
    failed = {task: f"{r.failure.kind}: {r.failure.detail}" for task, r in trials.items()
              if not r.success and r.failure is not None}
    assert sum(r.success for r in trials.values()) >= MIN_COMPLETED, failed
