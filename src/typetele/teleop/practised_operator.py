"""The practised operator: a person who has used the system and watches the robot hand while grasping.

It follows the same task script as the :class:`ScriptedOperator` (the same wrist
waypoints, reaction delays, noise and voice) and differs in how it uses its hand, the
same way under both systems:

* it shapes its own hand the way the phase asks (open, a grip with the index left
  out, a pinch, ...) as human flexion, the way a person shapes their hand: it does
  not invert the type-guided mapper to hand the robot the solution's exact closure
  per robot finger;
* when a phase closes the hand where it stands (a grasp: the phase does not move that
  wrist), it watches the robot: a human finger whose robot
  finger(s) touch none of the task's objects once the closing motion is over keeps
  closing, at a person's pace, until contact is seen (or the finger is fully
  closed); a finger that touches stops there.

Under the retargeting baseline a human finger drives the robot finger of the same
name; under the type-guided system, the robot fingers the type's role gives it.
What it sees is the simulation's contacts (a person sees the robot's fingers on the
object). It does not yet move its wrist to correct a grasp or retry a lost one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.devices.hand_input import N_FINGERS
from typetele.library import TypeLibrary
from typetele.library.schema import FIXED
from typetele.robots.fingers import FINGERS, SIDES
from typetele.teleop.scripted_operator import ScriptedOperator

FloatArray = npt.NDArray[np.float64]
CLOSE_RATE = 0.5  # human flexion per second a finger keeps closing by while it sees no contact
_LEAP_FINGER_PREFIX = {"th": "thumb", "if": "index", "mf": "middle", "rf": "ring", "lf": "little"}


class RobotView:
    """What the operator sees of the simulated robot: which robot fingers touch the task's objects.

    An object is any body that can move and is not part of the robot (free objects and
    tools such as a trigger or a lid); the table and the stands do not count.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        names = [model.body(b).name for b in range(model.nbody)]
        robot = np.array([n.startswith(tuple(f"{s}/" for s in SIDES)) for n in names])
        self._object = (model.body_weldid != 0) & ~robot
        self._finger: dict[int, tuple[str, str]] = {}
        for b, name in enumerate(names):
            side, _, rest = name.partition("/hand_")
            prefix = rest.split("_")[0] if rest else ""
            if side in SIDES and prefix in _LEAP_FINGER_PREFIX:
                self._finger[b] = (side, _LEAP_FINGER_PREFIX[prefix])

    def touching(self) -> dict[str, set[str]]:
        """side -> the robot fingers of that hand touching an object now."""
        out: dict[str, set[str]] = {s: set() for s in SIDES}
        contacts = self.data.contact[: self.data.ncon]
        b1 = self.model.geom_bodyid[contacts.geom1]
        b2 = self.model.geom_bodyid[contacts.geom2]
        for a, b in zip(b1, b2, strict=True):
            for finger_body, other in ((a, b), (b, a)):
                if finger_body in self._finger and self._object[other]:
                    side, finger = self._finger[int(finger_body)]
                    out[side].add(finger)
        return out


@dataclass
class _Closing:
    """A phase that closes a hand: its closing motion, the time the operator watches, and what it drives.

    Times are s into the script: the closing motion runs from ``start`` to ``ramp_end``, the
    operator closes on until ``watch_end`` (the phase's end), and keeps what it added until
    ``until`` (the hand's next shape).
    """

    side: str
    start: float
    ramp_end: float
    watch_end: float
    until: float
    drives: dict[int, tuple[str, ...]]  # human finger index -> the robot fingers it drives


class PractisedOperator(ScriptedOperator):
    """A :class:`ScriptedOperator` that shapes its hand itself and closes until it sees contact.

    Args (beyond the scripted operator's):
        view: what it sees of the robot (see :class:`RobotView`).
    """

    def __init__(self, phases: Sequence[object], plan: object, library: TypeLibrary, start: Mapping[str, object], *,
                 view: RobotView, **options: object) -> None:
        super().__init__(phases, plan, library, start, **options)  # type: ignore[arg-type]
        self.view = view
        self._closings = self._find_closings(list(phases))
        self._extra = {s: np.zeros(N_FINGERS) for s in SIDES}
        self._last_t: dict[str, float] = {}

    def _drives(self, side: str, type_id: str) -> dict[int, tuple[str, ...]]:
        """Human finger -> the robot fingers it moves (by role under the type-guided system, by name otherwise)."""
        from typetele.robots.hands import load_hand

        robot_fingers = tuple(load_hand(f"leap_{side}").finger_joints)
        drives: dict[int, list[str]] = {k: [] for k in range(N_FINGERS)}
        if self.human_grasps is None:
            role = self.library.get(type_id).role_for(side)
            for robot in robot_fingers:
                human = role.human_finger(robot)
                if human != FIXED:
                    drives[FINGERS.index(human)].append(robot)
        else:
            for robot in robot_fingers:
                drives[FINGERS.index(robot)].append(robot)
        return {k: tuple(v) for k, v in drives.items() if v}

    def _find_closings(self, phases: list[object]) -> list[_Closing]:
        out: list[_Closing] = []
        closure = {s: 0.0 for s in SIDES}
        for phase, (_, start, end) in zip(phases, self.phase_times, strict=True):
            for side, goal in phase.hand.items():  # type: ignore[attr-defined]
                for previous in out:
                    if previous.side == side and previous.until == np.inf:
                        previous.until = start  # a new shape of this hand
                level = max([float(goal.closure), *map(float, (getattr(goal, "fingers", {}) or {}).values())])
                if level > closure[side] + 1e-6 and side not in phase.wrist:  # type: ignore[attr-defined]
                    out.append(_Closing(side, start, start + self.config.close_fraction * (end - start), end,
                                        np.inf, self._drives(side, goal.type_id)))
                closure[side] = level
        return out

    def flexion(self, side: str, t: float) -> FloatArray:
        """(5,) human flexion of ``side`` ``t`` s into the script: the phase's hand shape, closed on until contact."""
        return np.clip(self.closure_paths[side](t) + self._watch(side, t), 0.0, 1.0)

    def _watch(self, side: str, t: float) -> FloatArray:
        """The extra closure (5,) the operator adds after watching the robot until ``t``."""
        last = self._last_t.get(side)
        self._last_t[side] = t
        closing = next((c for c in self._closings if c.side == side and c.start <= t < c.until), None)
        if closing is None:
            self._extra[side][:] = 0.0  # a new shape: what it added for the last grasp is let go
            return self._extra[side]
        # watching time since the last look, within this grasp's watch window
        dt = min(t, closing.watch_end) - max(closing.ramp_end, last if last is not None and last <= t else t)
        if dt > 0:
            touching = self.view.touching()[side]
            for human, robots in closing.drives.items():
                if not touching.intersection(robots):
                    self._extra[side][human] += CLOSE_RATE * dt
        return self._extra[side]
