"""Arm controller with a kinematic fake arm: tracking, watchdog stop, e-stop, workspace box."""

import numpy as np
import pytest

from typetele.control.arm_controller import ArmControlConfig, ArmController
from typetele.control.rotations import orientation_error, quat_from_rotvec, quat_mul, quat_normalize
from typetele.control.safety import EmergencyStop, Watchdog, WorkspaceBox
from typetele.devices.robot import ArmDriver, Pose
from typetele.errors import TypeteleError

DT = 0.01


class FakeArm:
    """Integrates the twist it is sent (a perfect velocity-controlled arm)."""

    def __init__(self):
        self.pose = Pose.identity()
        self.twist = np.zeros(6)

    def send_twist(self, linear, angular):
        self.twist = np.concatenate([linear, angular])

    def read_pose(self):
        return self.pose

    def advance(self, dt):
        q = quat_normalize(quat_mul(quat_from_rotvec(self.twist[3:] * dt), self.pose.quat))
        self.pose = Pose(self.pose.pos + self.twist[:3] * dt, q)


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _setup(**config):
    arm, clock = FakeArm(), Clock()
    return arm, clock, ArmController(arm, ArmControlConfig(**config), clock=clock)


def _tick(controller, arm, clock, n, feed=None):
    twists = []
    for _ in range(n):
        if feed is not None:
            controller.set_target(feed)
        twists.append(controller.tick(clock.t).copy())
        arm.advance(DT)
        clock.t += DT
    return np.array(twists)


def test_fake_arm_satisfies_the_protocol():
    assert isinstance(FakeArm(), ArmDriver)


def test_reaches_a_pose_within_the_speed_cap():
    arm, clock, ctl = _setup()
    target = Pose([0.3, -0.2, 0.1], quat_from_rotvec([0.0, 0.8, 0.0]))
    twists = _tick(ctl, arm, clock, 500, feed=target)
    assert np.linalg.norm(twists[:, :3], axis=1).max() <= 0.2 + 1e-9
    assert np.linalg.norm(arm.pose.pos - target.pos) < 2e-3
    assert np.linalg.norm(orientation_error(arm.pose.quat, target.quat)) < 5e-3


def test_stale_input_brings_the_arm_to_a_smooth_stop():
    arm, clock, ctl = _setup()
    far = Pose([2.0, 0.0, 0.0], [1, 0, 0, 0])
    _tick(ctl, arm, clock, 100, feed=far)  # cruising at 0.2 m/s
    assert np.linalg.norm(ctl.last_twist[:3]) == pytest.approx(0.2, rel=0.05)
    # input stops arriving: within 200 ms nothing changes, after it the arm decelerates
    twists = _tick(ctl, arm, clock, 80)
    speeds = np.linalg.norm(twists[:, :3], axis=1)
    assert speeds[:15].min() > 0.19  # still fresh (< 200 ms)
    assert speeds[-1] == 0.0
    decel = -np.diff(speeds) / DT
    assert decel.max() <= 0.8 * 1.6  # bounded deceleration (profile rate, Kalman-smoothed)
    assert np.count_nonzero(speeds[20:] > 0) > 5  # not an abrupt stop


def test_emergency_stop_zeroes_the_twist_and_latches():
    arm, clock, ctl = _setup()
    far = Pose([1.0, 0.0, 0.0], [1, 0, 0, 0])
    _tick(ctl, arm, clock, 50, feed=far)
    ctl.estop.engage("test")
    twists = _tick(ctl, arm, clock, 20, feed=far)
    assert np.all(twists == 0.0)
    ctl.estop.release()
    twists = _tick(ctl, arm, clock, 5, feed=far)
    assert np.linalg.norm(twists[-1][:3]) > 0  # moves again, from rest
    assert np.linalg.norm(twists[0][:3]) < 0.02


def test_workspace_box_clamps_targets():
    box = WorkspaceBox([-0.1, -0.1, 0.0], [0.1, 0.1, 0.2])
    arm, clock, ctl = _setup(workspace=box)
    _tick(ctl, arm, clock, 400, feed=Pose([0.5, 0.0, -0.3], [1, 0, 0, 0]))
    np.testing.assert_allclose(arm.pose.pos, [0.1, 0.0, 0.0], atol=2e-3)
    assert box.contains(arm.pose.pos + np.array([-1e-3, 0, 1e-3]))
    with pytest.raises(TypeteleError, match="lower < upper"):
        WorkspaceBox([0, 0, 0], [0, 1, 1])


def test_watchdog_and_rate_floor():
    clock = Clock()
    dog = Watchdog(0.2, clock)
    assert dog.stale()
    dog.feed()
    clock.t = 0.19
    assert not dog.stale()
    clock.t = 0.21
    assert dog.stale()
    with pytest.raises(TypeteleError, match="25 Hz"):
        ArmControlConfig(rate_hz=10.0)


def test_shared_estop_object():
    stop = EmergencyStop()
    arm = FakeArm()
    ctl = ArmController(arm, estop=stop, clock=Clock())
    stop.engage("operator")
    assert ctl.estop.engaged and stop.reason == "operator"
