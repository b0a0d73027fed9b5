"""One scripted-operator episode on a simulated task, for either teleoperation system.

:func:`operator_session` builds the scripted operator and the session that carries its
input to the robot, through type-guided mapping (``type_guided``) or through the
``dex-retargeting`` baseline (``retargeting``, the operator then takes human grasps);
:func:`run_episode` runs it on simulated time while a :class:`SuccessMonitor`
watches the task's success check. The demo and the teleoperation experiment both go
through here, so they measure the same thing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from typetele.errors import TypeteleError
from typetele.library import TypeLibrary
from typetele.mapping.base import HandMapper
from typetele.retrieval.plan import Plan
from typetele.robots.fingers import SIDES
from typetele.sim.success import SuccessMonitor
from typetele.teleop.rig import SimRig
from typetele.teleop.scripted_operator import OperatorConfig, ScriptedOperator
from typetele.teleop.session import Session, SessionConfig, type_mappers

SYSTEMS = ("type_guided", "retargeting")


@dataclass(frozen=True)
class EpisodeOutcome:
    """How an episode went (times in simulated seconds, except ``wall_s``).

    Attributes:
        success: the task's success was achieved (see :class:`SuccessMonitor`).
        success_s: when it was first achieved, s after the start (``None`` if never).
        duration_s: how long the episode ran, s.
        final_success: the success check at the end.
        wall_s: wall-clock seconds the episode took.
    """

    success: bool
    success_s: float | None
    duration_s: float
    final_success: bool
    wall_s: float


def operator_session(sim: SimRig, plan: Plan, library: TypeLibrary, seed: int, *, system: str = "type_guided",
                     retargeting: Mapping[str, HandMapper] | None = None,
                     human_grasps: Mapping[str, Any] | None = None, config: OperatorConfig | None = None,
                     recorder: Any = None, record_fps: float = 15.0, operator: str = "scripted",
                     corrections: bool = True) -> tuple[Session, ScriptedOperator]:
    """An operator (seeded ``seed``) and a simulated-time session for ``system``.

    Args:
        sim: the simulated rig, already :meth:`~SimRig.reset` for this episode.
        plan: the task's retrieved plan.
        library: the type library.
        seed: the operator's seed.
        system: ``type_guided`` or ``retargeting``.
        retargeting: side -> the baseline's mapper (built once, it is reset here); needed for ``retargeting``.
        human_grasps: type id -> human flexion (5,) the baseline's operator uses; needed for ``retargeting``.
        config: how human the operator is.
        recorder: passed to :class:`Session`.
        record_fps: recording rate, frames per simulated second.
        operator: which operator model (:data:`typetele.teleop.operators.OPERATORS`).
        corrections: the operator corrects the plan's types where they are not the task's.
    """
    from typetele.teleop.operators import make_operator

    if system not in SYSTEMS:
        raise TypeteleError(f"unknown teleoperation system {system!r}; choose one of {', '.join(SYSTEMS)}")
    task = sim.task
    if task is None:
        raise TypeteleError("an operator episode needs a SimRig built on a task")
    clock = lambda: sim.time  # noqa: E731
    start = {s: sim.rig.world_T_palm(s) for s in SIDES}
    baseline = system == "retargeting"
    if baseline and (retargeting is None or human_grasps is None):
        raise TypeteleError("the retargeting system needs its mappers and the operator's human grasps")
    person = make_operator(operator, sim, plan, library, start, seed=seed, config=config, clock=clock,
                           human_grasps=human_grasps if baseline else None, corrections=corrections)
    if baseline:
        assert retargeting is not None
        for mapper in retargeting.values():
            mapper.reset()
        mappers: Mapping[str, HandMapper] = retargeting
    else:
        mappers = type_mappers(library, person.calibration, clock=clock, hand=getattr(sim, "hand", "leap"))
    session = Session(SessionConfig.simulated(record_fps=record_fps), rig=sim.rig, hand_input=person.hand,
                      wrist_input=person.wrist, mappers=mappers, plan=plan, library=library,
                      command_sources=[person], recorder=recorder)
    return session, person


def run_episode(sim: SimRig, session: Session, operator: ScriptedOperator, *, limit_s: float | None = None,
                stop_on_success: bool = False, hold_s: float = 0.2, check_every: int = 5,
                before_stop: Callable[[Session], None] | None = None,
                progress: Callable[[float, float], None] | None = None,
                on_check: Callable[[float], None] | None = None) -> EpisodeOutcome:
    """Run ``session`` until the operator is done, ``limit_s`` has passed, or (``stop_on_success``) success.

    Args:
        limit_s: longest episode, simulated s (default: the operator's script, at most 1.5 x the task's limit).
        stop_on_success: end as soon as the success is achieved (a person stops there).
        hold_s: how long the success check must hold, s.
        check_every: check success every this many session ticks.
        before_stop: called with the session before it stops (e.g. to end a recording).
        progress: ``progress(done_s, limit_s)`` after every check.
        on_check: ``on_check(t)`` after every check (``t`` s into the episode), e.g. to watch the scene.
    """
    task = sim.task
    limit = limit_s or min(operator.duration_s, 1.5 * task.time_limit)  # type: ignore[union-attr]
    monitor = SuccessMonitor(sim.success, hold_s=hold_s)
    wall, t0 = time.perf_counter(), sim.time
    session.start()
    try:
        while sim.time - t0 < limit - 1e-9 and not operator.done():
            session.run(max_ticks=check_every)
            elapsed = sim.time - t0
            monitor.update(elapsed)
            if on_check is not None:
                on_check(elapsed)
            if progress is not None:
                progress(min(elapsed, limit), limit)
            if stop_on_success and monitor.achieved:
                break
        final = sim.success()
        if before_stop is not None:
            before_stop(session)
    finally:
        session.stop()
    return EpisodeOutcome(success=monitor.achieved, success_s=monitor.achieved_at, duration_s=sim.time - t0,
                          final_success=final, wall_s=time.perf_counter() - wall)
