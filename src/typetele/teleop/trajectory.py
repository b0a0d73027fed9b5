"""Smooth human-like motions: minimum-jerk segments of poses and of per-finger closures."""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np
import numpy.typing as npt

from typetele.control.profile import min_jerk
from typetele.control.rotations import quat_slerp
from typetele.devices.robot import Pose

FloatArray = npt.NDArray[np.float64]
V = TypeVar("V")


@dataclass(frozen=True)
class Segment(Generic[V]):
    """A move that starts at ``start`` s and lasts ``duration`` s, towards ``goal``."""

    start: float
    duration: float
    goal: V


class _Path(Generic[V]):
    """Piecewise minimum-jerk moves; a segment starts from wherever the path is at its start time."""

    def __init__(self, initial: V, segments: list[Segment[V]]) -> None:
        self.initial = initial
        self.segments = sorted(segments, key=lambda s: s.start)
        self._starts = [s.start for s in self.segments]
        self._origins: list[V] = []
        for k, seg in enumerate(self.segments):
            self._origins.append(initial if k == 0 else self._at(k - 1, seg.start))

    def _blend(self, origin: V, goal: V, s: float) -> V:
        raise NotImplementedError

    def __call__(self, t: float) -> V:
        """The value at ``t`` s."""
        i = bisect.bisect_right(self._starts, t) - 1
        return self.initial if i < 0 else self._at(i, t)

    def _at(self, i: int, t: float) -> V:
        seg = self.segments[i]
        s = min_jerk((t - seg.start) / seg.duration) if seg.duration > 0 else 1.0
        return self._blend(self._origins[i], seg.goal, s)


class PosePath(_Path[Pose]):
    """Poses: positions along straight lines, orientations by slerp, both minimum-jerk in time."""

    def _blend(self, origin: Pose, goal: Pose, s: float) -> Pose:
        if s >= 1.0:
            return goal
        return Pose(origin.pos + s * (goal.pos - origin.pos), quat_slerp(origin.quat, goal.quat, s))


class ClosurePath(_Path[FloatArray]):
    """(5,) per-finger closures in [0, 1]."""

    def _blend(self, origin: FloatArray, goal: FloatArray, s: float) -> FloatArray:
        return origin + s * (goal - origin)
