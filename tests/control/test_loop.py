"""The fixed-rate loop thread: it ticks at its rate on an injected clock and stops on request."""

import threading

import pytest

from typetele.control.arm_controller import ArmController
from typetele.control.loop import FixedRateLoop
from typetele.devices.robot import Pose
from typetele.errors import TypeteleError


class FakeTime:
    """A clock that the loop's wait advances exactly to each deadline."""

    def __init__(self):
        self.t = 0.0
        self.lock = threading.Lock()

    def now(self):
        with self.lock:
            return self.t

    def wait(self, deadline):
        with self.lock:
            self.t = max(self.t, deadline)


def test_ticks_are_evenly_spaced_on_a_fake_clock():
    fake = FakeTime()
    seen = []
    done = threading.Event()

    def tick(now):
        seen.append(now)
        if len(seen) >= 200:
            done.set()

    loop = FixedRateLoop(tick, 100.0, clock=fake.now, wait=fake.wait)
    loop.start()
    assert done.wait(5.0)
    loop.stop()
    assert not loop.running
    periods = loop.periods()[:150]
    assert periods == pytest.approx([0.01] * len(periods), abs=1e-9)
    assert loop.jitter()["p99"] < 1e-9


def test_tick_errors_end_the_loop_and_surface_on_stop():
    class Broken:
        def send_twist(self, linear, angular):
            raise RuntimeError("bus error")

        def read_pose(self):
            return Pose.identity()

    fake = FakeTime()
    ctl = ArmController(Broken(), clock=fake.now)
    ctl.loop = FixedRateLoop(ctl.tick, 100.0, clock=fake.now, wait=fake.wait)
    ctl.start()
    ctl.loop._thread.join(2.0)
    assert isinstance(ctl.loop.error, RuntimeError)
    with pytest.raises(RuntimeError):
        ctl.stop()  # stop() sends a zero twist first, which fails the same way


def test_double_start_is_refused():
    fake = FakeTime()
    def slow_wait(deadline):
        fake.wait(deadline)
        threading.Event().wait(0.001)

    loop = FixedRateLoop(lambda now: None, 50.0, clock=fake.now, wait=slow_wait)
    loop.start()
    with pytest.raises(TypeteleError, match="already running"):
        loop.start()
    loop.stop()


class HangingArm:
    """A driver whose pose read hangs (a bus call that never returns) once ``hang`` is set."""

    def __init__(self):
        self.hang = threading.Event()
        self.release = threading.Event()
        self.inside = threading.Event()
        self.twists = []
        self.stops = 0

    def send_twist(self, linear, angular):
        self.twists.append((list(linear), list(angular)))

    def read_pose(self):
        if self.hang.is_set():
            self.inside.set()
            self.release.wait(5.0)
        return Pose.identity()

    def stop(self):
        self.stops += 1


def _threaded(arm, fake):
    ctl = ArmController(arm, clock=fake.now)

    def slow_wait(deadline):  # the fake clock jumps to each deadline; a real pause lets other threads run
        fake.wait(deadline)
        threading.Event().wait(0.0005)

    ctl.loop = FixedRateLoop(ctl.tick, 100.0, clock=fake.now, wait=slow_wait)
    return ctl


def test_check_reports_a_control_thread_that_stalls():
    fake, arm = FakeTime(), HangingArm()
    ctl = _threaded(arm, fake)
    ctl.set_target(Pose([1.0, 0.0, 0.0], [1, 0, 0, 0]))
    ctl.start()
    try:
        while ctl.loop.ticks < 5:
            threading.Event().wait(0.001)
        assert ctl.check() is None
        assert any(arm.twists[-1][0]), "the arm was moving"
        arm.hang.set()
        assert arm.inside.wait(2.0)
        with fake.lock:
            fake.t += ctl.config.stall_after + 0.05  # too long without a tick
        reason = ctl.check()
        assert reason is not None and "stalled" in reason and f"limit {1e3 * ctl.config.stall_after:.0f} ms" in reason
        ctl.halt(reason)  # what the session does from its own thread
        assert arm.stops == 1 and ctl.estop.engaged
        sent = len(arm.twists)
        arm.release.set()  # the stuck call returns: its tick must not move the arm
        while ctl.loop.ticks < 10:
            threading.Event().wait(0.001)
        assert all(not any(lin) and not any(ang) for lin, ang in arm.twists[sent - 1:])
    finally:
        arm.release.set()
        ctl.stop()


def test_check_reports_a_control_thread_that_ended_quietly():
    fake, arm = FakeTime(), HangingArm()
    ctl = _threaded(arm, fake)
    ctl.start()
    while ctl.loop.ticks < 3:
        threading.Event().wait(0.001)
    ctl.loop._stop.set()  # the thread leaves its loop without an error (as if killed)
    ctl.loop._thread.join(2.0)
    assert "control thread ended" in ctl.check()
    ctl.stop()
    assert ctl.check() is None, "a controller stopped on purpose is not a fault"
