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

* when it reaches for an object the other hand holds (a handover), it aims at the
  object as that hand holds it: the script's wrist poses expect the object as it stood,
  carried by the other hand's scripted motion since that hand closed on it; the
  operator looks once, when that hand takes its open shape for the grasp, at where the
  object is and how it is turned, and moves the rest of that hand's script (the reach,
  the grasp and what follows, until its next reach) by the difference;
* when a grasp is followed by a lift, it checks at the lift's end that the hand holds
  an object off its rest; if not, it retries: it backs off to where it started its
  approach, with the hand shaped as it was there, and approaches again, aiming its
  wrist by how far the object it went for has moved (at most :data:`MAX_AIM_M`), up to
  :data:`MAX_RETRIES` times per grasp. The rest of its script then follows late, so a
  retry costs the time it takes; the operator's time budget allows one full retry of
  its longest grasp (the episode's own limit still applies).

Under the retargeting baseline a human finger drives the robot finger of the same
name; under the type-guided system, the robot fingers the type's role gives it.
What it sees is the simulation's state (a person sees the robot's fingers on the
object and the object rise or stay).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.devices.hand_input import N_FINGERS
from typetele.devices.robot import Pose
from typetele.devices.wrist_input import WristFrame
from typetele.library import TypeLibrary
from typetele.library.schema import FIXED
from typetele.robots.fingers import FINGERS, SIDES
from typetele.teleop.scripted_operator import ScriptedOperator

FloatArray = npt.NDArray[np.float64]
CLOSE_RATE = 0.5  # human flexion per second a finger keeps closing by while it sees no contact
MAX_RETRIES = 2  # retries of one grasp
LIFT_M = 0.03  # a wrist move this much up right after a grasp is a lift
HELD_M = 0.02  # an object this far above its rest while the hand touches it is held
MAX_AIM_M = 0.1  # the farthest a retry re-aims the wrist after the object
AIM_FADE_S = 1.0  # after the lift, the re-aimed wrist returns to the script's targets over this long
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
        self._hand = np.array([next((i for i, s in enumerate(SIDES) if n.startswith(f"{s}/hand_")), -1)
                               for n in names])
        self._rest = data.xpos.copy()  # where everything was when the operator first looked
        self._rest_quat = data.xquat.copy()
        first_joint = model.jnt_type[np.maximum(model.body_jntadr, 0)]
        self._free = (model.body_jntnum > 0) & (first_joint == mujoco.mjtJoint.mjJNT_FREE)  # bodies on a free joint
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

    def touched_objects(self, side: str) -> list[int]:
        """Bodies of the task's objects any link of ``side``'s hand touches now."""
        contacts = self.data.contact[: self.data.ncon]
        b1 = self.model.geom_bodyid[contacts.geom1]
        b2 = self.model.geom_bodyid[contacts.geom2]
        hand = SIDES.index(side)  # type: ignore[arg-type]
        touched = np.concatenate([b2[self._hand[b1] == hand], b1[self._hand[b2] == hand]])
        return sorted({int(b) for b in touched if self._object[b]})

    def holds(self, side: str) -> bool:
        """Whether ``side``'s hand holds an object it touches: one at least :data:`HELD_M` above its rest.

        A part of a free object (a spray bottle's trigger) is as high as that object; an object
        hinged to the world (a box's lid) cannot be lifted off its rest, it turns about its hinge,
        so touching it is holding it.
        """
        hinged = any(not self._free[self.model.body_rootid[b]] for b in self.touched_objects(side))
        return hinged or self.held_by(side) is not None

    def held_by(self, side: str) -> int | None:
        """The free object ``side``'s hand holds up now (its root body), else ``None``."""
        for body in self.touched_objects(side):
            root = int(self.model.body_rootid[body])
            if self._free[root] and self.data.xpos[root][2] - self._rest[root][2] > HELD_M:
                return root
        return None

    def nearest_free(self, point: FloatArray, instead: Mapping[int, FloatArray]) -> int | None:
        """The free object (root body) nearest ``point`` (3,) m, objects in ``instead`` taken at its position."""
        roots = [b for b in np.flatnonzero(self._free & self._object) if self.model.body_rootid[b] == b]
        if not roots:
            return None
        where = np.array([instead.get(int(b), self.data.xpos[b]) for b in roots])
        return int(roots[int(np.argmin(np.linalg.norm(where - point, axis=1)))])

    def rest_pose(self, body: int) -> Pose:
        """``world_T_body`` of ``body`` when the operator first looked."""
        return Pose(self._rest[body].copy(), self._rest_quat[body].copy())

    def pose(self, body: int) -> Pose:
        """``world_T_body`` of ``body`` now."""
        return Pose(self.data.xpos[body].copy(), self.data.xquat[body].copy())

    def target_shift(self, side: str) -> FloatArray:
        """(3,) m how far (horizontally) the object the hand went for has moved since the start, at most MAX_AIM_M.

        That object is one the hand touches, else the one nearest its palm.
        """
        candidates = self.touched_objects(side)
        if not candidates:
            palm = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"{side}/hand_palm")
            objects = np.flatnonzero(self._object)
            if palm < 0 or objects.size == 0:
                return np.zeros(3)
            gaps = np.linalg.norm(self.data.xpos[objects] - self.data.xpos[palm], axis=1)
            candidates = [int(objects[np.argmin(gaps)])]
        shift = self.data.xpos[candidates[0]] - self._rest[candidates[0]]
        shift[2] = 0.0
        size = float(np.linalg.norm(shift))
        return shift if size <= MAX_AIM_M else shift * (MAX_AIM_M / size)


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
    phase: int = 0  # index of the grasp's phase


@dataclass
class _Lift:
    """A grasp followed by a lift: where a retry goes back to and when the object must be up (script s)."""

    side: str
    approach_start: float
    check_at: float
    release: float
    attempts: int = 0
    checked: int = -1  # the attempt last checked


@dataclass
class _Take:
    """A grasp of ``side`` whose reach begins when the hand takes its open shape (``shaped_at``, script s).

    If the other hand holds an object then, ``correction`` is ``world_T_seen * world_T_expected^-1``
    for that object: how the operator moves this hand's script to reach it as it is.
    """

    side: str
    shaped_at: float
    grasp_at: float  # script s the hand closes
    looked: bool = False
    correction: Pose | None = None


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
        self._lifts = self._find_lifts(list(phases))
        self._takes = self._find_takes(list(phases))
        self._offset = 0.0  # s the script runs behind the clock (retries)
        self._aim: dict[str, tuple[FloatArray, float, float]] = {}  # side -> (shift (3,) m, from, to script s)
        self.retries: list[tuple[float, str]] = []  # (s since the start, side) of each retry
        self.script_s = self.duration_s
        longest = max((lift.check_at - lift.approach_start for lift in self._lifts), default=0.0)
        self.duration_s = self.script_s + longest

    def _find_lifts(self, phases: list[object]) -> list[_Lift]:
        """The grasps that a lift of the same hand follows, with the approach a retry goes back to."""
        lifts = []
        for grasp in self._closings:
            side = grasp.side
            before = [k for k in range(grasp.phase) if side in phases[k].wrist]  # type: ignore[attr-defined]
            after = [k for k in range(grasp.phase + 1, len(phases)) if side in phases[k].wrist]  # type: ignore[attr-defined]
            if not before or not after:
                continue
            rise = phases[after[0]].wrist[side].pos[2] - phases[before[-1]].wrist[side].pos[2]  # type: ignore[attr-defined]
            if rise > LIFT_M and self.phase_times[after[0]][2] <= grasp.until:
                lifts.append(_Lift(side, self.phase_times[before[-1]][1], self.phase_times[after[0]][2], grasp.until))
        return lifts

    def _find_takes(self, phases: list[object]) -> list[_Take]:
        """For each grasp, the start of the phase that last shaped that hand before it (its reach)."""
        takes = []
        for grasp in self._closings:
            shaped = [k for k in range(grasp.phase) if grasp.side in phases[k].hand]  # type: ignore[attr-defined]
            if shaped:
                takes.append(_Take(grasp.side, self.phase_times[shaped[-1]][1], grasp.start))
        return takes

    def _take_correction(self, side: str, t: float) -> Pose | None:
        """The correction of ``side``'s script at ``t`` (the latest reach begun), looking once per reach."""
        current = None
        for take in self._takes:
            if take.side != side or t < take.shaped_at:
                continue
            if not take.looked:
                take.looked = True
                take.correction = self._look_at_held(side, t, take.grasp_at)
            current = take
        return None if current is None else current.correction

    def _look_at_held(self, side: str, t: float, grasp_at: float) -> Pose | None:
        """``world_T_seen * world_T_expected^-1`` of the object the other hand holds now, if ``side``
        goes for it (of the free objects, it is the nearest to where the script closes ``side``'s hand
        at ``grasp_at``), else ``None``.

        The script expects the object as it stood at the start, carried since the other hand
        closed on it by that hand's scripted motion.
        """
        other = SIDES[1 - SIDES.index(side)]  # type: ignore[arg-type]
        body = self.view.held_by(other)
        closed = [c for c in self._closings if c.side == other and c.start <= t]
        if body is None or not closed:
            return None
        at_grasp = ScriptedOperator.wrist_frame(self, closed[-1].start).pose(other)
        now = ScriptedOperator.wrist_frame(self, t).pose(other)
        if at_grasp is None or now is None:
            return None
        expected = now.compose(at_grasp.inverse()).compose(self.view.rest_pose(body))
        palm = ScriptedOperator.wrist_frame(self, grasp_at).pose(side)
        if palm is None or self.view.nearest_free(palm.pos, {body: expected.pos}) != body:
            return None
        return self.view.pose(body).compose(expected.inverse())

    # ------------------------------------------------------------ the script's clock, with retries
    def elapsed(self) -> float | None:
        """s into the script (behind the clock by the retries so far), or ``None`` before ``start()``."""
        real = super().elapsed()
        if real is None:
            return None
        self._look(real)
        return real - self._offset

    def done(self) -> bool:
        elapsed = self.elapsed()
        return elapsed is not None and elapsed >= self.script_s

    def _look(self, real: float) -> None:
        """At each lift's end, check the hand holds something up; if not, go back and try again."""
        script = real - self._offset
        for lift in self._lifts:
            if script < lift.check_at or lift.checked == lift.attempts:
                continue
            lift.checked = lift.attempts
            if self.view.holds(lift.side) or lift.attempts >= MAX_RETRIES:
                continue
            lift.attempts += 1
            self._aim[lift.side] = (self.view.target_shift(lift.side), lift.approach_start, lift.check_at)
            self._offset += script - lift.approach_start
            self.retries.append((real, lift.side))
            return

    def wrist_frame(self, t: float, stamp: float | None = None) -> WristFrame:
        """Both wrists ``t`` s into the script: a reach aimed at an object as the other hand holds it, a retry's wrist
        aimed after the object it went for.

        The aim holds from the approach to the lift's end, then fades out over :data:`AIM_FADE_S`
        (the script's later targets, such as where to put the object, are where they were).
        """
        frame = super().wrist_frame(t, stamp)
        poses = {s: frame.pose(s) for s in SIDES}
        for side in SIDES:
            correction = self._take_correction(side, t)
            if correction is not None and poses[side] is not None:
                poses[side] = correction.compose(poses[side])
        for side, (shift, start, lifted) in self._aim.items():
            pose = poses[side]
            weight = 1.0 if start <= t < lifted else max(0.0, 1.0 - (t - lifted) / AIM_FADE_S) if t >= lifted else 0.0
            if pose is not None and weight > 0:
                poses[side] = Pose(pose.pos + weight * shift, pose.quat)
        return WristFrame(left=poses["left"], right=poses["right"], buttons=frame.buttons, timestamp=frame.timestamp)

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
        for index, (phase, (_, start, end)) in enumerate(zip(phases, self.phase_times, strict=True)):
            for side, goal in phase.hand.items():  # type: ignore[attr-defined]
                for previous in out:
                    if previous.side == side and previous.until == np.inf:
                        previous.until = start  # a new shape of this hand
                level = max([float(goal.closure), *map(float, (getattr(goal, "fingers", {}) or {}).values())])
                if level > closure[side] + 1e-6 and side not in phase.wrist:  # type: ignore[attr-defined]
                    out.append(_Closing(side, start, start + self.config.close_fraction * (end - start), end,
                                        np.inf, self._drives(side, goal.type_id), index))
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
