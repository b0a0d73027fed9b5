"""Stores for the policy tests: small synthetic ones (no simulator) and real recorded pick_place demonstrations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from typetele.record import EpisodeWriter, RecordFrame

#: the plan the offline retriever gives pick_place (fixed here so the tests need not load the retriever)
PICK_PLACE_PLAN = {"command": "Pick up the tennis ball and place it into the basket.", "backend": "offline",
                   "steps": [{"description": "Pick up the tennis ball; place it into the basket", "left": None,
                              "right": "power_sphere_grasp"}]}
POINTS = 128


@pytest.fixture(autouse=True, scope="session")
def one_torch_thread():
    """One CPU thread: on a shared machine two threads of a small model mostly wait on each other."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def synthetic_frame(episode: int, i: int, n: int, rng: np.random.Generator, *, rgb: bool = True) -> RecordFrame:
    """Frame ``i`` of ``n``: the right wrist moves along a line whose end depends on the episode, the right hand
    closes; the cloud is a blob around a 'ball' at the line's end and one around the wrist."""
    t = i / max(n - 1, 1)
    state = np.zeros(44, np.float32)
    state[0:3] = [0.36, 0.26, 1.03]
    goal = np.array([0.52, -0.24 + 0.03 * episode, 0.80])
    start = np.array([0.36, -0.26, 1.03])
    state[6:9] = start + t * (goal - start)
    state[28:44] = 1.2 * t
    action = state.copy()
    action[6:9] += 0.05 * (goal - start)
    action[28:44] = min(1.2, 1.2 * t + 0.1)
    cloud = np.concatenate([rng.normal(goal, 0.02, (POINTS // 2, 3)), rng.normal(state[6:9], 0.03, (POINTS // 2, 3))])
    image = np.full((24, 32, 3), 40 + 5 * i % 200, np.uint8) if rgb else None
    return RecordFrame(point_cloud=cloud, state=state, action=action, types=(None, "power_sphere_grasp"),
                       timestamp=i / 15.0, rgb=image)


def make_synthetic_store(path: Path, lengths: tuple[int, ...] = (40, 36), *, rgb: bool = True) -> Path:
    rng = np.random.default_rng(7)
    with EpisodeWriter(path, fps=15, num_points=POINTS, rgb_shape=(24, 32) if rgb else None,
                       metadata={"task": "pick_place", "plan": PICK_PLACE_PLAN}) as writer:
        for episode, n in enumerate(lengths):
            writer.start_episode()
            for i in range(n):
                writer.add_frame(synthetic_frame(episode, i, n, rng, rgb=rgb))
            writer.end_episode()
    return path


@pytest.fixture(scope="session")
def synthetic_store(tmp_path_factory) -> Path:
    return make_synthetic_store(tmp_path_factory.mktemp("synthetic") / "demos.zarr")


@pytest.fixture(scope="session")
def pick_place_demos(tmp_path_factory) -> Path:
    """Two successful pick_place demonstrations, type-guided, recorded through the experiment's episode path."""
    from typetele.policy.demos import DemoCollector, DemoSettings

    store = tmp_path_factory.mktemp("real") / "demos.zarr"
    collector = DemoCollector({"pick_place": PICK_PLACE_PLAN}, DemoSettings(width=160, height=120))
    try:
        result = collector.collect("pick_place", "type_guided", 2, store, seed=0, screen=False)
    finally:
        collector.close()
    assert result.demo_seeds == [0, 1], result
    return store
