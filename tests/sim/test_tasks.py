"""The nine task scenes: they build, reset per seed, and their success checks read the simulation state."""

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.errors import UnknownNameError
from typetele.sim.tasks import TASKS, make_task
from typetele.sim.tasks.base import set_free_pose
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


def _solved_by_state(name, model, data):
    """Put the simulation in a state that completes the task, where that needs no grasp."""
    from typetele.sim.tasks import pick_place, scissors, spray

    if name == "pick_place":
        set_free_pose(model, data, "ball", pick_place.BASKET + np.array([0.0, 0.0, 0.04]))
        return True
    if name == "spray":
        data.qpos[model.joint("trigger_hinge").qposadr[0]] = spray.TRAVEL
        return True
    if name == "scissors":
        sc = data.xpos[model.body("paper").id] - np.array([0.0, -0.04, 0.0])
        set_free_pose(model, data, "scissors", sc, [0.7071, 0, 0, -0.7071])
        data.qpos[model.joint("scissors_hinge").qposadr[0]] = 0.0
        del scissors
        return True
    return False


@pytest.mark.parametrize("name", ["pick_place", "scissors"])  # spray: success needs sprayed water, set by no state
def test_success_checks_read_the_state(name):
    task = make_task(name)
    world = World.create(extras=task.build)
    rng = np.random.default_rng(0)
    world.reset(settle=lambda m, d: task.reset(m, d, rng))
    assert not task.success(world.model, world.data)
    assert _solved_by_state(name, world.model, world.data)
    mujoco.mj_forward(world.model, world.data)
    assert task.success(world.model, world.data)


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
