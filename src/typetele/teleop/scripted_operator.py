"""A scripted human operator for the simulated tasks: a synthetic hand, a wrist, a voice.

Built from a task's scripted solution (its phases of wrist targets and type postures)
and the retrieved plan, it acts as a person would with a glove and VR controllers:

* the wrist moves with minimum-jerk motions towards each phase's palm target, the
  waypoints varied by a few millimetres, with a small tremor;
* the synthetic human hand closes and opens its fingers so that the interpolation
  mapper, calibrated on this very hand, reaches each phase's closure of the type
  (stretch -> contract), with small per-finger errors and tremor;
* every phase starts after a reaction delay, and the operator works a little slower
  than the script;
* it says "next step" when the task moves on to a new object, and "switch <side> to
  <type name>" (a correction of the retrieved plan) when the plan's type is not the
  one the solution uses; without ``corrections`` it runs the plan as retrieved;
* a hand the solution never closes rests out of the glove's tracking: its frames
  mark it missing, and its robot hand holds its start posture.

Driving a system without types (the retargeting baseline), the operator is given
``human_grasps``: for each type the solution names, the grasp a person would make
with their own hand on that object (per-finger flexion at a full grasp, and how far
the thumb opens in opposition). It then shapes its hand into that grasp, scaled by
each phase's closure, instead of aiming at the mapper's closure, and says no type
commands. The thumb takes its opposition as the hand takes the type's shape (also
while it approaches open), as a person opens the thumb round an object before closing.

All randomness is drawn from ``seed`` when the operator is built: a seed gives the
same run; different seeds give different, still bounded, runs. Its devices evaluate
the script at the clock's time since ``start()``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from typetele.control.rotations import quat_from_rotvec, quat_mul
from typetele.devices.hand_input import N_FINGERS, HandFrame, InputStatus
from typetele.devices.robot import Pose
from typetele.devices.synthetic_hand import ADULT_HAND, SyntheticHand, calibration_script
from typetele.devices.wrist_input import Buttons, WristFrame, WristStatus
from typetele.errors import TypeteleError
from typetele.library import TypeLibrary
from typetele.library.schema import FIXED
from typetele.mapping.calibration import Calibration, CalibrationSchedule, calibrate_frames
from typetele.mapping.interpolation import projection_ratios
from typetele.retrieval.plan import Plan
from typetele.robots.fingers import FINGERS, SIDES
from typetele.robots.hands import load_hand
from typetele.teleop.trajectory import ClosurePath, PosePath, Segment

FloatArray = npt.NDArray[np.float64]
Clock = Callable[[], float]
FULL_GRASP = 0.95  # closure from which the operator squeezes fully (errors only overshoot)


@dataclass(frozen=True, kw_only=True)
class OperatorConfig:
    """How human the operator is. Ranges are uniform ``(low, high)``; noises are clipped at 2.5 std.

    Attributes:
        reaction_s: delay before each phase starts, s.
        slowness: every phase lasts this factor times the script's duration.
        move_fraction: share of a phase the wrist spends moving (then it holds).
        close_fraction: share of a phase the fingers spend closing or opening.
        waypoint_noise_m: std of each wrist waypoint's position offset, m.
        waypoint_noise_rad: std of each wrist waypoint's orientation offset, rad.
        closure_noise: std of each finger's closure error at a grasp (closure 0..1); at a full
            grasp (>= 0.95) the error only overshoots, as a person squeezes rather than stops short.
        wrist_tremor_m: amplitude of the wrist's tremor per axis, m.
        finger_tremor_m: amplitude of the fingertips' tremor per axis, m.
        hand_scale: the operator's hand size relative to an average adult hand.
        tail_s: time the operator holds still after the last phase, s.
    """

    reaction_s: tuple[float, float] = (0.15, 0.45)
    slowness: tuple[float, float] = (1.0, 1.12)
    move_fraction: float = 0.75
    close_fraction: float = 0.6
    waypoint_noise_m: float = 0.001
    waypoint_noise_rad: float = 0.01
    closure_noise: float = 0.03
    wrist_tremor_m: float = 0.0005
    finger_tremor_m: float = 0.0004
    hand_scale: tuple[float, float] = (0.92, 1.08)
    tail_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("reaction_s", "slowness", "hand_scale"):
            low, high = getattr(self, name)
            if not 0 <= low <= high:
                raise TypeteleError(f"OperatorConfig.{name} must be a range 0 <= low <= high, got {(low, high)}")
        for name in ("move_fraction", "close_fraction"):
            if not 0 < getattr(self, name) <= 1:
                raise TypeteleError(f"OperatorConfig.{name} must be in (0, 1], got {getattr(self, name)}")


@dataclass(frozen=True)
class SaidCommand:
    """A command the operator says ``time`` s after its start."""

    time: float
    text: str


def _clipped_normal(rng: np.random.Generator, std: float, size: int | tuple[int, ...]) -> FloatArray:
    return np.clip(rng.normal(0.0, std, size), -2.5 * std, 2.5 * std) if std > 0 else np.zeros(size)


def _human_grasp_vector(type_id: str, grasp: Sequence[float]) -> FloatArray:
    """A human grasp checked: (5,) flexion clipped to [0, 1], then the thumb's abduction (rad) if given."""
    v = np.asarray(grasp, dtype=np.float64).ravel()
    if v.shape not in ((N_FINGERS,), (N_FINGERS + 1,)) or not np.all(np.isfinite(v)):
        raise TypeteleError(f"the human grasp for {type_id!r} must be {N_FINGERS} finite flexions, optionally "
                            f"followed by the thumb's abduction in rad; got {v.tolist()}")
    v[:N_FINGERS] = np.clip(v[:N_FINGERS], 0.0, 1.0)
    return v


class ScriptedOperator:
    """A human-like operator following ``phases`` (a task's solution) and ``plan``.

    Args:
        phases: the task's scripted solution (:meth:`typetele.sim.tasks.Task.solution`).
        plan: the retrieved plan the session runs.
        library: for type names and roles.
        start: side -> the palm pose ``world_T_palm`` the robot starts from.
        seed: draws every variation.
        config: how human.
        clock: the session clock, s.
        human_grasps: type id -> the human grasp a person uses on that type's object: (5,)
            flexion, optionally followed by the thumb's palmar abduction in rad (see the
            module docstring); ``None`` aims the interpolation mapper's closures.
        corrections: say "switch ..." where the plan's type is not the solution's.
    """

    def __init__(self, phases: Sequence[object], plan: Plan, library: TypeLibrary, start: Mapping[str, Pose], *,
                 seed: int = 0, config: OperatorConfig | None = None, clock: Clock | None = None,
                 human_grasps: Mapping[str, Sequence[float]] | None = None, corrections: bool = True) -> None:
        import time

        self.config = config or OperatorConfig()
        self.library, self.plan, self.seed = library, plan, seed
        self.corrections = corrections
        self.human_grasps = None if human_grasps is None else {
            k: _human_grasp_vector(k, v) for k, v in human_grasps.items()}
        self.clock = clock or time.monotonic
        rng = np.random.default_rng(seed)
        scale = rng.uniform(*self.config.hand_scale)
        self.hands = {s: SyntheticHand(side=s, geometry=ADULT_HAND.scaled(scale), tremor_m=self.config.finger_tremor_m,
                                       seed=seed * 2 + i) for i, s in enumerate(SIDES)}
        self.calibration = self._calibrate()
        self._inverse = {s: self._flexion_table(s) for s in SIDES}
        phases = list(phases)
        self.hands_used = tuple(s for s in SIDES if any(s in p.hand for p in phases))  # type: ignore[attr-defined]
        self._build(phases, start, rng)
        self._t0: float | None = None
        self._said = 0
        self.hand = OperatorHand(self)
        self.wrist = OperatorWrist(self)

    # ------------------------------------------------------------ building the script
    def _calibrate(self) -> Calibration:
        """The operator's calibration, recorded the usual way from its own (trembling) hands."""
        schedule = CalibrationSchedule(settle_s=0.3, window_s=0.3)
        script = calibration_script(schedule.settle_s, schedule.window_s)
        frames = []
        for i in range(int(schedule.total_s * 100) + 1):
            t = i / 100
            fl, fr = script(t)
            frames.append(HandFrame.from_hands(t, left=self.hands["left"].fingertips(fl, t),
                                               right=self.hands["right"].fingertips(fr, t)))
        return calibrate_frames(frames, operator=f"scripted-{self.seed}", schedule=schedule)

    def _flexion_table(self, side: str) -> tuple[FloatArray, FloatArray]:
        """(grid (101,), ratios (101, 5)): the mapper's ratio of each finger at each flexion."""
        hand = SyntheticHand(side=side, geometry=self.hands[side].geometry)  # no tremor
        grid = np.linspace(0.0, 1.0, 101)
        tips = np.stack([hand.fingertips(f) for f in grid])  # (101, 5, 3)
        cal = self.calibration.hands[side]
        ratios = projection_ratios(tips, cal.stretch[None], cal.contract[None])
        return grid, np.maximum.accumulate(ratios, axis=0)

    def flexion_for(self, side: str, closure: FloatArray) -> FloatArray:
        """(5,) human flexion whose mapped ratios are ``closure`` (5,)."""
        grid, ratios = self._inverse[side]
        return np.array([np.interp(closure[k], ratios[:, k], grid) for k in range(N_FINGERS)])

    def _human_closure(self, side: str, goal: object) -> FloatArray:
        """(5,) closure per human finger for a task's hand goal (its per-robot-finger overrides too)."""
        closure = np.full(N_FINGERS, float(goal.closure))  # type: ignore[attr-defined]
        fingers: Mapping[str, float] = getattr(goal, "fingers", {}) or {}
        if fingers:
            role = self.library.get(goal.type_id).role_for(side)  # type: ignore[attr-defined]
            for robot_finger in load_hand(f"leap_{side}").finger_joints:
                human = role.human_finger(robot_finger)
                if robot_finger in fingers and human != FIXED:
                    closure[FINGERS.index(human)] = fingers[robot_finger]
        return np.clip(closure, 0.0, 1.0)

    def _build(self, phases: list[object], start: Mapping[str, Pose], rng: np.random.Generator) -> None:
        cfg = self.config
        slowness = rng.uniform(*cfg.slowness)
        wrist: dict[str, list[Segment[Pose]]] = {s: [] for s in SIDES}
        close: dict[str, list[Segment[FloatArray]]] = {s: [] for s in SIDES}
        thumb: dict[str, list[Segment[FloatArray]]] = {s: [] for s in SIDES}
        said: list[SaidCommand] = []
        self.phase_times: list[tuple[str, float, float]] = []
        self.reactions: list[float] = []
        self.waypoint_offsets: list[FloatArray] = []
        intended: dict[str, str | None] = {s: None for s in SIDES}
        believed = {s: self.plan.steps[0].type_for(s) for s in SIDES}
        step, first_event = 0, True
        t = 0.0
        for phase in phases:
            reaction = float(rng.uniform(*cfg.reaction_s))
            self.reactions.append(reaction)
            t += reaction
            duration = float(phase.duration) * slowness  # type: ignore[attr-defined]
            self.phase_times.append((phase.name, t, t + duration))  # type: ignore[attr-defined]
            # voice: a new object (a type change in the solution) is a new plan step
            wanted = {s: g.type_id for s, g in phase.hand.items()}  # type: ignore[attr-defined]
            if self.human_grasps is None and any(intended[s] != type_id for s, type_id in wanted.items()):
                intended.update(wanted)
                if not first_event and step + 1 < len(self.plan.steps):
                    step += 1
                    said.append(SaidCommand(t, "next step"))
                    believed.update({s: x for s in SIDES if (x := self.plan.steps[step].type_for(s)) is not None})
                first_event = False
                for side, type_id in wanted.items():
                    if believed[side] != type_id and self.corrections:
                        kind = self.library.get(type_id)
                        said.append(SaidCommand(t, f"switch {side} to {kind.name.lower()}"))
                        for s in (SIDES if kind.bimanual else (side,)):
                            believed[s] = type_id
            for side, target in phase.wrist.items():  # type: ignore[attr-defined]
                offset = _clipped_normal(rng, cfg.waypoint_noise_m, 3)
                turn = _clipped_normal(rng, cfg.waypoint_noise_rad, 3)
                self.waypoint_offsets.append(np.concatenate([offset, turn]))
                goal = Pose(target.pos + offset, quat_mul(quat_from_rotvec(turn), target.quat))
                wrist[side].append(Segment(t, cfg.move_fraction * duration, goal))
            for side, goal in phase.hand.items():  # type: ignore[attr-defined]
                closure = self._human_closure(side, goal)
                if float(goal.closure) > 0:  # an open hand is open; a full grasp is squeezed, never short
                    noise = _clipped_normal(rng, cfg.closure_noise, N_FINGERS)
                    closure = np.clip(closure + np.where(closure >= FULL_GRASP, np.abs(noise), noise), 0.0, 1.0)
                if self.human_grasps is not None:
                    grasp = self._human_grasp(goal.type_id)  # type: ignore[attr-defined]
                    closure = closure * grasp[:N_FINGERS]
                    abduction = grasp[N_FINGERS:N_FINGERS + 1] if len(grasp) > N_FINGERS else np.zeros(1)
                    thumb[side].append(Segment(t, cfg.close_fraction * duration, abduction))
                close[side].append(Segment(t, cfg.close_fraction * duration, closure))
            t += duration
        self.duration_s = t + cfg.tail_s
        self.commands = said
        self.wrist_paths = {s: PosePath(start[s], wrist[s]) for s in SIDES}
        self.closure_paths = {s: ClosurePath(np.zeros(N_FINGERS), close[s]) for s in SIDES}
        self.abduction_paths = {s: ClosurePath(np.zeros(1), thumb[s]) for s in SIDES}
        self._tremor_freq = rng.uniform(8.0, 12.0, (2, 3))
        self._tremor_phase = rng.uniform(0.0, 2 * np.pi, (2, 3))

    def _human_grasp(self, type_id: str) -> FloatArray:
        assert self.human_grasps is not None
        try:
            return self.human_grasps[type_id]
        except KeyError:
            raise TypeteleError(f"the operator has no human grasp for type {type_id!r}; "
                                f"it knows {sorted(self.human_grasps)}") from None

    # ------------------------------------------------------------ evaluating it
    def start(self) -> None:
        """Begin the script now (the first of the hand and wrist devices to start does this)."""
        if self._t0 is None:
            self._t0 = self.clock()
            self._said = 0

    def stop(self) -> None:
        self._t0 = None

    @property
    def started(self) -> bool:
        return self._t0 is not None

    def elapsed(self) -> float | None:
        """s since ``start()``, or ``None`` before."""
        return None if self._t0 is None else self.clock() - self._t0

    def done(self) -> bool:
        """Whether the operator has finished the script (and its final hold)."""
        elapsed = self.elapsed()
        return elapsed is not None and elapsed >= self.duration_s

    def hand_frame(self, t: float, stamp: float | None = None) -> HandFrame:
        """Both synthetic hands ``t`` s into the script (timestamped ``stamp``, default ``t``)."""
        tips = {s: self.hands[s].fingertips(self.flexion(s, t), t, thumb_abduction=self.thumb_abduction(s, t))
                if s in self.hands_used else None for s in SIDES}
        return HandFrame.from_hands(t if stamp is None else stamp, left=tips["left"], right=tips["right"])

    def flexion(self, side: str, t: float) -> FloatArray:
        """(5,) the human flexion of ``side`` ``t`` s into the script."""
        path = self.closure_paths[side](t)
        return path if self.human_grasps is not None else self.flexion_for(side, path)

    def thumb_abduction(self, side: str, t: float) -> float:
        """rad the ``side`` thumb is opened in opposition ``t`` s into the script (0 under types)."""
        return float(self.abduction_paths[side](t)[0])

    def wrist_frame(self, t: float, stamp: float | None = None) -> WristFrame:
        """Both wrists ``world_T_palm`` ``t`` s into the script."""
        poses = {}
        for i, side in enumerate(SIDES):
            pose = self.wrist_paths[side](t)
            tremor = self.config.wrist_tremor_m * np.sin(2 * np.pi * self._tremor_freq[i] * t + self._tremor_phase[i])
            poses[side] = Pose(pose.pos + tremor, pose.quat)
        return WristFrame(left=poses["left"], right=poses["right"], buttons={s: Buttons(grip=1.0) for s in SIDES},
                          timestamp=t if stamp is None else stamp)

    def corrections_said(self) -> int:
        """How many corrections ("switch ...") the operator has said so far."""
        return sum(1 for c in self.commands[: self._said] if c.text.startswith("switch "))

    def poll_commands(self) -> list[str]:
        """What the operator has said since the last call (nothing before ``start()``)."""
        elapsed = self.elapsed()
        if elapsed is None:
            return []
        out = []
        while self._said < len(self.commands) and self.commands[self._said].time <= elapsed + 1e-9:
            out.append(self.commands[self._said].text)
            self._said += 1
        return out


_Frame = TypeVar("_Frame")


class _OperatorDevice:
    """What the operator's glove and controllers share: one operator, started and stopped together."""

    def __init__(self, operator: ScriptedOperator) -> None:
        self.operator = operator
        self._frames = 0

    def start(self) -> None:
        self.operator.start()

    def stop(self) -> None:
        self.operator.stop()

    def _sample(self, build: Callable[..., _Frame]) -> _Frame | None:
        """``build(elapsed, stamp=...)`` once the operator runs, else ``None``."""
        elapsed = self.operator.elapsed()
        if elapsed is None:
            return None
        self._frames += 1
        return build(elapsed, stamp=self.operator.clock())


class OperatorHand(_OperatorDevice):
    """The operator's glove: a :class:`~typetele.devices.hand_input.HandInput`."""

    def latest(self) -> HandFrame | None:
        return self._sample(self.operator.hand_frame)

    def status(self) -> InputStatus:
        running = self.operator.started
        return InputStatus(frames=self._frames, dropped=0, age_s=0.0 if running else None, stale=not running)


class OperatorWrist(_OperatorDevice):
    """The operator's VR controllers: a :class:`~typetele.devices.wrist_input.WristInput` (world frame)."""

    def latest(self) -> WristFrame | None:
        return self._sample(self.operator.wrist_frame)

    def status(self) -> WristStatus:
        running = self.operator.started
        return WristStatus(frames=self._frames, age_s=0.0 if running else None, stale=not running)
