"""A recorded demonstration's actions played back open loop through the rollout's rig.

When a policy fails a task, this tells which part failed: the rollout's rig (the same
controllers, run as a rollout runs them: one action per recorded frame, held until the
next) driven by the demonstration's own actions on the demonstration's own seed either
does the task again, or it does not, and then no policy that copies the demonstrations
can do it through this rig either. The episode's seed is not in the store; the bench's log
names it (``seed S: demonstration K/N recorded``) and its ``results.json`` lists it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.policy.errors import PolicyError

F32Array = npt.NDArray[np.float32]


class ReplayRunner:
    """Stands where :class:`~typetele.policy.rollout.ChunkRunner` stands: each frame's action is the next recorded
    one (the last held after the end), whatever the observation.

    Args:
        actions: (T, 44) the episode's recorded actions (m, rad).
    """

    def __init__(self, actions: npt.ArrayLike) -> None:
        self.actions = np.asarray(actions, dtype=np.float32)
        if self.actions.ndim != 2 or len(self.actions) == 0:
            raise PolicyError(f"a replay needs (T, D) actions with T >= 1, got shape {self.actions.shape}")
        self.frame = 0
        self.inference_s: list[float] = []  # no inference: the rig's statistics stay empty

    def reset(self, seed: int | None = None) -> None:
        self.frame = 0

    def act(self, cloud: npt.ArrayLike, state: npt.ArrayLike) -> F32Array:
        action = self.actions[min(self.frame, len(self.actions) - 1)]
        self.frame += 1
        return action.copy()

    def peek(self) -> F32Array | None:
        return self.actions[self.frame].copy() if self.frame < len(self.actions) else None


def replay_episode(store: Path | str, episode: int, seed: int, *, task: str | None = None,
                   video_dir: Path | str | None = None, limit_s: float | None = None,
                   execution: str = "hold") -> dict[str, Any]:
    """Replay episode ``episode`` of ``store`` on ``seed`` (``task``: default the store's) and judge it.

    ``execution``: as :meth:`~typetele.policy.rollout.SimPolicyRig.run` (``hold`` or ``interpolate``).

    Returns:
        ``{"task", "store", "episode", "seed", "recorded_frames", "recorded_s", "success", "success_s",
        "duration_s", "video"}``; times in simulated s.
    """
    from typetele.policy.rollout import SimPolicyRig
    from typetele.policy.train import observation_settings
    from typetele.record.reader import DatasetReader

    reader = DatasetReader(store)
    if not 0 <= episode < reader.num_episodes:
        raise PolicyError(f"{store} has episodes 0..{reader.num_episodes - 1}; there is no episode {episode}")
    recorded_task = reader.metadata.get("task")
    task = task or recorded_task
    if not task:
        raise PolicyError(f"{store} does not say which task it recorded; name it (--task)")
    if recorded_task and task != recorded_task:
        raise PolicyError(f"{store} recorded {recorded_task!r}, not {task!r}: its actions would drive another scene")
    chosen = reader.episode(episode)
    actions = np.asarray(chosen.array("action"))
    points = int(reader.metadata.get("num_points") or 4096)
    rig = SimPolicyRig(task, observation_settings(reader.metadata, points), float(reader.fps))
    video = None if video_dir is None else Path(video_dir) / f"{task}_episode{episode:03d}_seed{seed:04d}.mp4"
    try:
        result = rig.run(ReplayRunner(actions), seed, limit_s=limit_s, video=video, execution=execution)
    finally:
        rig.close()
    return {"task": task, "store": str(store), "episode": episode, "seed": seed, "execution": execution,
            "recorded_frames": len(actions),
            "recorded_s": round(len(actions) / float(reader.fps), 3), "success": result.success,
            "success_s": result.success_s, "duration_s": result.duration_s, "video": result.video}
