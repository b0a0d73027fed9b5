"""Arm controller with a kinematic fake arm: tracking, watchdog stop, e-stop, workspace box."""

import numpy as np
import pytest

from typetele.control.arm_controller import ArmControlConfig, ArmController
from typetele.control.profile import TranslationProfile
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


# ---------------------------------------------------------------- faults: non-finite input, dying ticks


class StoppableFakeArm(FakeArm):
    """The kinematic fake arm with ``stop()`` (as Kinova's ``Base.Stop()``); every twist it gets is kept."""

    def __init__(self):
        super().__init__()
        self.sent = []
        self.stops = 0
        self.fail_reads_after = None

    def send_twist(self, linear, angular):
        super().send_twist(linear, angular)
        self.sent.append(self.twist.copy())

    def read_pose(self):
        if self.fail_reads_after is not None:
            self.fail_reads_after -= 1
            if self.fail_reads_after < 0:
                raise ConnectionError("arm link lost")
        return super().read_pose()

    def stop(self):
        self.stops += 1
        self.twist = np.zeros(6)


def _flood(ctl, arm, clock, bad, seconds):
    steps = round(seconds / DT)
    per_tick = -(-len(bad) // steps)
    for k in range(steps):
        for item in bad[k * per_tick:(k + 1) * per_tick]:
            assert ctl.set_target(item) is False
        ctl.tick(clock.t)
        arm.advance(DT)
        clock.t += DT


@pytest.mark.parametrize("box", [None, WorkspaceBox([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])])
def test_nan_and_inf_targets_never_reach_the_driver_and_the_arm_follows_again(box):
    from typetele.bench.faults import bad_targets

    arm, clock = StoppableFakeArm(), Clock()
    ctl = ArmController(arm, ArmControlConfig(workspace=box), clock=clock)
    goal = Pose([0.3, 0.0, 0.1], [1, 0, 0, 0])
    _tick(ctl, arm, clock, 50, feed=goal)
    assert np.linalg.norm(ctl.last_twist[:3]) > 0.1, "cruising when the flood starts"
    bad = bad_targets(3000, np.random.default_rng(1))
    _flood(ctl, arm, clock, bad, seconds=1.0)
    sent = np.array(arm.sent)
    assert np.isfinite(sent).all(), "no non-finite command reached the driver"
    assert ctl.rejected_targets == len(bad) and ctl.last_rejection
    assert ctl.target.pos == pytest.approx(goal.pos), "the last valid target is kept"
    assert not np.any(arm.sent[-1]), "a flood of bad input feeds no watchdog: the arm came to rest"
    assert ctl.fault is None
    resumed = Pose([-0.2, 0.1, 0.0], [0, 0, 0, 1])
    _tick(ctl, arm, clock, 600, feed=resumed)
    assert np.linalg.norm(arm.pose.pos - resumed.pos) < 2e-3, "valid targets are followed again"
    assert np.linalg.norm(orientation_error(arm.pose.quat, resumed.quat)) < 5e-3


def test_a_non_finite_stamp_is_rejected_and_does_not_blind_the_watchdog():
    arm, clock = StoppableFakeArm(), Clock()
    ctl = ArmController(arm, clock=clock)
    assert ctl.set_target(Pose([1.0, 0, 0], [1, 0, 0, 0]), stamp=0.0)
    assert not ctl.set_target(Pose([1.0, 0, 0], [1, 0, 0, 0]), stamp=float("nan"))
    assert "stamp" in ctl.last_rejection
    _tick(ctl, arm, clock, 100)
    assert not np.any(arm.sent[-1]), "stale after 0.2 s although a NaN stamp came in"


def test_the_workspace_box_refuses_to_clamp_what_is_not_finite():
    box = WorkspaceBox([-0.1, -0.1, 0.0], [0.1, 0.1, 0.2])
    for bad in ([np.nan, 0.0, 0.0], [np.inf, 0.0, 0.0], [0.0, -np.inf, 0.0]):
        with pytest.raises(TypeteleError, match="not finite"):
            box.clamp(np.array(bad))
    np.testing.assert_allclose(box.clamp(np.array([1e300, -1e300, 0.1])), [0.1, -0.1, 0.1])
    with pytest.raises(TypeteleError, match="finite"):
        WorkspaceBox([np.nan, 0, 0], [1, 1, 1])


def test_a_non_finite_twist_is_sent_as_zero_and_counted():
    """The profile is a test double with a bug (NaN after 20 steps): no real input can make one now."""

    class BuggyProfile(TranslationProfile):
        def step(self, error, previous, dt):
            self.__dict__.setdefault("calls", 0)
            self.__dict__["calls"] += 1
            return np.full(3, np.nan) if self.__dict__["calls"] > 20 else super().step(error, previous, dt)

    arm, clock = StoppableFakeArm(), Clock()
    ctl = ArmController(arm, ArmControlConfig(translation=BuggyProfile()), clock=clock)
    _tick(ctl, arm, clock, 40, feed=Pose([0.5, 0.0, 0.0], [1, 0, 0, 0]))
    assert np.isfinite(np.array(arm.sent)).all()
    assert ctl.nonfinite_twists == 20 and not np.any(arm.sent[-1])


def test_a_tick_that_raises_stops_the_arm_at_once_and_engages_the_estop():
    arm, clock = StoppableFakeArm(), Clock()
    stop = EmergencyStop()
    ctl = ArmController(arm, clock=clock, estop=stop, name="left arm")
    _tick(ctl, arm, clock, 50, feed=Pose([1.0, 0.0, 0.0], [1, 0, 0, 0]))
    assert np.linalg.norm(arm.twist[:3]) > 0.1
    arm.fail_reads_after = 0
    with pytest.raises(ConnectionError):
        ctl.tick(clock.t)
    assert not np.any(arm.twist) and arm.stops == 1, "zero twist and the driver's stop() before the error surfaced"
    assert stop.engaged and "left arm control failed: ConnectionError: arm link lost" in stop.reason
    assert ctl.fault == stop.reason and ctl.check() == ctl.fault
    arm.fail_reads_after = None
    assert not np.any(ctl.tick(clock.t)), "a halted controller sends nothing but zero"
    with pytest.raises(TypeteleError, match="halted"):
        ctl.start()
