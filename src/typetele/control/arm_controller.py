"""The arm controller of the paper: wrist target pose -> smooth, capped Cartesian twist.

The main loop only posts targets (``set_target``); the control thread (``start``)
ticks at a fixed rate, reads the measured pose, runs the translation and rotation
profiles, smooths the twist with a Kalman filter and sends it to the arm. Stale
input (older than the watchdog timeout) decelerates the arm to rest at the profile's
acceleration; the emergency stop sends zero twist at once and latches.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.control.kalman import VelocityKalman
from typetele.control.loop import FixedRateLoop
from typetele.control.profile import RotationProfile, TranslationProfile
from typetele.control.rotations import orientation_error
from typetele.control.safety import EmergencyStop, Watchdog, WorkspaceBox
from typetele.devices.robot import ArmDriver, Pose
from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class ArmControlConfig:
    """Settings of one arm controller.

    Attributes:
        rate_hz: control thread frequency, Hz (the paper's 25 Hz is the floor).
        translation, rotation: the motion profiles.
        stale_after: input older than this stops the arm, s.
        workspace: box (driver frame) that targets are clamped into; None for no box.
        kalman_process_var, kalman_measurement_var: twist smoothing, see :class:`VelocityKalman`.
    """

    rate_hz: float = 100.0
    translation: TranslationProfile = field(default_factory=TranslationProfile)
    rotation: RotationProfile = field(default_factory=RotationProfile)
    stale_after: float = 0.2
    workspace: WorkspaceBox | None = None
    kalman_process_var: float = 40.0
    kalman_measurement_var: float = 0.01

    def __post_init__(self) -> None:
        if self.rate_hz < 25.0:
            raise TypeteleError(f"arm control rate must be at least 25 Hz, got {self.rate_hz}")


class ArmController:
    """Drives one :class:`ArmDriver` towards the latest wrist target.

    Args:
        driver: the arm.
        config: settings.
        clock: monotonic time, s (shared by the watchdog and the loop).
        estop: a shared emergency stop (a private one by default).
    """

    def __init__(
        self,
        driver: ArmDriver,
        config: ArmControlConfig | None = None,
        *,
        clock: Callable[[], float] = time.perf_counter,
        estop: EmergencyStop | None = None,
    ) -> None:
        self.driver = driver
        self.config = config or ArmControlConfig()
        self.clock = clock
        self.estop = estop or EmergencyStop()
        self.watchdog = Watchdog(self.config.stale_after, clock)
        self._kalman = VelocityKalman(6, process_var=self.config.kalman_process_var,
                                      measurement_var=self.config.kalman_measurement_var)
        self._lock = threading.Lock()
        self._target: Pose | None = None
        self._profile_twist = np.zeros(6)
        self._last_tick: float | None = None
        self.last_twist = np.zeros(6)
        self.loop = FixedRateLoop(self.tick, self.config.rate_hz, clock=clock, name="arm-control")

    # ------------------------------------------------------------ main-thread side
    def set_target(self, target: Pose, stamp: float | None = None) -> None:
        """Post a wrist target (driver frame), clamped into the workspace; feeds the watchdog."""
        if self.config.workspace is not None:
            target = Pose(self.config.workspace.clamp(target.pos), target.quat)
        with self._lock:
            self._target = target
        self.watchdog.feed(stamp)

    def start(self) -> None:
        """Run :meth:`tick` on the control thread."""
        self.loop.start()

    def stop(self, timeout: float = 1.0) -> None:
        """End the control thread and leave the arm with zero twist."""
        self.loop.stop(timeout)
        self.driver.send_twist(np.zeros(3), np.zeros(3))
        if self.loop.error is not None:
            raise TypeteleError(f"arm control thread failed: {self.loop.error!r}") from self.loop.error

    # ------------------------------------------------------------ control-thread side
    def tick(self, now: float | None = None) -> FloatArray:
        """One control step; returns the twist sent, (6,) [m/s, rad/s]."""
        now = self.clock() if now is None else now
        dt = self.loop.period if self._last_tick is None else min(max(now - self._last_tick, 1e-4), 0.1)
        self._last_tick = now
        if self.estop.engaged:
            self._profile_twist = np.zeros(6)
            self._kalman.reset()
            return self._send(np.zeros(6))
        with self._lock:
            target = self._target
        measured = self.driver.read_pose()
        previous = self._profile_twist
        if target is None or self.watchdog.stale(now):
            lin = _decelerate(previous[:3], self.config.translation.max_accel * dt)
            ang = _decelerate(previous[3:], self.config.rotation.max_accel * dt)
        else:
            lin = self.config.translation.step(target.pos - measured.pos, previous[:3], dt)
            ang = self.config.rotation.step(orientation_error(measured.quat, target.quat), previous[3:], dt)
        self._profile_twist = np.concatenate([lin, ang])
        if not np.any(self._profile_twist):
            self._kalman.reset()
            return self._send(np.zeros(6))
        return self._send(self._kalman.update(self._profile_twist, dt))

    def _send(self, twist: FloatArray) -> FloatArray:
        self.driver.send_twist(twist[:3], twist[3:])
        self.last_twist = twist
        return twist

    def reset(self) -> None:
        """Forget the target and the motion state (the arm must be at rest)."""
        with self._lock:
            self._target = None
        self._profile_twist = np.zeros(6)
        self._kalman.reset()
        self._last_tick = None


def _decelerate(velocity: FloatArray, max_delta: float) -> FloatArray:
    """``velocity`` reduced in norm by at most ``max_delta`` towards zero."""
    speed = float(np.linalg.norm(velocity))
    if speed <= max_delta:
        return np.zeros_like(velocity)
    return velocity * ((speed - max_delta) / speed)
