"""Each task can be done: its scripted solution (wrist poses + the type's postures) succeeds in simulation.

The solutions run through the real control stack (arm profile, IK, PD hands) on
real contacts. Each proof runs for one seed (0; object placements are jittered by the
seed, and the teleoperation trials run every task on other seeds); pick-and-place, the
quickest, runs a second seed on the same runner, since a run must not depend on the one
before. Success is the task's check held for 0.2 s (see ``test_success_checks`` for the
near misses each check rejects).
"""

import pytest

from typetele.sim.scripted import ScriptedRunner
from typetele.sim.tasks import make_task

#: tasks whose scripted solution is proven; the others are still being worked on
PROVEN = ("pick_place", "kettle", "spray", "handover", "two_objects", "pour_pan", "large_box", "collect_store",
          "scissors")
SEEDS = {"pick_place": (0, 1)}  # every other task: seed 0


@pytest.mark.parametrize("name", PROVEN)
def test_scripted_solution_completes_the_task(name):
    runner = ScriptedRunner(make_task(name))
    for seed in SEEDS.get(name, (0,)):
        result = runner.run(seed)
        assert result.success, f"{name} seed {seed} failed after phases {result.phases}"
        assert result.success_time is not None and result.success_time <= result.sim_time <= runner.task.time_limit
