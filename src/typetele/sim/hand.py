"""A simulated robot hand (LEAP by default): joint position PD actuators that report their torque."""

from __future__ import annotations

import threading

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError
from typetele.robots.fingers import Side
from typetele.robots.hands import load_hand
from typetele.sim.world import prefix

FloatArray = npt.NDArray[np.float64]


class SimHand:
    """:class:`~typetele.devices.robot.HandDriver` for one simulated hand (thread-safe).

    Joint vectors are in ``load_hand(hand).joint_names`` order (``hand`` defaults to ``leap_<side>``). Targets are
    clipped to the joint limits. The effort is the actuator torque, N m, which
    saturates at ``constants.HAND_TORQUE_LIMIT`` like a current limit.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, side: Side, hand: str | None = None) -> None:
        self.side = side
        self.model, self.data = model, data
        spec = load_hand(hand or f"leap_{side}")
        self.hand_name = spec.name
        self._names = spec.joint_names
        self.limits = spec.joint_limits
        p = f"{prefix(side)}hand_"
        self._qadr = np.array([model.joint(p + n).qposadr[0] for n in self._names])
        self._dofadr = np.array([model.joint(p + n).dofadr[0] for n in self._names])
        # a mimic joint has no servo of its own (it follows its leader by an equality)
        actuators = {model.actuator(a).name: a for a in range(model.nu)}
        driven = [i for i, n in enumerate(self._names) if f"{p}{n}_act" in actuators]
        self._driven = np.array(driven, dtype=np.int64)
        self._act = np.array([actuators[f"{p}{self._names[i]}_act"] for i in driven], dtype=np.int64)
        self._lock = threading.Lock()
        self._target = np.zeros(len(self._names))
        self._q = np.zeros(len(self._names))
        self._effort = np.zeros(len(self._names))

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    def command(self, q: FloatArray) -> None:
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (len(self._names),) or not np.all(np.isfinite(q)):
            raise TypeteleError(f"hand command must be finite ({len(self._names)},) rad, got shape {q.shape}")
        with self._lock:
            self._target = np.clip(q, self.limits[:, 0], self.limits[:, 1])

    def read_joints(self) -> FloatArray:
        with self._lock:
            return self._q.copy()

    def read_effort(self) -> FloatArray:
        with self._lock:
            return self._effort.copy()

    # ------------------------------------------------------------ simulation side
    def reset(self, q: FloatArray | None = None) -> None:
        q = np.zeros(len(self._names)) if q is None else np.asarray(q, dtype=np.float64)
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._dofadr] = 0.0
        self.data.ctrl[self._act] = q[self._driven]
        with self._lock:
            self._target = q.copy()

    def apply(self) -> None:
        """Write the latest targets to the actuators."""
        with self._lock:
            self.data.ctrl[self._act] = self._target[self._driven]

    def sync(self) -> None:
        """Copy joint angles and efforts out of the simulation."""
        with self._lock:
            self._q = self.data.qpos[self._qadr].copy()
            self._effort = np.zeros(len(self._names))
            self._effort[self._driven] = self.data.actuator_force[self._act]
