"""The one interface every hand mapper offers, and what it returns.

The type-guided :class:`~typetele.mapping.interpolation.InterpolationMapper` and the
:class:`~typetele.mapping.retargeting.VectorRetargetingMapper` baseline both satisfy
:class:`HandMapper`, so sessions, benchmarks and the CLI never ask which one runs.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from typetele.devices.hand_input import HandFrame
from typetele.mapping.errors import MappingError
from typetele.robots.fingers import SIDES, Side

if TYPE_CHECKING:
    from typetele.robots.hands import HandModel

FloatArray = npt.NDArray[np.float64]


class JointTargets:
    """Joint targets of the mapped hands for one frame.

    Attributes:
        q: (n_total,) rad, the hands' joint vectors concatenated in ``sides`` order,
            each in its model's joint order.
        sides: the sides in ``q``.
        ratios: (2, 5) projection ratios ``[left, right]`` x human fingers, where the
            mapper has them (NaN otherwise).
        timestamp: s, the frame's timestamp.
    """

    __slots__ = ("_slices", "q", "ratios", "sides", "timestamp")

    def __init__(self, q: FloatArray, slices: dict[str, slice], ratios: FloatArray | None, timestamp: float) -> None:
        self.q = q
        self._slices = slices
        self.sides = tuple(slices)
        self.ratios = ratios
        self.timestamp = timestamp

    def hand(self, side: Side) -> FloatArray:
        """(n_joints,) rad of ``side`` in its model's joint order."""
        try:
            return self.q[self._slices[side]]
        except KeyError:
            raise MappingError(f"no targets for the {side} hand; this mapper drives {list(self.sides)}") from None

    def as_dict(self) -> dict[str, FloatArray]:
        return {side: self.q[s] for side, s in self._slices.items()}


@runtime_checkable
class HandMapper(Protocol):
    """Maps wrist-frame human fingertips to robot joint targets."""

    name: str

    @property
    def sides(self) -> tuple[Side, ...]:
        """The hands this mapper drives."""
        ...

    def joint_names(self, side: Side) -> tuple[str, ...]:
        """The joint order of ``side``'s targets."""
        ...

    def set_type(self, type_id: str) -> None:
        """Switch the manipulation type (a no-op for mappers that do not use types)."""
        ...

    def map(self, frame: HandFrame) -> JointTargets:
        """Joint targets for one frame of both hands."""
        ...

    def reset(self) -> None:
        """Forget filter and blend state."""
        ...


class MappedHands:
    """The robot hands a mapper drives: models per side and their slices in the joint vector.

    Args:
        hands: side -> hand model name, in output order.
    """

    def __init__(self, hands: Mapping[str, str]) -> None:
        from typetele.devices.hand_input import side_index
        from typetele.robots.hands import load_hand

        for side in hands:
            side_index(side)
        self._models: dict[str, HandModel] = {s: load_hand(hands[s]) for s in SIDES if s in hands}
        offsets = np.cumsum([0] + [m.n_joints for m in self._models.values()])
        self._slices = {
            s: slice(int(a), int(b)) for s, a, b in zip(self._models, offsets[:-1], offsets[1:], strict=True)
        }

    @property
    def sides(self) -> tuple[Side, ...]:
        return tuple(self._models)  # type: ignore[arg-type]

    def joint_names(self, side: Side) -> tuple[str, ...]:
        if side not in self._models:
            raise MappingError(f"this mapper drives {list(self._models)}, not the {side} hand")
        return self._models[side].joint_names
