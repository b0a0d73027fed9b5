"""The operator models that stand in for the paper's people in simulation, by name.

Both systems of the experiment get the same operator model with the same seed:

* ``practised`` (:class:`~typetele.teleop.practised_operator.PractisedOperator`): shapes
  its own hand and closes on until it sees the robot's fingers touch;
* ``scripted`` (:class:`~typetele.teleop.scripted_operator.ScriptedOperator`): plays the
  task's script once, the type-guided hand closing to the mapper's exact closure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from typetele.errors import UnknownNameError

OPERATORS: dict[str, str] = {
    "practised": "shapes its hand itself and closes until it sees contact",
    "scripted": "plays the task's script once, to the mapper's exact closures",
}
DEFAULT_OPERATOR = "practised"


def make_operator(kind: str, sim: Any, plan: Any, library: Any, start: Mapping[str, Any], *, seed: int,
                  clock: Callable[[], float], config: Any = None, human_grasps: Mapping[str, Sequence[float]] | None,
                  corrections: bool = True) -> Any:
    """The operator ``kind`` (an :data:`OPERATORS` key) for the task of ``sim`` (a reset :class:`SimRig`)."""
    from typetele.teleop.practised_operator import PractisedOperator, RobotView
    from typetele.teleop.scripted_operator import ScriptedOperator

    if kind not in OPERATORS:
        raise UnknownNameError("operator", kind, OPERATORS)
    options: dict[str, Any] = {"seed": seed, "config": config, "clock": clock, "human_grasps": human_grasps,
                               "corrections": corrections}
    phases = sim.task.solution()
    if kind == "scripted":
        return ScriptedOperator(phases, plan, library, start, **options)
    return PractisedOperator(phases, plan, library, start, view=RobotView(sim.world.model, sim.world.data), **options)
