"""Session wiring on fake devices: commands, types, threads, watchdog, e-stop, recording, planning."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from typetele.devices.robot import Pose
from typetele.errors import TypeteleError
from typetele.retrieval.plan import build_plan
from typetele.teleop.session import SessionConfig


def test_commands_step_the_plan_and_switch_each_hands_type(make_session):
    session, fake, glove, _, _ = make_session()
    session.start()
    glove.flexion = 0.6
    session.run(max_ticks=5)
    assert session.types() == {"left": None, "right": "power_sphere_grasp"}
    assert session.mappers["right"].type_id == "power_sphere_grasp"
    assert not fake.hands["left"].commands, "a hand without a type is not commanded"
    before = fake.hands["right"].commands[-1]

    session.commands.push_text("next step")
    session.run(max_ticks=100)  # past the 0.5 s blend
    assert session.plan_runner.index == 1
    assert session.mappers["left"].type_id == session.mappers["right"].type_id == "tripod_pinch"
    assert fake.hands["left"].commands, "the left hand is driven once it has a type"
    assert not np.allclose(fake.hands["right"].commands[-1], before), "the right hand moved to the new type"

    session.commands.push_text("switch left to tip pinch")
    session.run(max_ticks=2)
    assert session.mappers["left"].type_id == "tip_pinch"
    assert session.mappers["right"].type_id == "tripod_pinch", "a one-hand switch leaves the other hand alone"
    session.commands.push_key("p")
    session.run(max_ticks=1)
    assert session.plan_runner.index == 0 and session.mappers["right"].type_id == "power_sphere_grasp"
    assert session.mappers["left"].type_id == "tip_pinch", "a hand idle in a step keeps its type"
    kinds = [e.kind for e in session.events]
    assert kinds.count("next") == 1 and kinds.count("switch") == 1 and kinds.count("previous") == 1
    session.stop()


def test_a_switch_blends_instead_of_jumping(make_session):
    session, fake, glove, _, _ = make_session(max_hand_joint_speed=1e3)
    session.start()
    glove.flexion = 0.5
    session.run(max_ticks=5)
    session.commands.push_text("switch right to tripod pinch")
    session.run(max_ticks=80)
    q = np.array(fake.hands["right"].commands[4:])
    jumps = np.abs(np.diff(q, axis=0)).max(axis=1)
    total = np.abs(q[-1] - q[0]).max()
    assert total > 0.2 and jumps.max() < 0.25 * total, "the new type is reached over several ticks"
    session.stop()


def test_unknown_commands_are_rejected_not_raised(make_session):
    session, *_ = make_session()
    session.start()
    assert session.commands.push_text("switch left to banana grip") is None
    assert "banana" in session.commands.rejected[-1].text
    session.commands.push_text("a new task for which there is no planner")
    session.run(max_ticks=1)
    rejected = [e for e in session.events if e.kind == "rejected"]
    assert len(rejected) == 1 and "planner" in rejected[0].message
    session.stop()


def test_a_slow_device_does_not_block_the_loop(make_session):
    session, fake, glove, _, _ = make_session(device_threads=True, target=Pose([0.6, 0.0, 0.3], [1, 0, 0, 0]))
    glove.block = threading.Event()  # the glove's read hangs
    session.start()
    try:
        ticks = session.run(max_ticks=200)
        assert ticks == 200
        assert glove.calls >= 1, "the glove thread is inside its read"
        assert {h.name: h.state for h in session.health()}["hand"] == "waiting"
        assert session.wrist_device.slot.get() is not None, "the wrist thread kept delivering"
        assert any(np.any(t) for t in fake.arms["right"].sent), "the arms followed the wrists"
    finally:
        glove.block.set()
        session.stop()


def test_a_dead_wrist_is_reported_and_the_watchdog_stops_the_arm_smoothly(make_session):
    session, fake, _, wrists, _ = make_session(target=Pose([1.0, 0.0, 0.3], [1, 0, 0, 0]))
    wrists.die_at = 1.0
    session.start()
    session.run(duration_s=3.0)
    lost = [e for e in session.events if e.kind == "device_lost"]
    assert lost and "wrist" in lost[0].message and "ConnectionError" in lost[0].message
    assert lost[0].time == pytest.approx(1.0, abs=0.02)
    speed = np.array([np.linalg.norm(t[:3]) for t in fake.arms["right"].sent])
    at_death = speed[round(1.0 * session.config.rate_hz)]
    assert at_death > 0.15, "the arm was cruising when the wrist died"
    after = speed[round(1.3 * session.config.rate_hz):]
    assert after[-1] == 0.0, "the arm came to rest"
    dv = np.abs(np.diff(speed[round(1.0 * session.config.rate_hz):]))
    limit = session.config.arm.translation.max_accel / session.config.rate_hz
    assert dv.max() <= 1.5 * limit, "it decelerated at the profile's rate, no jump to zero"
    session.stop()


def test_stop_engages_the_emergency_stop_at_once_and_resume_releases_it(make_session):
    session, fake, glove, _, _ = make_session(target=Pose([1.0, 0.0, 0.3], [1, 0, 0, 0]))
    session.start()
    glove.flexion = 0.3
    session.run(duration_s=1.0)
    assert np.linalg.norm(fake.arms["right"].sent[-1]) > 0.1
    held = fake.hands["right"].q.copy()
    session.commands.push_text("emergency stop")
    glove.flexion = 0.9
    session.run(max_ticks=20)
    assert session.estop.engaged
    assert not np.any(fake.arms["right"].sent[-20]), "zero twist from the first tick"
    assert np.allclose(fake.hands["right"].q, held), "the hand holds its posture"
    session.commands.push_text("resume")
    session.run(max_ticks=50)
    assert not session.estop.engaged and np.linalg.norm(fake.arms["right"].sent[-1]) > 0
    assert not np.allclose(fake.hands["right"].q, held)
    session.stop()
    assert not np.any(fake.arms["right"].sent[-1]), "stop leaves the arms with zero twist"


def test_recording_commands_reach_the_recorder(make_session):
    session, fake, _glove, _, box = make_session()
    recorder = box["recorder"]
    session.start()
    session.run(max_ticks=3)
    assert recorder.calls == [] and recorder.frames == []
    session.commands.push_text("start recording")
    session.run(max_ticks=10)
    session.commands.push_key("r")  # toggles it off
    session.run(max_ticks=5)
    assert recorder.calls == ["start", "end"]
    assert len(recorder.frames) == 10
    _t, state, action, types = recorder.frames[-1]
    assert state.shape == action.shape == (44,)
    assert types == (None, "power_sphere_grasp")
    assert np.allclose(state[6:9], fake.arms["right"].pose.pos, atol=1e-6)
    session.commands.push_text("record")
    session.run(max_ticks=2)
    session.stop(keep_recording=False)
    assert recorder.calls == ["start", "end", "start", "discard"]


def test_a_new_task_is_planned_off_the_loop(make_session, library):
    release = threading.Event()

    def planner(text):
        release.wait(10)
        return build_plan(text, "test", [("hold it", "tip_pinch", None)], library)

    session, *_ = make_session(planner=planner)
    session.start()
    session.commands.push_text("pick up the coin")
    assert session.run(max_ticks=50) == 50, "the loop runs while the planner works"
    assert session.plan_runner.plan.command == "test task"
    release.set()
    session._planning.join(5)
    session.run(max_ticks=1)
    assert session.plan_runner.plan.command.lower() == "pick up the coin"
    assert session.mappers["left"].type_id == "tip_pinch"
    session.stop()


def test_config_refuses_an_arm_thread_on_simulated_time():
    with pytest.raises(TypeteleError, match="arm_thread"):
        SessionConfig(arm_thread=True, realtime=False)
    with pytest.raises(TypeteleError, match="rate_hz"):
        SessionConfig.simulated(rate_hz=0)


def test_a_recorder_for_hands_the_recording_cannot_hold_is_refused(library, calibration, fake_inputs):
    """Shadow hands (24 joints) in a real simulated rig: a session that would record them stops before it runs."""
    from typetele.teleop.rig import SimRig
    from typetele.teleop.session import Session, type_mappers

    sim = SimRig(camera=False, hand="shadow")
    try:
        rig = sim.rig
        built: list[object] = []
        glove, wrists = fake_inputs(rig.clock)
        kwargs = dict(rig=rig, hand_input=glove, wrist_input=wrists,
                      mappers=type_mappers(library, calibration, clock=rig.clock, hand="shadow"),
                      plan=build_plan("test task", "test", (("grasp", None, "power_sphere_grasp"),), library),
                      library=library)
        with pytest.raises(TypeteleError, match=r"left hand has 24 joints, but a recording holds 16 a hand"):
            Session(SessionConfig.simulated(), recorder=lambda sources: built.append(sources), **kwargs)
        assert built == []  # refused before a recorder was made
        Session(SessionConfig.simulated(), **kwargs)  # without a recorder the same hands run
    finally:
        sim.close()
