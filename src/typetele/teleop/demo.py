"""The demo: retrieve a task's plan, teleoperate it in simulation with the scripted operator, record it.

For each episode the simulated scene is reset with the episode's seed, a scripted
operator (seeded the same) follows the plan through a :class:`Session` on simulated
time with type-guided mapping, and a :class:`~typetele.record.SimTimeRecorder`
writes the episode to the dataset; afterwards each episode's RGB becomes an mp4.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from typetele.errors import TypeteleError

DATASET_NAME = "dataset.zarr"


def sim_hand_families() -> tuple[str, ...]:
    """Hand families with a left and a right model that the simulator can mount (one root body)."""
    from typetele.robots.hands import HANDS

    return tuple(sorted({s.family for s in HANDS.values() if s.palm_body != "world"}))


def _check_recordable(family: str, families: tuple[str, ...]) -> None:
    """Refuse a hand family whose joints do not fit the recording layout, before anything is loaded."""
    from typetele.record.frame import N_HAND_JOINTS, fits_recording
    from typetele.robots.hands import load_hand

    joints = load_hand(f"{family}_right").n_joints
    if not fits_recording(joints):
        fitting = [f for f in families if fits_recording(load_hand(f"{f}_right").n_joints)]
        raise TypeteleError(
            f"--hand {family}: its hands have {joints} joints, but a recording holds {N_HAND_JOINTS} a hand "
            f"(typetele.record.frame), and the demo records; hands it can record: {', '.join(fitting)}")


@dataclass(frozen=True, kw_only=True)
class DemoConfig:
    """What the demo runs.

    Attributes:
        task: task name (:data:`typetele.sim.tasks.TASKS`).
        episodes: how many episodes (seeds ``seed .. seed + episodes - 1``).
        out: folder for the dataset, the videos and ``summary.json``.
        seed: first seed (scene placement and operator).
        fps: recording rate, frames per simulated second.
        width, height: camera image size, px.
        max_seconds: cut each episode after this many simulated seconds (``None``: when the
            operator is done, at most 1.5 x the task's time limit).
        backend: retrieval backend (``offline`` needs no network).
        video: write an mp4 per episode.
        fast_render: render without shadows and multisampling (see :class:`~typetele.teleop.rig.SimRig`).
        hand: robot hand family on both arms (``leap``, ``allegro``); the library needs its postures. A
            family with other than 16 joints a hand (``shadow``) is refused: a recording holds 16.
    """

    task: str = "pick_place"
    episodes: int = 1
    out: Path = Path("typetele_demo")
    seed: int = 0
    fps: float = 15.0
    width: int = 640
    height: int = 480
    max_seconds: float | None = None
    backend: str = "offline"
    video: bool = True
    fast_render: bool = True
    hand: str = "leap"

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise TypeteleError(f"--episodes must be >= 1, got {self.episodes}")
        families = sim_hand_families()
        if self.hand not in families:
            raise TypeteleError(f"--hand {self.hand!r} is not a simulated hand; valid: {', '.join(families)}")
        _check_recordable(self.hand, families)
        if self.max_seconds is not None and not self.max_seconds > 0:
            raise TypeteleError(f"--max-seconds must be > 0 s, got {self.max_seconds}")
        if self.width % 2 or self.height % 2:
            raise TypeteleError(f"camera size must be even for the video, got {self.width}x{self.height}")


@dataclass
class EpisodeResult:
    """One episode's outcome (times in simulated seconds unless ``wall_s``).

    ``success`` is the task's success achieved at some moment (held 0.2 s), first at ``success_s``;
    the episode runs on to the operator's end so that the recording shows the whole demonstration.
    """

    episode: int | None
    seed: int
    success: bool
    duration_s: float
    success_s: float | None
    frames: int
    fps: float
    wall_s: float
    commands: list[str] = field(default_factory=list)
    type_changes: list[str] = field(default_factory=list)
    video: str | None = None


@dataclass
class DemoSummary:
    """The demo's outcome; ``workspace`` is each arm's target box (its base frame, m) the sessions clamped into."""

    task: str
    plan: dict[str, Any]
    dataset: str
    episodes: list[EpisodeResult]
    retrieval_s: float
    workspace: dict[str, dict[str, list[float]]] = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        return sum(e.success for e in self.episodes) / len(self.episodes)

    def as_dict(self) -> dict[str, Any]:
        fps = [e.fps for e in self.episodes if e.fps == e.fps]
        return {
            "task": self.task,
            "success_rate": self.success_rate,
            "successes": sum(e.success for e in self.episodes),
            "episodes": [asdict(e) for e in self.episodes],
            "recording_fps_min": min(fps) if fps else None,
            "dataset": self.dataset,
            "retrieval_s": round(self.retrieval_s, 2),
            "workspace": self.workspace,
            "plan": self.plan,
        }


def run_demo(config: DemoConfig, *, progress: Callable[[int, float, float], None] | None = None,
             log: Callable[[str], None] | None = None) -> DemoSummary:
    """Run the demo; ``progress(episode, sim_seconds_done, sim_seconds_total)`` is called now and then."""
    from typetele.library import TypeLibrary
    from typetele.record import EpisodeWriter, RecorderConfig, SimTimeRecorder, write_episode_video
    from typetele.record.writer import check_can_record
    from typetele.retrieval.backends import make_retriever
    from typetele.sim.tasks import make_task
    from typetele.teleop.episode import operator_session, run_episode
    from typetele.teleop.rig import SimRig

    say = log or (lambda text: None)
    out = Path(config.out)
    recorder_config = RecorderConfig(fps=config.fps)
    points, image = recorder_config.sampler.num_points, (config.height, config.width)
    # an existing store of another camera size or rate is refused now, before any slow load or recording
    check_can_record(out / DATASET_NAME, fps=config.fps, num_points=points, rgb_shape=image)
    task = make_task(config.task)
    library = TypeLibrary.load()
    start = time.perf_counter()
    retriever = make_retriever(config.backend, library)
    retriever.load()
    plan = retriever.retrieve(task.description)
    retrieval_s = time.perf_counter() - start
    say(f"plan for {task.description!r}: " + "; ".join(
        f"step {i + 1}: left={s.left} right={s.right}" for i, s in enumerate(plan.steps)))
    sim = SimRig(task, width=config.width, height=config.height, fast_render=config.fast_render, hand=config.hand)
    out.mkdir(parents=True, exist_ok=True)
    writer = EpisodeWriter(out / DATASET_NAME, fps=config.fps, num_points=points, rgb_shape=image,
                           metadata={"task": task.name, "plan": plan.as_dict(), "source": "typetele demo"})
    results: list[EpisodeResult] = []
    try:
        for k in range(config.episodes):
            seed = config.seed + k
            sim.reset(seed)
            session, operator = operator_session(
                sim, plan, library, seed, record_fps=config.fps,
                recorder=lambda sources: SimTimeRecorder(writer, sources, recorder_config))
            session.start_recording()
            kept: list[int | None] = []
            outcome = run_episode(
                sim, session, operator, limit_s=config.max_seconds,
                before_stop=lambda s, kept=kept: kept.append(s.stop_recording(keep=True)),
                progress=None if progress is None else (lambda done, total, k=k: progress(k, done, total)))
            index, success = kept[0], outcome.success
            result = EpisodeResult(
                episode=index, seed=seed, success=success, duration_s=round(outcome.duration_s, 3),
                success_s=None if outcome.success_s is None else round(outcome.success_s, 3),
                frames=int(session.last_episode.get("frames", 0)), fps=round(session.recorded_fps(), 2),
                wall_s=round(outcome.wall_s, 2),
                commands=[e.message for e in session.events if e.kind in ("next", "previous", "switch")],
                type_changes=[f"{c.side}: {c.old} -> {c.new} ({c.reason})" for c in session.plan_runner.changes],
            )
            if config.video and index is not None:
                path = out / "videos" / f"episode_{index:03d}.mp4"
                write_episode_video(out / DATASET_NAME, index, path, view="rgb")
                result.video = str(path)
            results.append(result)
            lost = session.recorder.status() if session.recorder is not None else None
            if lost is not None and lost.errors:
                say(f"warning: episode {k + 1}: {lost.errors} frame(s) not recorded; the last: {lost.last_error}")
            say(f"episode {k + 1}/{config.episodes} (seed {seed}): {'success' if success else 'failed'} "
                f"in {result.duration_s:.1f} s simulated, {result.frames} frames at {result.fps} fps")
    finally:
        writer.close()
        sim.close()
    workspace = {side: {"lower": box.lower.tolist(), "upper": box.upper.tolist()}
                 for side, box in (sim.rig.workspace or {}).items()}
    summary = DemoSummary(task=task.name, plan=plan.as_dict(), dataset=str(out / DATASET_NAME), episodes=results,
                          retrieval_s=retrieval_s, workspace=workspace)
    (out / "summary.json").write_text(json.dumps(summary.as_dict(), indent=2) + "\n", encoding="utf-8")
    return summary
