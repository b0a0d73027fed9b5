"""The paper's Table 2 in simulation: policies trained on each system's demonstrations, rolled out on new seeds.

Per task and system: record ``demos`` successful demonstrations (:mod:`typetele.policy.demos`,
seeds ``seed .. seed + max_attempts - 1``), train one policy with the preset, roll it out
``rollouts`` times on seeds ``seed + max_attempts, ...`` (never a demonstration's seed; the
same seeds for both systems) and count the successes. A system that cannot record
``demos`` successful demonstrations within ``max_attempts`` seeds gets "-", as in the paper.
Every stage keeps its files under ``out/<task>/<system>/`` (``demos.zarr``, ``policy/``,
``videos/``); a rerun reuses a store of exactly ``demos`` episodes of the task and system
and resumes training from its checkpoint. ``out/rollouts.png`` shows a rollout of each
(:mod:`typetele.policy.sheet`).
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from typetele.policy.errors import PolicyError

#: The paper's Table 2: successes out of 10 rollouts per task; ``None`` where it has "-".
PAPER_TABLE2: dict[str, dict[str, int | None]] = {
    "pick_place": {"type_guided": 10, "retargeting": 10},
    "collect_store": {"type_guided": 10, "retargeting": 3},
    "handover": {"type_guided": 6, "retargeting": 1},
    "pour_pan": {"type_guided": 9, "retargeting": 1},
    "scissors": {"type_guided": 9, "retargeting": None},
    "spray": {"type_guided": 9, "retargeting": None},
    "kettle": {"type_guided": 9, "retargeting": None},
    "large_box": {"type_guided": 9, "retargeting": None},
    "two_objects": {"type_guided": 8, "retargeting": None},
}
RESULT_KEYS = ("task", "system", "successes", "rollouts", "demos", "train_s")


@dataclass(frozen=True, kw_only=True)
class PolicyBenchConfig:
    """What the benchmark runs.

    Attributes:
        tasks: task names (run and listed in the paper's order).
        systems: ``type_guided`` and/or ``retargeting``.
        demos: successful demonstrations per task and system.
        rollouts: rollouts per policy.
        preset: the policy preset (``ci``, ``cpu``, ``paper``).
        seed: first demonstration seed.
        out: folder for every stage's files.
        max_attempts: seeds tried per task and system to record the demonstrations (default 3 x demos).
        steps: training steps (default: the preset's).
        width, height: camera size of the recordings and rollouts, px.
        threads: CPU threads for torch (``None``: torch's default).
        rollout_s: longest rollout, simulated s (default: 1.5 x the task's time limit).
        videos: write a video of every rollout.
        execution: how the rollouts turn actions into targets (``hold`` or ``interpolate``).
    """

    tasks: Sequence[str]
    systems: Sequence[str] = ("type_guided", "retargeting")
    demos: int = 20
    rollouts: int = 10
    preset: str = "cpu"
    seed: int = 0
    out: Path = Path("out/bench_policy")
    max_attempts: int | None = None
    steps: int | None = None
    width: int = 640
    height: int = 480
    threads: int | None = None
    rollout_s: float | None = None
    videos: bool = True
    execution: str = "hold"

    def __post_init__(self) -> None:
        from typetele.policy.config import preset
        from typetele.sim.tasks import TASKS
        from typetele.teleop.episode import SYSTEMS

        for task in self.tasks:
            if task not in TASKS:
                raise PolicyError(f"unknown task {task!r}; the tasks are {', '.join(TASKS)} (or 'all')")
        for system in self.systems:
            if system not in SYSTEMS:
                raise PolicyError(f"unknown system {system!r}; the systems are {', '.join(SYSTEMS)}")
        if not self.tasks or not self.systems:
            raise PolicyError("--tasks and --systems must name at least one each")
        preset(self.preset)
        for name in ("demos", "rollouts"):
            if getattr(self, name) < 1:
                raise PolicyError(f"--{name} must be >= 1, got {getattr(self, name)}")
        if self.max_attempts is not None and self.max_attempts < self.demos:
            raise PolicyError(f"--max-attempts {self.max_attempts} is below --demos {self.demos}")

    @property
    def attempts(self) -> int:
        return self.max_attempts if self.max_attempts is not None else 3 * self.demos

    def ordered(self) -> tuple[list[str], list[str]]:
        """Tasks and systems in the paper's order."""
        from typetele.experiment.report import SYSTEM_ORDER
        from typetele.sim.tasks import TASKS

        return ([t for t in TASKS if t in self.tasks], [s for s in SYSTEM_ORDER if s in self.systems])

    def rollout_seeds(self) -> list[int]:
        """Seeds of the rollouts: right after the last seed a demonstration may use."""
        first = self.seed + self.attempts
        return list(range(first, first + self.rollouts))


def _store_has(store: Path, task: str, system: str, demos: int) -> bool:
    """A store from an earlier run with exactly ``demos`` episodes of this task and system."""
    from typetele.record.reader import DatasetReader
    from typetele.record.store import is_store

    if not is_store(store):
        return False
    reader = DatasetReader(store)
    return (reader.metadata.get("task") == task and reader.metadata.get("system") == system
            and reader.num_episodes == demos)


@contextlib.contextmanager
def torch_threads_kept() -> Iterator[None]:
    """Put torch's thread count back as it was on leaving: the retrieval's sentence encoder sets one thread
    for itself when it loads, which would leave training and rollouts on one core."""
    import torch

    threads = torch.get_num_threads()
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def run_policy_bench(config: PolicyBenchConfig, *, log: Callable[[str], None] | None = None,
                     progress: Callable[[int, int, float], None] | None = None) -> dict[str, Any]:
    """Run the benchmark; ``{"results": rows, "details": [...], "rollout_seeds": [...], "wall_s": s}``.

    ``rows`` have exactly :data:`RESULT_KEYS`; a system without its demonstrations has ``successes``,
    ``train_s`` ``None`` and ``rollouts`` 0.
    """
    import shutil

    import torch

    from typetele.experiment.runner import retrieve_plans
    from typetele.policy.config import preset
    from typetele.policy.demos import DemoCollector, DemoSettings
    from typetele.policy.rollout import run_rollouts
    from typetele.policy.train import train_policy

    say = log or (lambda text: None)
    start = time.perf_counter()
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    tasks, systems = config.ordered()
    policy_config = preset(config.preset)
    if config.steps is not None:
        policy_config = policy_config.replace(steps=config.steps, epochs=None)
    seeds = config.rollout_seeds()
    collectors: list[DemoCollector] = []

    def collector() -> DemoCollector:  # the plans and rigs are loaded only when something must be recorded
        if not collectors:
            say(f"retrieving the plans of {len(tasks)} task(s) ...")
            collectors.append(DemoCollector(retrieve_plans(tasks), DemoSettings(width=config.width,
                                                                                height=config.height)))
        return collectors[0]

    rows: list[dict[str, Any]] = []
    details: list[dict[str, Any]] = []
    try:
        for task in tasks:
            for system in systems:
                folder = Path(config.out) / task / system
                store = folder / "demos.zarr"
                if _store_has(store, task, system, config.demos):
                    say(f"{task} {system}: reusing the {config.demos} demonstrations in {store}")
                    collected, demo_seeds = config.demos, None  # recorded by an earlier run
                else:
                    if store.exists():
                        shutil.rmtree(store)
                    folder.mkdir(parents=True, exist_ok=True)
                    say(f"{task} {system}: recording {config.demos} successful demonstrations ...")
                    with torch_threads_kept():
                        collection = collector().collect(task, system, config.demos, store, seed=config.seed,
                                                         max_attempts=config.attempts, log=say)
                    collected, demo_seeds = len(collection.demo_seeds), list(collection.demo_seeds)
                detail: dict[str, Any] = {"task": task, "system": system, "store": str(store), "demos": collected}
                if demo_seeds is not None:
                    detail["demo_seeds"] = demo_seeds  # episode k of the store was recorded on demo_seeds[k]
                if collected < config.demos:
                    say(f"{task} {system}: only {collected} of {config.demos} demonstrations in {config.attempts} "
                        "attempts: '-'")
                    rows.append({"task": task, "system": system, "successes": None, "rollouts": 0,
                                 "demos": collected, "train_s": None})
                    details.append(detail)
                    continue
                say(f"{task} {system}: training ({config.preset} preset) ...")
                trained = train_policy(store, folder / "policy", policy_config, log=say, progress=progress)
                say(f"{task} {system}: rolling out on seeds {seeds[0]}..{seeds[-1]} ...")
                report = run_rollouts(folder / "policy", task, seeds, limit_s=config.rollout_s,
                                      video_dir=folder / "videos" if config.videos else None, log=say,
                                      execution=config.execution)
                rows.append({"task": task, "system": system, "successes": report["successes"],
                             "rollouts": report["rollouts"], "demos": collected, "train_s": trained["train_s"]})
                detail.update({"train": trained, "inference_hz": report["inference_hz"],
                               "rollouts": report["results"]})
                details.append(detail)
    finally:
        for made in collectors:
            made.close()
    result = {"results": rows, "details": details, "rollout_seeds": seeds,
              "wall_s": round(time.perf_counter() - start, 1)}
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(result, indent=2) + "\n", "utf-8")
    (out / "table.md").write_text(markdown_table(rows, details) + "\n", "utf-8")
    if config.videos:
        from typetele.policy.sheet import write_bench_sheet

        sheet = write_bench_sheet(out / "results.json")
        if sheet is not None:
            say(f"rollout pictures: {sheet}")
    return result


def markdown_table(rows: Sequence[dict[str, Any]], details: Sequence[dict[str, Any]] = ()) -> str:
    """Successes per task and system beside the paper's Table 2."""
    from typetele.sim.tasks import TASKS

    hz = {(d["task"], d["system"]): d.get("inference_hz") for d in details}
    lines = ["| task | system | successes | paper (of 10) | demos | train s | inference Hz |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for row in rows:
        paper = PAPER_TABLE2.get(row["task"], {}).get(row["system"])
        got = "-" if row["successes"] is None else f"{row['successes']}/{row['rollouts']}"
        rate = hz.get((row["task"], row["system"]))
        train = "-" if row["train_s"] is None else f"{row['train_s']:.0f}"
        shown_rate = "-" if rate is None else f"{rate:.1f}"
        lines.append(f"| {TASKS[row['task']].title} | {row['system']} | {got} | {'-' if paper is None else paper} | "
                     f"{row['demos']} | {train} | {shown_rate} |")
    return "\n".join(lines)
