"""The paper's teleoperation experiment in simulation: every task, both systems, N seeded trials, in parallel.

Plans are retrieved once (offline backend) and handed to worker processes, each of
which keeps its rigs and the baseline's mappers between trials. Trial ``k`` of a task
uses seed ``seed + k`` under both systems: the same scene, operator and noise. After
the trials, one failure of each kind per system is run again with a camera to
render the moment it showed.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from typetele.errors import TypeteleError
from typetele.experiment.observer import FAILURE_KINDS, Diagnosis, View
from typetele.experiment.report import SYSTEM_ORDER, bar_chart, markdown_table, summarize
from typetele.experiment.trial import TrialContext, TrialResult, TrialSpec, run_trial

_CONTEXT: TrialContext | None = None


def _init_worker(plans: dict[str, dict[str, Any]]) -> None:
    global _CONTEXT
    os.environ.setdefault("MUJOCO_GL", "egl")
    _CONTEXT = TrialContext(plans)


def _run_in_worker(spec: TrialSpec, views: Sequence[View] = (), side: str = "right") -> tuple[TrialResult, Any]:
    assert _CONTEXT is not None, "worker not initialised"
    return run_trial(_CONTEXT, spec, views=views, view_side=side)


@dataclass(frozen=True, kw_only=True)
class ExperimentConfig:
    """What the experiment runs.

    Attributes:
        tasks: task names, in the order the table lists them.
        trials: trials per task and system.
        seed: seed of the first trial (trial ``k`` uses ``seed + k``). Seeds 0-99 are for
            tuning; the reported runs start at 1000.
        systems: which systems (default both).
        workers: processes (default: one per CPU core).
        out: folder for results.json, table.md, chart.png and failures/ (``None``: nothing written).
        failure_frames: render one frame per failure kind and system.
        operator: the operator model (:data:`typetele.teleop.operators.OPERATORS`).
        corrections: the operator corrects the retrieved plan's types ("switch ...").
    """

    tasks: Sequence[str]
    trials: int = 20
    seed: int = 1000
    systems: Sequence[str] = SYSTEM_ORDER
    workers: int | None = None
    out: Path | None = None
    failure_frames: bool = True
    operator: str = "practised"
    corrections: bool = True

    def __post_init__(self) -> None:
        from typetele.sim.tasks import TASKS
        from typetele.teleop.episode import SYSTEMS
        from typetele.teleop.operators import OPERATORS

        if self.operator not in OPERATORS:
            raise TypeteleError(f"unknown operator {self.operator!r}; the operators are {', '.join(OPERATORS)}")

        if self.trials < 1:
            raise TypeteleError(f"--trials must be >= 1, got {self.trials}")
        for task in self.tasks:
            if task not in TASKS:
                raise TypeteleError(f"unknown task {task!r}; the tasks are {', '.join(TASKS)} (or 'all')")
        for system in self.systems:
            if system not in SYSTEMS:
                raise TypeteleError(f"unknown system {system!r}; the systems are {', '.join(SYSTEMS)}")
        if self.workers is not None and self.workers < 1:
            raise TypeteleError(f"--workers must be >= 1, got {self.workers}")


def retrieve_plans(tasks: Sequence[str]) -> dict[str, dict[str, Any]]:
    """task -> the offline retriever's plan for its description (JSON form)."""
    from typetele.library import TypeLibrary
    from typetele.retrieval.backends import make_retriever
    from typetele.sim.tasks import make_task

    library = TypeLibrary.load()
    retriever = make_retriever("offline", library)
    retriever.load()
    return {task: retriever.retrieve(make_task(task).description).as_dict() for task in tasks}


def _side_by_side(images: Sequence[Any], labels: Sequence[str]) -> Any:
    """One PIL image of ``images`` (RGB arrays of one height) left to right, each labelled at its bottom."""
    from PIL import Image, ImageDraw

    pictures = [Image.fromarray(i) for i in images]
    out = Image.new("RGB", (sum(p.width for p in pictures) + 4 * (len(pictures) - 1), pictures[0].height), "white")
    x = 0
    for picture, label in zip(pictures, labels, strict=True):
        out.paste(picture, (x, 0))
        if label:
            draw = ImageDraw.Draw(out)
            draw.rectangle([x, out.height - 20, x + 8 + 7 * len(label), out.height], fill=(0, 0, 0))
            draw.text((x + 4, out.height - 16), label, fill=(255, 255, 255))
        x += picture.width + 4
    return out


def _caption(image: Any, lines: Sequence[str], width: int = 78) -> Any:
    """The image (array or PIL) with ``lines`` (wrapped at ``width`` characters per 480 px) in a black band on top."""
    import textwrap

    from PIL import Image, ImageDraw

    picture = Image.fromarray(image) if not isinstance(image, Image.Image) else image.copy()
    lines = [part for line in lines for part in textwrap.wrap(line, width * max(1, picture.width // 480))]
    draw = ImageDraw.Draw(picture)
    height = 14 * len(lines) + 8
    draw.rectangle([0, 0, picture.width, height], fill=(0, 0, 0))
    for i, line in enumerate(lines):
        draw.text((6, 4 + 14 * i), line, fill=(255, 255, 255))
    return picture


def _failure_examples(trials: Sequence[TrialResult], tasks: Sequence[str]) -> list[TrialResult]:
    """The first failed trial (in task order) of each (system, failure kind)."""
    chosen: dict[tuple[str, str], TrialResult] = {}
    order = {t: i for i, t in enumerate(tasks)}
    for trial in sorted(trials, key=lambda t: (order[t.task], t.seed)):
        if trial.failure is not None:
            chosen.setdefault((trial.system, trial.failure.kind), trial)
    return list(chosen.values())


def run_experiment(config: ExperimentConfig, *, log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the experiment; returns ``{"results": rows, "trials": [...], "files": {...}, "wall_s": s}``."""
    from typetele.sim.tasks import make_task

    say = log or (lambda text: None)
    start = time.perf_counter()
    specs = [TrialSpec(task, system, config.seed + k, config.operator, config.corrections) for task in config.tasks
             for system in config.systems for k in range(config.trials)]
    workers = max(1, min(config.workers or os.cpu_count() or 1, len(specs)))
    say(f"retrieving the plans of {len(config.tasks)} task(s) ...")
    plans = retrieve_plans(config.tasks)
    say(f"running {len(specs)} trials on {workers} process(es) ...")
    trials: list[TrialResult] = []
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_init_worker,
                             initargs=(plans,)) as pool:
        futures = [pool.submit(_run_in_worker, spec) for spec in specs]
        for done, (spec, future) in enumerate(zip(specs, futures, strict=True), 1):
            try:
                result, _ = future.result()
            except Exception as exc:  # the worker itself broke (killed, out of memory): still an error, not physics
                result = TrialResult(task=spec.task, system=spec.system, seed=spec.seed, success=False, duration_s=0.0,
                                     wall_s=0.0, error=f"{type(exc).__name__}: {exc}")
            trials.append(result)
            how = ("success" if result.success else f"ERROR {result.error}" if result.error
                   else f"failed ({result.failure.kind if result.failure else '?'})")
            say(f"[{done}/{len(specs)}] {result.task} {result.system} seed {result.seed}: {how} in "
                f"{result.duration_s:.1f} s simulated, {result.wall_s:.1f} s wall "
                f"({time.perf_counter() - start:.0f} s so far)")
        frames: list[tuple[TrialResult, Any]] = []
        if config.failure_frames and config.out is not None:
            examples = _failure_examples(trials, config.tasks)
            if examples:
                say(f"rendering {len(examples)} failure frame(s) ...")
            reruns = [pool.submit(_run_in_worker, TrialSpec(t.task, t.system, t.seed, config.operator,
                                                            config.corrections), t.failure.views,  # type: ignore[union-attr]
                                  t.failure.side) for t in examples]  # type: ignore[union-attr]
            frames = [(t, f.result()[1]) for t, f in zip(examples, reruns, strict=True)]
    titles = {task: make_task(task).title for task in config.tasks}
    rows = summarize(trials, config.tasks)
    files: dict[str, Any] = {}
    if config.out is not None:
        files = _write_outputs(config.out, rows, trials, frames, titles, plans)
    return {"results": rows, "trials": [t.as_dict() for t in trials], "files": files,
            "wall_s": round(time.perf_counter() - start, 1), "workers": workers}


def _write_outputs(out: Path, rows: list[dict[str, Any]], trials: list[TrialResult],
                   frames: list[tuple[TrialResult, Any]], titles: dict[str, str],
                   plans: dict[str, dict[str, Any]]) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({"results": rows, "plans": plans}, indent=2) + "\n", "utf-8")
    with (out / "trials.jsonl").open("w", encoding="utf-8") as f:
        for trial in trials:
            f.write(json.dumps(trial.as_dict()) + "\n")
    (out / "table.md").write_text(markdown_table(rows, titles=titles) + "\n", "utf-8")
    files: dict[str, Any] = {"results": str(out / "results.json"), "table": str(out / "table.md"),
                             "chart": str(bar_chart(rows, out / "chart.png", titles=titles)), "failures": []}
    for trial, images in frames:
        if not images:
            continue
        failure: Diagnosis = trial.failure  # type: ignore[assignment]
        path = out / "failures" / f"{trial.system}_{failure.kind}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        labels = [f"{v.label}, t = {v.at_s:.1f} s" if v.label else "" for v in failure.views] or [""]
        _caption(_side_by_side(images, labels[: len(images)]),
                 [f"{trial.system}: {failure.kind} - {FAILURE_KINDS[failure.kind]}",
                         f"{titles[trial.task]}, seed {trial.seed}, t = {failure.at_s:.1f} s: {failure.detail}"]
                 ).save(path)
        files["failures"].append(str(path))
    return files
