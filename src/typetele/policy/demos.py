"""Successful demonstrations of a task, recorded with either teleoperation system, for training policies.

An operator model (the scripted one by default) teleoperates through the experiment's own path:
each seed is first run as a trial of the teleoperation experiment
(:func:`typetele.experiment.trial.run_trial`, no camera, deterministic) by the same operator model,
and a seed whose trial succeeded is run again with the camera and the recorder
(:func:`typetele.teleop.episode.operator_session` and :func:`~typetele.teleop.episode.run_episode`,
ending at the success as a person would) into the store. An episode whose recorded run did not succeed
after all is discarded.
Seeds ``seed, seed + 1, ...`` are tried until ``n`` demonstrations are recorded, or until
the seeds left of ``max_attempts`` are too few to make up the rest (then it stops early and says so).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from typetele.policy.errors import PolicyError


@dataclass(frozen=True, kw_only=True)
class DemoSettings:
    """How the demonstrations are recorded.

    Attributes:
        fps: recording rate, frames per simulated second.
        width, height: camera image size, px (the rollouts observe at the same size).
        num_points: points per stored cloud.
        record_rgb: store the camera images too (for videos and the LeRobot export).
        operator: the operator model that screens and records (:data:`typetele.teleop.operators.OPERATORS`).
    """

    fps: float = 15.0
    width: int = 640
    height: int = 480
    num_points: int = 4096
    record_rgb: bool = True
    operator: str = "scripted"

    def __post_init__(self) -> None:
        from typetele.teleop.operators import OPERATORS

        if self.operator not in OPERATORS:
            raise PolicyError(f"demonstrations: unknown operator {self.operator!r}; valid: {', '.join(OPERATORS)}")
        if not self.fps >= 1:
            raise PolicyError(f"demonstrations: fps must be >= 1, got {self.fps!r}")
        if self.width < 2 or self.height < 2 or self.width % 2 or self.height % 2:
            raise PolicyError(f"demonstrations: camera size must be even and >= 2 px, got {self.width}x{self.height}")
        if self.num_points < 1:
            raise PolicyError(f"demonstrations: num_points must be >= 1, got {self.num_points}")


@dataclass
class Collection:
    """What :func:`collect_demos` did: the store, the seeds recorded, the seeds tried."""

    task: str
    system: str
    store: Path
    wanted: int
    demo_seeds: list[int] = field(default_factory=list)
    tried: list[int] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def complete(self) -> bool:
        return len(self.demo_seeds) >= self.wanted


def sampler_metadata(settings: DemoSettings, sampler: Any, depth_stride: int) -> dict[str, Any]:
    """The store attributes a rollout needs to observe as the recorder did."""
    return {
        "point_cloud_sampler": {"crop_lo": [float(v) for v in sampler.crop.lo],
                                "crop_hi": [float(v) for v in sampler.crop.hi],
                                "voxel_size": float(sampler.voxel_size), "depth_stride": int(depth_stride)},
        "camera": {"width": settings.width, "height": settings.height, "fast_render": True},
    }


class DemoCollector:
    """Records demonstrations of tasks with either system; keeps the library, plans and rigs between calls.

    Args:
        plans: task -> its retrieved plan (JSON form, :func:`typetele.experiment.runner.retrieve_plans`).
        settings: recording settings.
    """

    def __init__(self, plans: dict[str, dict[str, Any]], settings: DemoSettings | None = None) -> None:
        from typetele.experiment.trial import TrialContext

        self.settings = settings or DemoSettings()
        self.context = TrialContext(plans)
        self._plans = plans
        self._cameras: dict[str, Any] = {}

    def close(self) -> None:
        self.context.close()
        for rig in self._cameras.values():
            rig.close()
        self._cameras.clear()

    def _camera_rig(self, task: str) -> Any:
        from typetele.sim.tasks import make_task
        from typetele.teleop.rig import SimRig

        if task not in self._cameras:
            s = self.settings
            self._cameras[task] = SimRig(make_task(task), width=s.width, height=s.height, fast_render=True)
        return self._cameras[task]

    def screen(self, task: str, system: str, seed: int) -> bool:
        """Whether the experiment's trial of ``task`` with ``system`` on ``seed`` succeeds (no camera)."""
        from typetele.experiment.trial import TrialSpec, run_trial

        result, _ = run_trial(self.context, TrialSpec(task, system, seed, operator=self.settings.operator))
        return bool(result.success)

    def record(self, task: str, system: str, seed: int, writer: Any) -> bool:
        """Record one episode of ``task`` with ``system`` on ``seed``; kept (True) only when it succeeded."""
        from typetele.experiment.human_grasps import human_grasps
        from typetele.record import PointCloudSampler, RecorderConfig, SimTimeRecorder
        from typetele.sim.success import SuccessMonitor
        from typetele.teleop.episode import operator_session, run_episode

        sim = self._camera_rig(task)
        sim.reset(seed)
        baseline = system == "retargeting"
        s = self.settings
        config = RecorderConfig(fps=s.fps, sampler=PointCloudSampler(num_points=s.num_points, seed=seed),
                                record_rgb=s.record_rgb)
        session, operator = operator_session(
            sim, self.context.plan(task), self.context.library, seed, system=system,
            retargeting=self.context.retargeting() if baseline else None,
            human_grasps=human_grasps() if baseline else None, record_fps=s.fps, operator=s.operator,
            recorder=lambda sources: SimTimeRecorder(writer, sources, config))
        monitor = SuccessMonitor(sim.success)
        kept: list[int | None] = []
        session.start_recording()
        run_episode(sim, session, operator, stop_on_success=True, on_check=monitor.update,
                    before_stop=lambda s: kept.append(s.stop_recording(keep=monitor.achieved)))
        return monitor.achieved and bool(kept) and kept[0] is not None

    def collect(self, task: str, system: str, n: int, store: Path | str, *, seed: int = 0,
                max_attempts: int | None = None, screen: bool = True,
                log: Callable[[str], None] | None = None) -> Collection:
        """Record ``n`` successful demonstrations of ``task`` with ``system`` into ``store`` (created or appended)."""
        from typetele.record import EpisodeWriter, RecorderConfig
        from typetele.teleop.episode import SYSTEMS

        if system not in SYSTEMS:
            raise PolicyError(f"unknown system {system!r}; the systems are {', '.join(SYSTEMS)}")
        if n < 1:
            raise PolicyError(f"demonstrations: n must be >= 1, got {n}")
        say = log or (lambda text: None)
        attempts = max_attempts if max_attempts is not None else 3 * n
        s = self.settings
        sampler = RecorderConfig().sampler
        metadata = {"task": task, "system": system, "operator": s.operator, "plan": self._plans[task],
                    "source": "typetele policy demos",
                    **sampler_metadata(s, sampler, RecorderConfig().depth_stride)}
        result = Collection(task, system, Path(store), n)
        start = time.perf_counter()
        writer = EpisodeWriter(store, fps=s.fps, num_points=s.num_points,
                               rgb_shape=(s.height, s.width) if s.record_rgb else None, metadata=metadata)
        try:
            for k in range(attempts):
                if result.complete:
                    break
                missing = n - len(result.demo_seeds)
                if missing > attempts - k:
                    say(f"{task} {system}: {len(result.demo_seeds)}/{n} demonstrations after {k} seeds; the "
                        f"{attempts - k} seeds left of {attempts} cannot make up {missing}, stopping")
                    break
                trial_seed = seed + k
                result.tried.append(trial_seed)
                if screen and not self.screen(task, system, trial_seed):
                    say(f"{task} {system} seed {trial_seed}: the trial failed; not recorded")
                    continue
                if self.record(task, system, trial_seed, writer):
                    result.demo_seeds.append(trial_seed)
                    say(f"{task} {system} seed {trial_seed}: demonstration {len(result.demo_seeds)}/{n} recorded")
                else:
                    say(f"{task} {system} seed {trial_seed}: the recorded run failed; discarded")
        finally:
            writer.close()
        result.wall_s = round(time.perf_counter() - start, 2)
        return result
