"""Each task can be done: its scripted solution (wrist poses + the type's postures) succeeds in simulation.

The solutions run through the real control stack (arm profile, IK, PD hands) on
real contacts; object placements are jittered by the seed, so each proof runs
for two seeds. Success is the task's check held for 0.2 s (see ``test_success_checks``
for the near misses each check rejects).
"""

import pytest

from typetele.sim.scripted import ScriptedRunner
from typetele.sim.tasks import make_task

#: tasks whose scripted solution is proven; the others are still being worked on
PROVEN = ("pick_place", "kettle", "spray", "handover", "two_objects", "pour_pan", "large_box", "collect_store",
          "scissors")
SEEDS = (0, 1)


@pytest.mark.parametrize("name", PROVEN)
def test_scripted_solution_completes_the_task(name):
    runner = ScriptedRunner(make_task(name))
    for seed in SEEDS:  # one runner for both seeds: a run must not depend on the one before
        result = runner.run(seed)
        assert result.success, f"{name} seed {seed} failed after phases {result.phases}"
        assert result.success_time is not None and result.success_time <= result.sim_time <= runner.task.time_limit
