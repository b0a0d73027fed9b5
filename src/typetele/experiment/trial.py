"""One trial of the teleoperation experiment: a task, a system, a seed, run to success or the operator's end.

A process keeps one :class:`TrialContext` (the library, the baseline's mappers, a
simulated rig per task), so trials after the first pay only for the simulation.
Trials are deterministic: the same task, system and seed give the same result in
any process, which is how a failure's frame is rendered afterwards.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.experiment.observer import Diagnosis, TrialObserver

UInt8Image = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class TrialSpec:
    """What to run: ``task`` by name, ``system`` (``type_guided`` or ``retargeting``), ``seed``."""

    task: str
    system: str
    seed: int


@dataclass
class TrialResult:
    """How a trial went. Times are simulated seconds, except ``wall_s``.

    Attributes:
        duration_s: time the trial took: to the success, else to the operator's end.
        failure: why it failed (``None`` on success).
    """

    task: str
    system: str
    seed: int
    success: bool
    duration_s: float
    wall_s: float
    failure: Diagnosis | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class TrialContext:
    """What a process keeps between trials: plans (``task -> plan dict``), the library, rigs, the baseline."""

    def __init__(self, plans: dict[str, dict[str, Any]]) -> None:
        from typetele.library import TypeLibrary

        self.library = TypeLibrary.load()
        self._plan_dicts = plans
        self._plans: dict[str, Any] = {}
        self._rigs: dict[str, Any] = {}
        self._retargeting: dict[str, Any] | None = None

    def plan(self, task: str) -> Any:
        from typetele.retrieval.plan import plan_from_dict

        if task not in self._plans:
            self._plans[task] = plan_from_dict(self._plan_dicts[task], self.library)
        return self._plans[task]

    def rig(self, task: str) -> Any:
        from typetele.sim.tasks import make_task
        from typetele.teleop.rig import SimRig

        if task not in self._rigs:
            self._rigs[task] = SimRig(make_task(task), camera=False)
        return self._rigs[task]

    def retargeting(self) -> dict[str, Any]:
        """side -> the dex-retargeting mapper of that LEAP hand (built on first use: ~1.5 s)."""
        from typetele.mapping.retargeting import VectorRetargetingMapper

        if self._retargeting is None:
            self._retargeting = {s: VectorRetargetingMapper(hands={s: f"leap_{s}"}) for s in ("left", "right")}
        return self._retargeting

    def close(self) -> None:
        for rig in self._rigs.values():
            rig.close()
        self._rigs.clear()


def run_trial(context: TrialContext, spec: TrialSpec, *, snapshot_at: float | None = None,
              snapshot_side: str = "right") -> tuple[TrialResult, UInt8Image | None]:
    """Run one trial; with ``snapshot_at`` (s) also a close-up of ``snapshot_side`` at that time."""
    from typetele.experiment.human_grasps import human_grasps
    from typetele.experiment.snapshot import hand_closeup
    from typetele.teleop.episode import operator_session, run_episode

    wall = time.perf_counter()
    sim = context.rig(spec.task)
    sim.reset(spec.seed)
    retargeting = spec.system == "retargeting"
    session, operator = operator_session(
        sim, context.plan(spec.task), context.library, spec.seed, system=spec.system,
        retargeting=context.retargeting() if retargeting else None,
        human_grasps=human_grasps() if retargeting else None)
    observer = TrialObserver(sim.world.model, sim.world.data, operator.hands_used)
    observer.start()
    image: list[UInt8Image] = []

    def watch(t: float) -> None:
        observer.update(t)
        if snapshot_at is not None and not image and t >= snapshot_at - 1e-9:
            image.append(hand_closeup(sim, snapshot_side))

    outcome = run_episode(sim, session, operator, stop_on_success=True, on_check=watch)
    if snapshot_at is not None and not image:
        image.append(hand_closeup(sim, snapshot_side))
    duration = outcome.success_s if outcome.success_s is not None else outcome.duration_s
    result = TrialResult(task=spec.task, system=spec.system, seed=spec.seed, success=outcome.success,
                         duration_s=round(float(duration), 3), wall_s=round(time.perf_counter() - wall, 2),
                         failure=None if outcome.success else observer.diagnose(outcome.duration_s))
    return result, (image[0] if image else None)
