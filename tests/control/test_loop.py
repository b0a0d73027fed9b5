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
