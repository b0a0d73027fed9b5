"""Hand samples read as they arrive, not at the next poll: the glove's receiver, timed sources, the device thread.

The glove test runs the real Rokoko receiver on a real UDP socket. The device thread
polls it at 0.1 Hz, so a sample reaching the slot within seconds came by the push path;
bounds are generous (they test the path taken, not its speed: ``typetele bench live``
measures that).
"""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from typetele.devices.hand_input import PushingInput
from typetele.devices.replay import ReplayInput
from typetele.devices.rokoko import RokokoReceiver, encode_packet
from typetele.devices.synthetic_hand import SyntheticHand
from typetele.teleop.live_devices import StreamingSyntheticHand
from typetele.teleop.slots import DeviceThread


def _studio_hands(flexion: float) -> dict[str, np.ndarray]:
    """Right-handed world keypoints of both hands in front of the actor, as Studio streams them."""
    return {side: SyntheticHand(side=side).keypoints(flexion) + np.array([0.3 * (2 * i - 1), 0.4, 1.1])
            for i, side in enumerate(("left", "right"))}


def _wait_for(predicate, timeout: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.002)
    return False


def test_a_glove_datagram_reaches_the_slot_without_waiting_for_the_next_poll():
    receiver = RokokoReceiver(port=0, stale_after_s=10.0)
    assert isinstance(receiver, PushingInput)
    woken = threading.Event()
    device = DeviceThread("hand", receiver.latest, rate_hz=0.1, wait=receiver.wait_new)
    device.on_sample = woken.set
    receiver.start()
    device.start()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        time.sleep(0.1)  # the thread has polled once (nothing yet) and now waits on the receiver
        assert device.slot.get() is None
        for n in (1, 2):
            sender.sendto(encode_packet(_studio_hands(0.2 * n)), ("127.0.0.1", receiver.port))
            assert _wait_for(lambda n=n: (s := device.slot.get()) is not None and s.seq == n), \
                f"datagram {n} did not reach the slot before a 10 s poll"
        assert woken.is_set(), "the slot's arrival called on_sample"
    finally:
        sender.close()
        stopped = device.stop()
        receiver.stop()
    assert stopped, "a thread waiting on its device still stops promptly"


def test_a_datagram_that_came_while_nobody_waited_wakes_the_next_wait():
    receiver = RokokoReceiver(port=0)
    assert receiver.wait_new(0.01) is False, "nothing has arrived"
    assert receiver.handle(encode_packet(_studio_hands(0.5))) is not None
    assert receiver.wait_new(30.0) is True, "the frame that came before the wait wakes it"
    assert receiver.wait_new(0.01) is False, "and only once"
    assert receiver.handle(b"\x00garbage") is None
    assert receiver.wait_new(0.01) is False, "a dropped datagram is no new frame"


def test_a_wait_that_raises_marks_the_device_dead():
    def wait(timeout_s: float) -> bool:
        raise OSError("glove receiver gone")

    device = DeviceThread("hand", lambda: None, rate_hz=100.0, wait=wait)
    device.start()
    assert _wait_for(lambda: not device.running)
    health = device.health()
    assert health.state == "dead" and "glove receiver gone" in (health.error or "")


def test_the_synthetic_glove_waits_for_its_next_sample():
    glove = StreamingSyntheticHand(rate_hz=50.0, clock=time.perf_counter)
    assert isinstance(glove, PushingInput)
    assert glove.wait_new(0.001) is False, "not streaming before start()"
    glove.start()
    first = glove.latest()
    assert first is not None
    assert glove.wait_new(0.0) is False, "the next sample is not due within no time"
    assert glove.wait_new(1.0) is True
    second = glove.latest()
    assert second is not None and second.timestamp == pytest.approx(first.timestamp + 0.02, abs=1e-9)


def test_a_replay_waits_for_its_next_recorded_sample_and_not_past_its_end():
    from typetele.devices.synthetic_hand import synthetic_stream

    frames = synthetic_stream(11, rate_hz=10)  # 0 .. 1 s
    replay = ReplayInput(frames, speed=10.0, clock=time.perf_counter)  # 0.1 s in all
    assert isinstance(replay, PushingInput)
    replay.start()
    np.testing.assert_allclose(replay.latest().tips, frames[0].tips)
    assert replay.wait_new(1.0) is True
    np.testing.assert_allclose(replay.latest().tips, frames[1].tips)
    time.sleep(0.15)
    assert replay.wait_new(0.01) is False, "the stream has ended"
    np.testing.assert_allclose(replay.latest().tips, frames[-1].tips)


def test_the_live_physics_serves_the_hands_between_its_steps_and_steps_as_before():
    from typetele.teleop.live_sim import LiveSim

    served, plain = LiveSim(None, camera=False), LiveSim(None, camera=False)
    calls: list[float] = []
    served.between_steps = lambda: calls.append(served.data.time)
    for sim in (served, plain):
        for _ in range(3):
            sim.advance(0.01)
    steps = round(0.01 / served.model.opt.timestep)
    assert steps > 1
    assert len(calls) == 3 * (steps - 1), "between every two steps of each advance, not after the last"
    assert len(set(calls)) == len(calls), "each call after another physics step"
    assert served.data.time == pytest.approx(plain.data.time) == pytest.approx(3 * steps * served.model.opt.timestep)
    np.testing.assert_array_equal(served.data.qpos, plain.data.qpos)
    assert served.steps == plain.steps == 3
    served.close()
    plain.close()


def test_the_studio_stand_in_streams_datagrams_the_receiver_reads_as_its_hands():
    """The bench's sender, a process of its own, over real UDP: each frame is the sweep's hands at its time."""
    import subprocess
    import sys

    from typetele.bench.studio_sender import flexion_at

    receiver = RokokoReceiver(port=0, stale_after_s=10.0)
    frames = []
    device = DeviceThread("hand", receiver.latest, rate_hz=1.0, wait=receiver.wait_new)
    device.on_sample = lambda: frames.append(device.slot.get().value)
    receiver.start()
    device.start()
    try:
        sender = subprocess.run([sys.executable, "-m", "typetele.bench.studio_sender", "--port", str(receiver.port),
                                 "--rate", "50", "--seconds", "1.0"], capture_output=True, text=True, timeout=60)
        assert sender.returncode == 0, sender.stderr
        assert _wait_for(lambda: receiver.counters().packets >= 45)
    finally:
        device.stop()
        receiver.stop()
    counters = receiver.counters()
    assert counters.frames == counters.packets and sum(counters.dropped.values()) == 0
    assert len(frames) >= 40, f"{len(frames)} of about 50 datagrams reached the slot"
    assert all(f.valid.all() for f in frames)
    hands = {s: SyntheticHand(side=s) for s in ("left", "right")}
    moved = max(float(np.abs(f.hand("right") - frames[0].hand("right")).max()) for f in frames)
    assert moved > 0.01, "the hands moved over the second"
    # every frame is one pose of the sweep: the flexion that best explains its right hand explains its left too
    from scipy.optimize import minimize_scalar

    for frame in frames[:: max(len(frames) // 8, 1)]:
        fit = minimize_scalar(lambda f, frame=frame: float(np.sum((frame.hand("right") - hands["right"].fingertips(f))
                                                                  ** 2)), bounds=(0.0, 1.0), method="bounded",
                              options={"xatol": 1e-10})
        np.testing.assert_allclose(frame.hand("right"), hands["right"].fingertips(fit.x), atol=1e-5)
        np.testing.assert_allclose(frame.hand("left"), hands["left"].fingertips(fit.x), atol=1e-5)
    assert 0.0 <= flexion_at(0.0, 3.0) < flexion_at(0.75, 3.0) < flexion_at(1.5, 3.0) == pytest.approx(1.0)


def test_a_live_session_maps_studio_datagrams_from_another_process():
    """``bench live --hand rokoko`` end to end, briefly: the real receiver, session and simulated robot."""
    from typetele.bench.live import run_live_bench

    figures = run_live_bench(seconds=1.0, modes=("none",), warmup_s=0.5, hand="rokoko", log=lambda text: None)
    assert "none.error" not in figures, figures.get("none.error")
    assert figures["hand"] == "rokoko"
    assert figures["none.samples_mapped"] >= 50, "the 100 Hz stream was mapped"
    assert 0.0 < figures["none.hand_latency_ms.p50"] <= figures["none.hand_latency_ms.max"]
