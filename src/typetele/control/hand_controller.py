"""The hand controller: joint PD targets within the joint limits, rate-limited, held on e-stop."""

from __future__ import annotations

import threading

import numpy as np
import numpy.typing as npt

from typetele.control.safety import EmergencyStop
from typetele.core.drivers import HandDriver
from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]


class HandController:
    """Sends joint targets to a :class:`HandDriver`.

    Args:
        driver: the hand.
        limits: (n_joints, 2) rad joint limits that every target is clipped into.
        max_joint_speed: rad/s cap on how fast the sent target moves.
        estop: shared emergency stop; while engaged the hand holds its measured posture.
    """

    def __init__(
        self,
        driver: HandDriver,
        limits: FloatArray,
        *,
        max_joint_speed: float = 6.0,
        estop: EmergencyStop | None = None,
    ) -> None:
        self.driver = driver
        self.limits = np.asarray(limits, dtype=np.float64)
        n = len(driver.joint_names)
        if self.limits.shape != (n, 2):
            raise TypeteleError(f"hand limits must have shape ({n}, 2), got {self.limits.shape}")
        self.max_joint_speed = max_joint_speed
        self.estop = estop or EmergencyStop()
        self._lock = threading.Lock()
        self._target: FloatArray | None = None
        self._sent: FloatArray | None = None
        self._held: FloatArray | None = None

    def reset(self) -> None:
        """Forget the posted and sent targets (the next tick starts from the measured posture)."""
        with self._lock:
            self._target = None
        self._sent = None
        self._held = None

    def set_target(self, q: FloatArray) -> None:
        """Post joint targets (n_joints,) rad."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.limits.shape[0],) or not np.all(np.isfinite(q)):
            raise TypeteleError(f"hand target must be finite ({self.limits.shape[0]},) rad, got shape {q.shape}")
        with self._lock:
            self._target = np.clip(q, self.limits[:, 0], self.limits[:, 1])

    def tick(self, dt: float) -> FloatArray | None:
        """Move the sent target towards the posted one by at most ``max_joint_speed * dt``; return it."""
        if self.estop.engaged:
            if self._held is None:
                self._held = self.driver.read_joints()
                self.driver.command(self._held)
            return self._held
        self._held = None
        with self._lock:
            target = self._target
        if target is None:
            return None
        sent = self.driver.read_joints() if self._sent is None else self._sent
        step = self.max_joint_speed * dt
        self._sent = sent + np.clip(target - sent, -step, step)
        self.driver.command(self._sent)
        return self._sent
