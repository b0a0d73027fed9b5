"""Forward kinematics of all fingertips of a hand at once, in the palm frame."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.errors import KinematicsError
from typetele.robots.hands import HandModel

FloatArray = npt.NDArray[np.float64]


class FingertipFK:
    """Fingertip positions (and frames) of one hand from its joint angles.

    Owns its own :class:`mujoco.MjData`, so one instance per thread.
    """

    def __init__(self, hand: HandModel) -> None:
        self.hand = hand
        self._model = hand.model
        self._data = mujoco.MjData(hand.model)
        self._tips = hand.tip_site_ids

    def _run(self, q: FloatArray) -> None:
        if q.shape != (self.hand.n_joints,):
            raise KinematicsError(
                f"{self.hand.name}: joint vector has shape {q.shape}, expected ({self.hand.n_joints},)"
            )
        self._data.qpos[:] = q
        mujoco.mj_kinematics(self._model, self._data)

    def positions(self, q: FloatArray) -> FloatArray:
        """(n_fingers, 3) m fingertip positions in the palm frame, fingers in ``hand.fingers`` order.

        Args:
            q: (n_joints,) rad in the model's joint order.
        """
        self._run(q)
        return self._data.site_xpos[self._tips].copy()

    def frames(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Fingertip positions (n_fingers, 3) m and rotation matrices (n_fingers, 3, 3)."""
        self._run(q)
        return (
            self._data.site_xpos[self._tips].copy(),
            self._data.site_xmat[self._tips].reshape(-1, 3, 3).copy(),
        )


class BimanualFingertipFK:
    """Fingertip FK of a left and a right hand in one call."""

    def __init__(self, left: HandModel, right: HandModel) -> None:
        self.left = FingertipFK(left)
        self.right = FingertipFK(right)

    def positions(self, q_left: FloatArray, q_right: FloatArray) -> tuple[FloatArray, FloatArray]:
        """((n_left, 3), (n_right, 3)) m fingertip positions, each in its own palm frame."""
        return self.left.positions(q_left), self.right.positions(q_right)
