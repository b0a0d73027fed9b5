"""The nine task scenes: they build, reset per seed, and their success checks read the simulation state."""

import numpy as np
import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.errors import UnknownNameError
from typetele.sim.tasks import TASKS, make_task
from typetele.sim.world import World

PAPER_TASKS = {"pick_place", "collect_store", "handover", "pour_pan", "scissors", "spray", "kettle", "large_box",
               "two_objects"}


def test_registry_has_the_nine_tasks():
    assert set(TASKS) == PAPER_TASKS
    with pytest.raises(UnknownNameError, match="pick_place"):
        make_task("pick_plase")


@pytest.fixture(scope="module", params=sorted(PAPER_TASKS))
def task_world(request):
    task = make_task(request.param)
    world = World.create(extras=task.build)
    return task, world


def test_task_starts_unsolved_and_seeds_move_objects(task_world):
    task, world = task_world
    layouts = []
    for seed in (0, 1):
        rng = np.random.default_rng(seed)
        world.reset(settle=lambda m, d, rng=rng: task.reset(m, d, rng))
        layouts.append({k: v.copy() for k, v in task.layout.items()})
        world.step(100)  # objects settle without exploding
        assert not task.success(world.model, world.data)
        assert np.all(np.isfinite(world.data.qpos))
        assert np.abs(world.data.qvel).max() < 5.0
    assert any(not np.allclose(layouts[0][k], layouts[1][k]) for k in layouts[0])
    assert task.solution(), "every task has a scripted solution"
    for phase in task.solution():
        for side, goal in phase.hand.items():
            assert goal.type_id in task.type_ids[side]


def test_cli_lists_tasks_as_json():
    import json

    result = CliRunner().invoke(app, ["sim", "tasks", "list", "--json"])
    assert result.exit_code == 0, result.output
    infos = json.loads(result.output.strip().splitlines()[-1])
    assert {i["name"] for i in infos} == PAPER_TASKS


def test_cli_renders_a_task(tmp_path):
    out = tmp_path / "spray.png"
    result = CliRunner().invoke(app, ["sim", "render", "spray", "--out", str(out)])
    assert result.exit_code == 0, result.output
    from PIL import Image

    image = np.asarray(Image.open(out))
    assert image.shape == (480, 640, 3) and image.std() > 10
