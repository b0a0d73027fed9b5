"""Run a task's scripted solution through the real control stack in simulation.

Every 10 ms of simulated time the arm controllers (the paper's profile, in each
arm's base frame) receive the phase's wrist targets, the hand controllers the
type posture at the ramped closure, and physics advances by the servo period.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from typetele.control.arm_controller import ArmControlConfig, ArmController
from typetele.control.hand_controller import HandController
from typetele.control.profile import min_jerk
from typetele.control.rotations import quat_slerp
from typetele.control.safety import EmergencyStop
from typetele.devices.robot import Pose
from typetele.library import TypeLibrary
from typetele.robots.fingers import SIDES, Side
from typetele.robots.hands import load_hand
from typetele.sim import constants as C
from typetele.sim.success import SuccessMonitor
from typetele.sim.tasks.base import HandGoal, Task
from typetele.sim.world import World

CONTROL_DT = C.TIMESTEP * C.ARM_SERVO_DECIMATION  # s, one controller tick per arm servo update


@dataclass(frozen=True)
class RunResult:
    """Outcome of a scripted run: success (achieved, see :class:`SuccessMonitor`), when (s, sim time), the phases."""

    task: str
    seed: int
    success: bool
    success_time: float | None
    sim_time: float
    phases: tuple[str, ...]


class PostureSource:
    """Joint vectors of type postures per hand, from the type library (cached)."""

    def __init__(self, library: TypeLibrary | None = None, *, hand: str = "leap") -> None:
        self.library = library or TypeLibrary.load()
        self.hand = hand  # hand family: side s uses the postures of <hand>_<s>
        self._cache: dict[tuple[str, Side], tuple[np.ndarray, np.ndarray]] = {}
        self._fingers: dict[Side, dict[str, tuple[int, ...]]] = {}

    def override(self, type_id: str, side: Side, stretch: np.ndarray, contract: np.ndarray) -> None:
        """Use these postures (rad, the hand's joint order) for ``type_id`` on ``side`` instead of the library's."""
        self._cache[(type_id, side)] = (np.asarray(stretch, dtype=float), np.asarray(contract, dtype=float))

    def posture(self, goal: HandGoal, side: Side) -> np.ndarray:
        """(n_joints,) rad: ``stretch + r * (contract - stretch)``, ``r`` the goal's closure of each finger."""
        key = (goal.type_id, side)
        if key not in self._cache:
            vectors = self.library.vectors(goal.type_id, f"{self.hand}_{side}")
            self._cache[key] = (vectors.stretch, vectors.contract)
        if side not in self._fingers:
            self._fingers[side] = dict(load_hand(f"{self.hand}_{side}").finger_joints)
        stretch, contract = self._cache[key]
        ratio = np.full(len(stretch), goal.ratio(""))
        for finger, idx in self._fingers[side].items():
            ratio[list(idx)] = goal.ratio(finger)
        return stretch + ratio * (contract - stretch)


class ScriptedRunner:
    """Builds a task's world once and runs its solution for any seed."""

    def __init__(self, task: Task, *, postures: PostureSource | None = None, hand: str = "leap") -> None:
        self.task = task
        task.hand_family = hand
        self.world = World.create(extras=task.build, tick=task.tick, hand=hand)
        self.postures = postures or PostureSource(hand=hand)
        self.estop = EmergencyStop()
        clock = lambda: self.world.time  # noqa: E731  (sim time drives the controllers)
        self.arms = {s: ArmController(self.world.arms[s], ArmControlConfig(), clock=clock, estop=self.estop)
                     for s in SIDES}
        self.hands = {s: HandController(self.world.hands[s], self.world.hands[s].limits, estop=self.estop)
                      for s in SIDES}

    def reset(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self.world.reset(settle=lambda m, d: self.task.reset(m, d, rng))
        for controller in self.arms.values():
            controller.reset()
        for hand in self.hands.values():  # a run must not start from the last run's sent posture
            hand.reset()
        self.hand_goal: dict[Side, HandGoal] = {}

    def _wrist_target(self, side: Side, world_T_palm: Pose) -> Pose:
        return self.world.arms[side].world_T_base.inverse().compose(world_T_palm)

    def run(self, seed: int = 0, *, callback=None) -> RunResult:
        """Reset with ``seed``, play every phase, and report whether (and when) the task's success was achieved."""
        self.reset(seed)
        world = self.world
        targets: dict[Side, Pose] = {s: world.arms[s].world_T_base.compose(world.arms[s].read_pose()) for s in SIDES}
        current = {s: HandGoal("power_sphere_grasp", 0.0) for s in SIDES}
        q_now = {s: world.hands[s].read_joints() for s in SIDES}
        monitor = SuccessMonitor(lambda: bool(self.task.success(world.model, world.data)))
        t0 = world.time
        names = []
        for phase in self.task.solution():
            names.append(phase.name)
            origins = dict(targets)
            targets.update(phase.wrist)
            start_q = {s: q_now[s] for s in SIDES}
            goal_q = {s: self.postures.posture(phase.hand[s], s) if s in phase.hand else q_now[s] for s in SIDES}
            current.update(phase.hand)
            ticks = max(1, round(phase.duration / CONTROL_DT))
            ramp = max(1, min(ticks, round(0.6 * ticks)))
            for i in range(ticks):
                alpha = min(1.0, (i + 1) / ramp)
                progress = min_jerk((i + 1) / (0.75 * ticks))
                for s in SIDES:
                    target = targets[s]
                    if phase.glide and s in phase.wrist and progress < 1.0:
                        target = Pose(origins[s].pos + progress * (target.pos - origins[s].pos),
                                      quat_slerp(origins[s].quat, target.quat, progress))
                    self.arms[s].set_target(self._wrist_target(s, target))
                    self.arms[s].tick(world.time)
                    q_now[s] = start_q[s] + alpha * (goal_q[s] - start_q[s])
                    self.hands[s].set_target(q_now[s])
                    self.hands[s].tick(CONTROL_DT)
                world.step(C.ARM_SERVO_DECIMATION)
                monitor.update(world.time - t0)
                if callback is not None:
                    callback(world)
        return RunResult(task=self.task.name, seed=seed, success=monitor.achieved,
                         success_time=None if monitor.achieved_at is None else t0 + monitor.achieved_at,
                         sim_time=world.time, phases=tuple(names))
