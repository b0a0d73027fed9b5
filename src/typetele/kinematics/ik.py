"""Warm-started fingertip inverse kinematics on the MuJoCo model, solved with mink."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mink
import numpy as np
import numpy.typing as npt

from typetele.errors import KinematicsError, UnknownNameError
from typetele.robots.fingers import Finger
from typetele.robots.hands import HandModel

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class IKResult:
    """Outcome of an IK solve.

    Attributes:
        q: (n_joints,) rad, within the joint limits.
        converged: whether every target was reached within the tolerance.
        residual: largest fingertip position error, m.
        orientation_residual: largest fingertip orientation error, rad (0 when not asked).
        iterations: solver iterations used.
    """

    q: FloatArray
    converged: bool
    residual: float
    orientation_residual: float
    iterations: int


class FingertipIK:
    """Differential IK that moves fingertip sites to target positions (and optionally frames).

    Args:
        hand: the hand to solve for.
        tolerance: position error, m, under which a solve counts as converged.
        orientation_tolerance: orientation error, rad, for targets with a frame.
        max_iterations: iteration budget per solve.
        step: integration step of the velocity solution, s.
        damping: Levenberg-Marquardt damping of the QP.
        posture_cost: weight pulling towards the warm start (keeps solutions close to it).
    """

    def __init__(
        self,
        hand: HandModel,
        *,
        tolerance: float = 2e-4,
        orientation_tolerance: float = 5e-3,
        max_iterations: int = 300,
        step: float = 0.2,
        damping: float = 1e-4,
        posture_cost: float = 1e-3,
    ) -> None:
        self.hand = hand
        self.tolerance = tolerance
        self.orientation_tolerance = orientation_tolerance
        self.max_iterations = max_iterations
        self.step = step
        self.damping = damping
        self.posture_cost = posture_cost
        self._configuration = mink.Configuration(hand.model)
        self._limits = [mink.ConfigurationLimit(hand.model)]

    def solve(
        self,
        targets: FloatArray,
        q_start: FloatArray,
        *,
        fingers: Sequence[Finger] | None = None,
        rotations: FloatArray | None = None,
    ) -> IKResult:
        """Joint angles that put the fingertips at ``targets``, starting from ``q_start``.

        Args:
            targets: (k, 3) m palm-frame positions, one per finger in ``fingers``.
            q_start: (n_joints,) rad warm start (also the posture the solution stays near).
            fingers: which fingertips the targets are for (default: all, in ``hand.fingers`` order).
            rotations: optional (k, 3, 3) target fingertip frames.
        """
        fingers = tuple(fingers) if fingers is not None else self.hand.fingers
        targets = np.asarray(targets, dtype=np.float64)
        if targets.shape != (len(fingers), 3):
            raise KinematicsError(f"targets have shape {targets.shape}, expected ({len(fingers)}, 3)")
        for finger in fingers:
            if finger not in self.hand.fingers:
                raise UnknownNameError(f"finger of {self.hand.name}", finger, self.hand.fingers)
        q_start = self.hand.clip(np.asarray(q_start, dtype=np.float64))
        tasks: list[mink.Task] = []
        frame_tasks: list[mink.FrameTask] = []
        for i, finger in enumerate(fingers):
            task = mink.FrameTask(
                frame_name=f"tip_{finger}",
                frame_type="site",
                position_cost=1.0,
                orientation_cost=0.2 if rotations is not None else 0.0,
            )
            rotation = mink.SO3.from_matrix(rotations[i]) if rotations is not None else mink.SO3.identity()
            task.set_target(mink.SE3.from_rotation_and_translation(rotation, targets[i]))
            frame_tasks.append(task)
        posture = mink.PostureTask(self.hand.model, cost=self.posture_cost)
        posture.set_target(q_start)
        tasks = [*frame_tasks, posture]

        configuration = self._configuration
        configuration.update(q_start)
        position_error = orientation_error = np.inf
        iterations = 0
        while iterations < self.max_iterations:
            iterations += 1
            velocity = mink.solve_ik(
                configuration, tasks, self.step, solver="daqp", damping=self.damping, limits=self._limits
            )
            configuration.integrate_inplace(velocity, self.step)
            position_error, orientation_error = self._errors(frame_tasks, configuration, rotations is not None)
            if self._reached(position_error, orientation_error):
                break
        q = self.hand.clip(configuration.q.copy())
        return IKResult(
            q=q,
            converged=bool(self._reached(position_error, orientation_error)),
            residual=float(position_error),
            orientation_residual=float(orientation_error),
            iterations=iterations,
        )

    def _reached(self, position_error: float, orientation_error: float) -> bool:
        return position_error < self.tolerance and orientation_error < self.orientation_tolerance

    @staticmethod
    def _errors(
        tasks: Sequence[mink.FrameTask], configuration: mink.Configuration, with_orientation: bool
    ) -> tuple[float, float]:
        position = orientation = 0.0
        for task in tasks:
            error = task.compute_error(configuration)  # (6,): translation then rotation
            position = max(position, float(np.linalg.norm(error[:3])))
            if with_orientation:
                orientation = max(orientation, float(np.linalg.norm(error[3:])))
        return position, orientation
