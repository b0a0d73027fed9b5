"""Plans: steps with a manipulation type (or none) per hand, checked against the library.

The JSON form (what ``typetele retrieve --json`` prints)::

    {"command": str, "backend": str,
     "steps": [{"description": str, "left": id or null, "right": id or null}]}
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from typetele.library import TypeLibrary
from typetele.retrieval.errors import RetrievalError

SIDES = ("left", "right")


@dataclass(frozen=True, kw_only=True)
class Step:
    """One step of a plan: what is done, and the type id each hand takes (``None``: idle)."""

    description: str
    left: str | None = None
    right: str | None = None

    def type_for(self, side: str) -> str | None:
        if side not in SIDES:
            raise RetrievalError(f"unknown side {side!r}; valid: left, right")
        return self.left if side == "left" else self.right

    def as_dict(self) -> dict[str, Any]:
        return {"description": self.description, "left": self.left, "right": self.right}


def make_step(description: str, left: str | None, right: str | None, library: TypeLibrary) -> Step:
    """A checked :class:`Step`: ids must be in ``library``; a bimanual type fills both hands.

    Raises:
        UnknownNameError: an id that is not in the library (with close matches).
        RetrievalError: a bimanual type on one hand and a different type on the other.
    """
    for type_id in (left, right):
        if type_id is not None:
            library.get(type_id)
    bimanual = [t for t in (left, right) if t is not None and library.get(t).bimanual]
    if bimanual:
        other = right if bimanual[0] == left else left
        if other is not None and other != bimanual[0]:
            raise RetrievalError(
                f"step {description!r}: bimanual type {bimanual[0]!r} takes both hands, "
                f"but the other hand was given {other!r}"
            )
        left = right = bimanual[0]
    return Step(description=description.strip() or "(no description)", left=left, right=right)


@dataclass(frozen=True, kw_only=True)
class Plan:
    """The answer of retrieval: an ordered list of steps for one command."""

    command: str
    backend: str
    steps: tuple[Step, ...]
    warnings: tuple[str, ...] = field(default=(), compare=False)

    @property
    def type_ids(self) -> tuple[str, ...]:
        """Distinct type ids used, in order of first use."""
        seen: dict[str, None] = {}
        for step in self.steps:
            for type_id in (step.left, step.right):
                if type_id is not None:
                    seen.setdefault(type_id)
        return tuple(seen)

    def uses(self) -> list[tuple[int, str, str]]:
        """Every ``(step index, side, type id)`` with a type."""
        return [
            (i, side, type_id)
            for i, step in enumerate(self.steps)
            for side in SIDES
            if (type_id := step.type_for(side)) is not None
        ]

    def roles(self, index: int, library: TypeLibrary) -> dict[str, str | None]:
        """The role each hand takes in step ``index`` (``"hand"`` for single-hand types)."""
        step = self.steps[index]
        out: dict[str, str | None] = {}
        for side in SIDES:
            type_id = step.type_for(side)
            out[side] = None if type_id is None else library.get(type_id).hand_roles[side]
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"command": self.command, "backend": self.backend, "steps": [s.as_dict() for s in self.steps]}


def build_plan(
    command: str,
    backend: str,
    steps: Iterable[tuple[str, str | None, str | None]],
    library: TypeLibrary,
    warnings: Sequence[str] = (),
) -> Plan:
    """A checked :class:`Plan` from ``(description, left id, right id)`` triples."""
    built = tuple(make_step(d, left, right, library) for d, left, right in steps)
    return Plan(command=command, backend=backend, steps=built, warnings=tuple(warnings))


def plan_from_dict(data: Any, library: TypeLibrary) -> Plan:
    """Parse and check the JSON form of a plan.

    Raises:
        RetrievalError: a missing or mistyped field, naming it.
        UnknownNameError: an unknown type id.
    """
    if not isinstance(data, Mapping):
        raise RetrievalError(f"a plan must be a JSON object, got {type(data).__name__}")
    for key in ("command", "backend"):
        if not isinstance(data.get(key), str):
            raise RetrievalError(f"plan field {key!r}: expected a string, got {data.get(key)!r}")
    steps = data.get("steps")
    if not isinstance(steps, list):
        raise RetrievalError(f"plan field 'steps': expected a list, got {steps!r}")
    triples: list[tuple[str, str | None, str | None]] = []
    for i, step in enumerate(steps):
        if not isinstance(step, Mapping) or not isinstance(step.get("description"), str):
            raise RetrievalError(f"plan field 'steps[{i}]': expected {{description, left, right}}, got {step!r}")
        sides = []
        for side in SIDES:
            value = step.get(side)
            if value is not None and not isinstance(value, str):
                raise RetrievalError(f"plan field 'steps[{i}].{side}': expected a type id or null, got {value!r}")
            sides.append(value)
        triples.append((step["description"], sides[0], sides[1]))
    return build_plan(data["command"], data["backend"], triples, library)
