"""The arm controller of the paper: wrist target pose -> smooth, capped Cartesian twist.

The main loop only posts targets (``set_target``); the control thread (``start``)
ticks at a fixed rate, reads the measured pose, runs the translation and rotation
profiles, smooths the twist with a Kalman filter and sends it to the arm. Stale
input (older than the watchdog timeout) decelerates the arm to rest at the profile's
acceleration; the emergency stop sends zero twist at once and latches.

Faults never move the arm: a target with NaN/inf (or a zero quaternion) is rejected
and counted while the last valid target is kept; a twist that comes out non-finite
is replaced by zero and counted; a tick that raises halts the arm (:meth:`halt`: zero
twist, the driver's ``stop()``, the shared emergency stop engaged) and latches
:attr:`ArmController.fault`, and :meth:`check` tells the owner when the control
thread has died or stalled so that it can halt the arm from its own thread.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.control.kalman import VelocityKalman
from typetele.control.loop import FixedRateLoop
from typetele.control.profile import RotationProfile, TranslationProfile
from typetele.control.safety import EmergencyStop, Watchdog, WorkspaceBox
from typetele.core.drivers import ArmDriver, StoppableArmDriver
from typetele.core.pose import Pose, PoseError, pose_problem
from typetele.core.rotations import orientation_error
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
        stall_after: a running control thread with no finished tick for longer than this
            is stalled (:meth:`ArmController.check`), s. A stalled arm keeps its last twist
            until then (at 0.2 m/s, 10 cm in 0.5 s); lower it on a machine that schedules the
            thread reliably (a loaded 2-core machine showed 180 ms gaps).
    """

    rate_hz: float = 100.0
    translation: TranslationProfile = field(default_factory=TranslationProfile)
    rotation: RotationProfile = field(default_factory=RotationProfile)
    stale_after: float = 0.2
    workspace: WorkspaceBox | None = None
    kalman_process_var: float = 40.0
    kalman_measurement_var: float = 0.01
    stall_after: float = 0.5

    def __post_init__(self) -> None:
        if not self.rate_hz >= 25.0:
            raise TypeteleError(f"arm control rate must be at least 25 Hz, got {self.rate_hz}")
        if not self.stall_after > 0:
            raise TypeteleError(f"ArmControlConfig.stall_after must be > 0 s, got {self.stall_after}")


class ArmController:
    """Drives one :class:`ArmDriver` towards the latest wrist target.

    Args:
        driver: the arm.
        config: settings.
        clock: monotonic time, s (shared by the watchdog and the loop).
        estop: a shared emergency stop (a private one by default).
        name: what reports call this arm (``"left arm"``).

    Attributes:
        rejected_targets: targets refused by :meth:`set_target` (NaN/inf, zero quaternion).
        accepted_targets: targets taken.
        last_rejection: why the newest refused target was refused.
        nonfinite_twists: ticks whose twist came out non-finite and were sent as zero.
        fault: why the controller halted its arm for good (``None`` while healthy).
        last_tick_at: clock time (at its start) of the newest tick that finished, s.
    """

    def __init__(
        self,
        driver: ArmDriver,
        config: ArmControlConfig | None = None,
        *,
        clock: Callable[[], float] = time.perf_counter,
        estop: EmergencyStop | None = None,
        name: str = "arm",
    ) -> None:
        self.driver = driver
        self.config = config or ArmControlConfig()
        self.clock = clock
        self.estop = estop or EmergencyStop()
        self.name = name
        self.watchdog = Watchdog(self.config.stale_after, clock)
        self._kalman = VelocityKalman(6, process_var=self.config.kalman_process_var,
                                      measurement_var=self.config.kalman_measurement_var)
        self._lock = threading.Lock()
        self._target: Pose | None = None
        self._profile_twist = np.zeros(6)
        self._last_tick: float | None = None
        self.last_twist = np.zeros(6)
        self.rejected_targets = 0
        self.accepted_targets = 0
        self.last_rejection: str | None = None
        self.nonfinite_twists = 0
        self.fault: str | None = None
        self.last_tick_at: float | None = None
        self._threaded_since: float | None = None
        self.loop = FixedRateLoop(self.tick, self.config.rate_hz, clock=clock, name=f"{name}-control".replace(" ", "-"))

    # ------------------------------------------------------------ main-thread side
    def set_target(self, target: Any, stamp: float | None = None) -> bool:
        """Post a wrist target (driver frame), clamped into the workspace; feeds the watchdog.

        ``target`` is a :class:`Pose` (or anything with ``pos`` (3,) m and ``quat`` (4,) wxyz).
        A target with NaN/inf, a (near-)zero quaternion or a non-finite ``stamp`` is rejected:
        counted in :attr:`rejected_targets`, its reason kept in :attr:`last_rejection`, the
        last valid target kept and the watchdog not fed (so a flood of bad targets ends in a
        smooth stop). Returns whether the target was taken.
        """
        problem = pose_problem(getattr(target, "pos", None), getattr(target, "quat", None))
        if problem is None and stamp is not None and not math.isfinite(stamp):
            problem = f"stamp {stamp!r} s is not finite"
        if problem is not None:
            self.reject_target(problem)
            return False
        pos = target.pos if self.config.workspace is None else self.config.workspace.clamp(target.pos)
        pose = Pose(pos, target.quat)
        with self._lock:
            self._target = pose
            self.accepted_targets += 1
        self.watchdog.feed(stamp)
        return True

    @property
    def target(self) -> Pose | None:
        """The target being followed (the newest accepted one, clamped into the workspace), or ``None``."""
        with self._lock:
            return self._target

    def reject_target(self, reason: str) -> None:
        """Count a target that could not even be built (e.g. a pose that overflowed) as rejected."""
        with self._lock:
            self.rejected_targets += 1
            self.last_rejection = reason

    def start(self) -> None:
        """Run :meth:`tick` on the control thread."""
        if self.fault is not None:
            raise TypeteleError(f"{self.name}: the controller halted ({self.fault}); build a new one")
        self.loop.start()
        self._threaded_since = self.clock()

    def stop(self, timeout: float = 1.0) -> None:
        """End the control thread and leave the arm with zero twist."""
        self._threaded_since = None
        try:
            self.loop.stop(timeout)
        finally:
            self.driver.send_twist(np.zeros(3), np.zeros(3))
        if self.loop.error is not None:
            raise TypeteleError(f"{self.name} control thread failed: {self.loop.error!r}") from self.loop.error

    def check(self, now: float | None = None) -> str | None:
        """Why this controller cannot drive its arm now, or ``None``: its :attr:`fault`, or a control
        thread (after :meth:`start`) that has ended or has not finished a tick for
        ``config.stall_after`` s. The owner should then :meth:`halt` the arm from its own thread."""
        if self.fault is not None:
            return self.fault
        since = self._threaded_since
        if since is None:
            return None
        if not self.loop.running:
            error = self.loop.error
            return f"{self.name} control thread ended" + (f": {type(error).__name__}: {error}" if error else "")
        now = self.clock() if now is None else now
        last = self.last_tick_at if self.last_tick_at is not None and self.last_tick_at >= since else since
        if now - last > self.config.stall_after:
            return (f"{self.name} control thread stalled: no tick for {1e3 * (now - last):.0f} ms "
                    f"(limit {1e3 * self.config.stall_after:.0f} ms)")
        return None

    def halt(self, reason: str) -> None:
        """Stop the arm at once and for good: latch :attr:`fault`, engage the emergency stop, send zero
        twist and call the driver's ``stop()``. Safe from any thread; only the first reason is kept."""
        with self._lock:
            if self.fault is None:
                self.fault = reason
        if not self.estop.engaged:
            self.estop.engage(reason)
        self.last_twist = np.zeros(6)
        with contextlib.suppress(Exception):  # a broken driver may fail this; its stop() is the next defence
            self.driver.send_twist(np.zeros(3), np.zeros(3))
        if isinstance(self.driver, StoppableArmDriver):
            try:
                self.driver.stop()
            except Exception as exc:
                with self._lock:
                    self.fault = f"{self.fault}; the driver's stop() failed too: {type(exc).__name__}: {exc}"

    # ------------------------------------------------------------ control-thread side
    def tick(self, now: float | None = None) -> FloatArray:
        """One control step; returns the twist sent, (6,) [m/s, rad/s].

        A step that raises halts the arm (:meth:`halt`) before the error propagates.
        """
        try:
            twist = self._step(self.clock() if now is None else now)
        except BaseException as exc:
            self.halt(f"{self.name} control failed: {type(exc).__name__}: {exc}")
            raise
        self.last_tick_at = self.clock() if now is None else now
        return twist

    def _step(self, now: float) -> FloatArray:
        dt = self.loop.period if self._last_tick is None else min(max(now - self._last_tick, 1e-4), 0.1)
        self._last_tick = now
        if self.fault is not None or self.estop.engaged:
            self._profile_twist = np.zeros(6)
            self._kalman.reset()
            return self._send(np.zeros(6))
        with self._lock:
            target = self._target
        measured = self.driver.read_pose()
        problem = pose_problem(getattr(measured, "pos", None), getattr(measured, "quat", None))
        if problem is not None:
            raise PoseError(f"{self.name}: the driver reported an invalid pose: {problem}")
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
        """The one place a twist goes to the driver: zero once halted or stopped, zero (counted) if non-finite."""
        if self.fault is not None or self.estop.engaged:
            twist = np.zeros(6)
        elif not np.isfinite(twist).all():
            self.nonfinite_twists += 1
            self._profile_twist = np.zeros(6)
            self._kalman.reset()
            twist = np.zeros(6)
        self.driver.send_twist(twist[:3].copy(), twist[3:].copy())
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
