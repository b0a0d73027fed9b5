"""Where the operator is in the plan, and which type each hand's mapper uses.

A step's type for a hand is applied to that hand's mapper when the step starts; a
``switch`` command overrides it until the step changes. A hand with no type in a
step keeps the type it had (its mapper goes on mapping). Switching blends: the
:class:`~typetele.mapping.InterpolationMapper` cross-fades from the old type.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from typetele.errors import TypeteleError
from typetele.library import TypeLibrary
from typetele.mapping.base import HandMapper
from typetele.retrieval.plan import Plan, Step

SIDES = ("left", "right")


@dataclass(frozen=True)
class TypeChange:
    """A hand's mapper switched type: ``side`` from ``old`` to ``new`` (ids), because of ``reason``."""

    side: str
    old: str | None
    new: str
    reason: str


class PlanRunner:
    """Steps through a :class:`Plan` and keeps one mapper per hand on the right type.

    Args:
        plan: the retrieved plan (at least one step).
        mappers: side -> the mapper driving that hand.
        library: to check type ids and whether a type is bimanual.
    """

    def __init__(self, plan: Plan, mappers: Mapping[str, HandMapper], library: TypeLibrary) -> None:
        self.mappers = dict(mappers)
        self.library = library
        self.types: dict[str, str | None] = {side: None for side in self.mappers}
        self.changes: list[TypeChange] = []
        self.plan = plan
        self.index = 0
        self.set_plan(plan)

    # ------------------------------------------------------------ state
    @property
    def step(self) -> Step:
        """The current step."""
        return self.plan.steps[self.index]

    def type_for(self, side: str) -> str | None:
        """The type id ``side``'s mapper uses now (``None`` before it had one)."""
        return self.types.get(side)

    # ------------------------------------------------------------ commands
    def set_plan(self, plan: Plan, reason: str = "new plan") -> list[TypeChange]:
        """Start ``plan`` at its first step."""
        if not plan.steps:
            raise TypeteleError(f"plan for {plan.command!r} has no steps; nothing to teleoperate")
        self.plan, self.index = plan, 0
        return self._apply_step(reason)

    def next(self) -> list[TypeChange]:
        """Go to the next step (staying on the last one); returns the type changes."""
        if self.index + 1 >= len(self.plan.steps):
            return []
        self.index += 1
        return self._apply_step(f"step {self.index + 1}")

    def previous(self) -> list[TypeChange]:
        """Go back one step (staying on the first)."""
        if self.index == 0:
            return []
        self.index -= 1
        return self._apply_step(f"step {self.index + 1}")

    def switch(self, side: str, type_id: str, reason: str = "switch") -> list[TypeChange]:
        """Put ``side`` (``"left"``, ``"right"`` or ``"both"``) on ``type_id`` until the step changes.

        Raises:
            UnknownNameError: an unknown type id.
            TypeteleError: a side this session does not drive, or a bimanual type on one hand.
        """
        kind = self.library.get(type_id)
        sides = tuple(self.mappers) if side == "both" or kind.bimanual else (side,)
        for s in sides:
            if s not in self.mappers:
                raise TypeteleError(f"cannot switch the {s} hand: this session drives {list(self.mappers)}")
        return [c for s in sides if (c := self._set(s, type_id, reason)) is not None]

    # ------------------------------------------------------------ internals
    def _apply_step(self, reason: str) -> list[TypeChange]:
        step = self.step
        changes = []
        for side in self.mappers:
            type_id = step.type_for(side)
            if type_id is not None and (change := self._set(side, type_id, reason)) is not None:
                changes.append(change)
        return changes

    def _set(self, side: str, type_id: str, reason: str) -> TypeChange | None:
        old = self.types[side]
        if old == type_id:
            return None
        self.mappers[side].set_type(type_id)
        self.types[side] = type_id
        change = TypeChange(side, old, type_id, reason)
        self.changes.append(change)
        return change
