"""One trial of the teleoperation experiment: a task, a system, a seed, run to success or the operator's end.

A process keeps one :class:`TrialContext` (the library, the baseline's mappers, a
simulated rig per task), so trials after the first pay only for the simulation.
Trials are deterministic: the same task, system and seed give the same result in
any process, which is how a failure's frame is rendered afterwards.

A trial that raises, or whose input device dies, is an error: it is reported with its
message, not diagnosed as a failure of the physics.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.experiment.observer import Diagnosis, TrialObserver, View

UInt8Image = npt.NDArray[np.uint8]


class TrialError(Exception):
    """Something broke inside a trial (a dead device, an exception): not an outcome of the task."""


@dataclass(frozen=True)
class TrialSpec:
    """What to run: ``task`` by name, ``system`` (``type_guided`` or ``retargeting``), ``seed``.

    ``operator`` names the operator model (:data:`typetele.teleop.operators.OPERATORS`);
    ``corrections`` lets it correct the retrieved plan's types.
    """

    task: str
    system: str
    seed: int
    operator: str = "practised"
    corrections: bool = True


@dataclass
class TrialResult:
    """How a trial went. Times are simulated seconds, except ``wall_s``.

    Attributes:
        duration_s: time the trial took: to the success, else to the operator's end (or the error).
        failure: why it failed (``None`` on success and on an error).
        corrections: type corrections ("switch ...") the operator said.
        retries: grasps the operator tried again (the practised operator).
        error: what broke, ``"<exception type>: <message>"`` (``None`` when the trial ran).
    """

    task: str
    system: str
    seed: int
    success: bool
    duration_s: float
    wall_s: float
    failure: Diagnosis | None = None
    corrections: int = 0
    retries: int = 0
    error: str | None = None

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


def run_trial(context: TrialContext, spec: TrialSpec, *, views: Sequence[View] = (),
              view_side: str = "right") -> tuple[TrialResult, list[UInt8Image]]:
    """Run one trial; with ``views``, also a close-up at each (``view_side``'s palm where a view names no place).

    Never raises for what happens inside the trial: an exception, or a device that dies,
    comes back as ``TrialResult.error``.
    """
    wall = time.perf_counter()
    sim = context.rig(spec.task)
    state: dict[str, Any] = {"operator": None, "t0": sim.time}
    try:
        return _run(context, spec, sim, state, wall, list(views), view_side)
    except Exception as exc:
        operator, elapsed = state["operator"], float(sim.time - state["t0"])
        result = TrialResult(task=spec.task, system=spec.system, seed=spec.seed, success=False,
                             duration_s=round(elapsed, 3), wall_s=round(time.perf_counter() - wall, 2),
                             corrections=operator.corrections_said() if operator is not None else 0,
                             error=f"{type(exc).__name__}: {exc}")
        return result, []


def _run(context: TrialContext, spec: TrialSpec, sim: Any, state: dict[str, Any], wall: float,
         views: list[View], view_side: str) -> tuple[TrialResult, list[UInt8Image]]:
    from typetele.experiment.human_grasps import human_grasps
    from typetele.experiment.snapshot import view_image
    from typetele.teleop.episode import operator_session, run_episode

    sim.reset(spec.seed)
    state["t0"] = sim.time
    retargeting = spec.system == "retargeting"
    session, operator = operator_session(
        sim, context.plan(spec.task), context.library, spec.seed, system=spec.system,
        retargeting=context.retargeting() if retargeting else None,
        human_grasps=human_grasps() if retargeting else None, operator=spec.operator, corrections=spec.corrections)
    state["operator"] = operator
    observer = TrialObserver(sim.world.model, sim.world.data, operator.hands_used)
    observer.start()
    image: list[UInt8Image] = []

    def watch(t: float) -> None:
        dead = [h for h in session.health() if h.state == "dead"]
        if dead:
            raise TrialError(f"{dead[0].name} died at {t:.2f} s: {dead[0].error}")
        observer.update(t)
        while len(image) < len(views) and t >= views[len(image)].at_s - 1e-9:
            image.append(view_image(sim, view_side, views[len(image)]))

    outcome = run_episode(sim, session, operator, stop_on_success=True, on_check=watch)
    while len(image) < len(views):  # views at (or after) the end
        image.append(view_image(sim, view_side, views[len(image)]))
    duration = outcome.success_s if outcome.success_s is not None else outcome.duration_s
    result = TrialResult(task=spec.task, system=spec.system, seed=spec.seed, success=outcome.success,
                         duration_s=round(float(duration), 3), wall_s=round(time.perf_counter() - wall, 2),
                         failure=None if outcome.success else observer.diagnose(outcome.duration_s),
                         corrections=operator.corrections_said(), retries=len(getattr(operator, "retries", ())))
    return result, image
