"""The nine tasks of the paper's experiments, by name."""

from __future__ import annotations

from typetele.errors import UnknownNameError
from typetele.sim.tasks.base import HandGoal, Phase, Task
from typetele.sim.tasks.collect_store import CollectStore
from typetele.sim.tasks.handover import Handover
from typetele.sim.tasks.kettle import Kettle
from typetele.sim.tasks.large_box import LargeBox
from typetele.sim.tasks.pick_place import PickPlace
from typetele.sim.tasks.pour_pan import PourPan
from typetele.sim.tasks.scissors import Scissors
from typetele.sim.tasks.spray import Spray
from typetele.sim.tasks.two_objects import TwoObjects

TASKS: dict[str, type[Task]] = {
    t.name: t for t in (PickPlace, CollectStore, Handover, PourPan, Scissors, Spray, Kettle, LargeBox, TwoObjects)
}


def make_task(name: str) -> Task:
    """A fresh instance of the task called ``name``."""
    try:
        return TASKS[name]()
    except KeyError:
        raise UnknownNameError("task", name, TASKS) from None


__all__ = ["TASKS", "HandGoal", "Phase", "Task", "make_task"]
