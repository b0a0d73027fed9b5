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
        return self._data.site_xpos[self._tips]  # fancy indexing copies

    def frames(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Fingertip positions (n_fingers, 3) m and rotation matrices (n_fingers, 3, 3)."""
        self._run(q)
        return (
            self._data.site_xpos[self._tips].copy(),
            self._data.site_xmat[self._tips].reshape(-1, 3, 3).copy(),
        )


class BimanualFingertipFK:
    """Fingertip FK of a left and a right hand in one MuJoCo call.

    Both hands are attached to one model (prefixes ``left/`` and ``right/``), each at
    the origin of its own palm frame, so one ``mj_kinematics`` serves both.
    """

    def __init__(self, left: HandModel, right: HandModel) -> None:
        from typetele.robots.hands import build_hand_spec

        self.left_hand, self.right_hand = left, right
        spec = mujoco.MjSpec()
        for prefix, hand in (("left/", left), ("right/", right)):
            child = build_hand_spec(hand.name)
            spec.option.impratio, spec.option.integrator, spec.option.cone = (
                child.option.impratio,
                child.option.integrator,
                child.option.cone,
            )
            spec.attach(child, prefix=prefix, frame=spec.worldbody.add_frame())
        self._model = spec.compile()
        self._data = mujoco.MjData(self._model)
        self._slices = []
        site_ids = []
        for prefix, hand in (("left/", left), ("right/", right)):
            adr = np.array([self._model.joint(prefix + j).qposadr[0] for j in hand.joint_names])
            if not np.array_equal(adr, np.arange(adr[0], adr[0] + len(adr))):
                raise KinematicsError(f"joint order of {hand.name} is not contiguous in the bimanual model")
            self._slices.append(slice(int(adr[0]), int(adr[0]) + len(adr)))
            site_ids.extend(self._model.site(f"{prefix}tip_{f}").id for f in hand.fingers)
        self._tips = np.array(site_ids)
        self._n_left = len(left.fingers)

    def positions(self, q_left: FloatArray, q_right: FloatArray) -> tuple[FloatArray, FloatArray]:
        """((n_left, 3), (n_right, 3)) m fingertip positions, each in its own palm frame.

        Args:
            q_left, q_right: joint vectors in rad, each in its hand model's order.
        """
        left, right = self._slices
        if q_left.shape != (left.stop - left.start,) or q_right.shape != (right.stop - right.start,):
            raise KinematicsError(
                f"joint vectors have shapes {q_left.shape} and {q_right.shape}, expected "
                f"({left.stop - left.start},) and ({right.stop - right.start},)"
            )
        self._data.qpos[left] = q_left
        self._data.qpos[right] = q_right
        mujoco.mj_kinematics(self._model, self._data)
        tips = self._data.site_xpos[self._tips]
        return tips[: self._n_left], tips[self._n_left :]
