"""The paper's interpolation mapping, vectorised over fingers and both hands.

Per human fingertip ``p`` with calibrated ``p_s`` (stretch) and ``p_c`` (contract)::

    r = clip(((p - p_s) . (p_c - p_s)) / |p_c - p_s|^2, 0, 1)

and every joint of a robot finger moves as

    theta = theta_s + r (theta_c - theta_s)

with ``r`` of the human finger that the current type's role assigns to that robot
finger; fixed fingers (and joints on no finger) stay at the stretch posture.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.devices.hand_input import N_FINGERS, HandFrame, side_index
from typetele.library.library import TypeLibrary
from typetele.library.schema import FIXED
from typetele.mapping.base import JointTargets, MappedHands
from typetele.mapping.blending import RatioSmoother, StepLimiter, TypeBlend
from typetele.mapping.calibration import Calibration
from typetele.mapping.errors import MappingError
from typetele.robots.fingers import FINGERS
from typetele.robots.hands import HandModel

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
FIXED_SLOT = 2 * N_FINGERS  # index of the constant-zero ratio in the flat ratio buffer
DEFAULT_HANDS: dict[str, str] = {"left": "leap_left", "right": "leap_right"}


def projection_ratios(tips: FloatArray, stretch: FloatArray, contract: FloatArray) -> FloatArray:
    """``clip(((p - p_s) . (p_c - p_s)) / |p_c - p_s|^2, 0, 1)`` over the leading axes.

    Args:
        tips, stretch, contract: (..., 3) m positions.

    Returns:
        (...) ratios in [0, 1] (NaN where ``tips`` is NaN).
    """
    axis = contract - stretch
    return np.clip(np.sum((tips - stretch) * axis, axis=-1) / np.sum(axis * axis, axis=-1), 0.0, 1.0)


@dataclass(frozen=True)
class TypePlan:
    """One type compiled for the mapped hands (concatenated joint vectors, sides in order).

    Attributes:
        type_id: the type.
        stretch: (n_total,) rad.
        delta: (n_total,) rad, contract minus stretch.
        source: (n_total,) index of each joint's ratio in the flat (11,) buffer
            (``side * 5 + human finger``, or ``FIXED_SLOT`` for a fixed joint).
    """

    type_id: str
    stretch: FloatArray
    delta: FloatArray
    source: IntArray

    def joints(self, ratio_buffer: FloatArray) -> FloatArray:
        """(n_total,) rad at the ratios in the flat (11,) buffer."""
        return self.stretch + ratio_buffer[self.source] * self.delta


def compile_type(library: TypeLibrary, type_id: str, hands: Mapping[str, HandModel]) -> TypePlan:
    """The :class:`TypePlan` of ``type_id`` for ``hands`` (side -> model, in output order).

    Raises:
        UnknownNameError: unknown type id (with close matches) or no posture for a hand.
    """
    kind = library.get(type_id)
    stretch, delta, source = [], [], []
    for side, hand in hands.items():
        role = kind.role_for(side)
        vectors = library.vectors(type_id, hand.name, role=role.name)
        src = np.full(hand.n_joints, FIXED_SLOT, dtype=np.intp)
        row = side_index(side) * N_FINGERS
        for robot_finger, joints in hand.finger_joints.items():
            human = role.human_finger(robot_finger)
            if human != FIXED:
                src[list(joints)] = row + FINGERS.index(human)  # type: ignore[arg-type]
        stretch.append(vectors.stretch)
        delta.append(vectors.contract - vectors.stretch)
        source.append(src)
    return TypePlan(type_id, np.concatenate(stretch), np.concatenate(delta), np.concatenate(source))


class InterpolationMapper(MappedHands):
    """The type-guided mapper: calibration + current type -> joint targets of both hands.

    Args:
        library: where types come from.
        calibration: the operator's calibration; must cover every mapped side.
        hands: side -> hand model name, in output order (default both LEAP hands).
        type_id: the initial type (``set_type`` may set it later).
        blend_s: duration of the cross-fade after a type switch, s.
        max_step_rad: the most a joint target moves per tick while a switch settles
            (``None``: no limit).
        limit_always: apply ``max_step_rad`` on every tick, not only after switches.
        smoothing: per-finger exponential smoothing of the ratios, alpha in (0, 1]
            (scalar or (5,) by human finger; ``None``: off).
        clock: seconds, for the blend (injectable for tests).
    """

    name = "typetele"

    def __init__(
        self,
        library: TypeLibrary,
        calibration: Calibration,
        *,
        hands: Mapping[str, str] | None = None,
        type_id: str | None = None,
        blend_s: float = 0.5,
        max_step_rad: float | None = 0.05,
        limit_always: bool = False,
        smoothing: float | FloatArray | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        hands = dict(hands or DEFAULT_HANDS)
        for side in hands:
            if side not in calibration.hands:
                raise MappingError(
                    f"calibration of {calibration.operator!r} has no {side} hand (it has {list(calibration.sides)}); "
                    f"calibrate the {side} hand too, or map only {list(calibration.sides)}"
                )
        self.library = library
        self.calibration = calibration
        super().__init__(hands)
        self._clock = clock
        stretch, contract = calibration.stacked()
        self._p_s = stretch
        axis = contract - stretch
        self._axis = np.nan_to_num(axis)
        with np.errstate(divide="ignore", invalid="ignore"):
            self._inv = np.nan_to_num(1.0 / np.sum(axis * axis, axis=-1))  # (2, 5); 0 for a missing hand
        self._p_s = np.nan_to_num(stretch)
        self._buffer = np.zeros(2 * N_FINGERS + 1)
        self._ratios = np.zeros((2, N_FINGERS))
        self._blend = TypeBlend(blend_s)
        self._limiter = StepLimiter(max_step_rad) if max_step_rad is not None else None
        self._limit_always = limit_always and self._limiter is not None
        self._limiting = False
        self._smoother = RatioSmoother(smoothing) if smoothing is not None else None
        self._plan: TypePlan | None = None
        self._old: TypePlan | None = None
        self._last_q: FloatArray | None = None
        if type_id is not None:
            self.set_type(type_id)

    # ------------------------------------------------------------------ HandMapper
    @property
    def type_id(self) -> str | None:
        return self._plan.type_id if self._plan else None

    def set_type(self, type_id: str) -> None:
        """Switch to ``type_id``; after the first type, targets blend from the old one."""
        plan = compile_type(self.library, type_id, self._models)
        if self._plan is not None and self._last_q is not None:
            self._old = self._plan
            self._blend.begin(self._clock())
            if self._limiter is not None:
                self._limiter.previous = self._last_q
                self._limiting = True
        self._plan = plan

    def reset(self) -> None:
        self._blend.cancel()
        self._old = None
        self._last_q = None
        self._limiting = False
        self._ratios[:] = 0.0
        if self._limiter is not None:
            self._limiter.reset()
        if self._smoother is not None:
            self._smoother.reset()

    def ratios(self, tips: FloatArray) -> FloatArray:
        """(2, 5) projection ratios of (2, 5, 3) wrist-frame tips; NaN where a tip is NaN."""
        r = np.einsum("hfk,hfk->hf", tips - self._p_s, self._axis) * self._inv
        return np.clip(r, 0.0, 1.0, out=r)

    def map(self, frame: HandFrame) -> JointTargets:
        """Joint targets for ``frame``; a missing hand or fingertip holds its last ratio."""
        plan = self._plan
        if plan is None:
            raise MappingError("no manipulation type set; call set_type(type_id) first")
        r = self.ratios(frame.tips)
        missing = np.isnan(r)
        if missing.any():
            r[missing] = self._ratios[missing]
        if self._smoother is not None:
            r = self._smoother(r)
        self._ratios = r
        buffer = self._buffer
        buffer[:FIXED_SLOT] = r.ravel()
        q = plan.joints(buffer)
        if self._old is not None:
            w = self._blend.weight(self._clock())
            if w < 1.0:
                q_old = self._old.joints(buffer)
                q = q_old + w * (q - q_old)
            else:
                self._old = None
        if self._limiting or self._limit_always:
            assert self._limiter is not None
            target = q
            q = self._limiter(target)
            if self._limiting and self._old is None and self._limiter.settled(target):
                self._limiting = False
        elif self._limiter is not None:
            self._limiter.previous = q
        self._last_q = q
        return JointTargets(q, self._slices, r.copy(), frame.timestamp)
