"""Arm faults through a real session on the simulated rig (MuJoCo physics, the real SimArm drivers).

The driver faults are injected by :class:`typetele.bench.faults.FaultyArm` around the real
simulated arm: no real arm can lose its link here.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest

from typetele.bench.faults import FaultyArm, sim_session
from typetele.control.arm_controller import ArmControlConfig
from typetele.core.pose import Pose
from typetele.errors import TypeteleError
from typetele.sim.workspace import table_workspace, table_workspaces
from typetele.teleop.rig import SimRig
from typetele.teleop.session import SessionConfig


@pytest.fixture
def sim():
    rig = SimRig(None, camera=False)
    yield rig
    rig.close()


def _palm(sim, side="right"):
    return sim.rig.world_T_palm(side).pos.copy()


def _travel(track):
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(track), axis=0), axis=1)))


def test_a_control_step_that_raises_stops_the_arm_and_the_session_reports_it(sim, library):
    arm = FaultyArm(sim.world.arms["right"])
    session, _ = sim_session(sim, config=SessionConfig.simulated(), arms={"right": arm}, library=library)
    session.start()
    session.run(duration_s=1.0)
    before = _palm(sim)
    session.run(max_ticks=10)
    assert np.linalg.norm(_palm(sim) - before) / 0.1 > 0.15, "the arm was cruising"
    arm.fail_after = arm.reads
    track = [_palm(sim)]
    session.run(duration_s=1.0, until=lambda s: track.append(_palm(sim)) and False)
    assert _travel(track) < 0.006, "the arm stopped at once (it ran on for 22 cm before)"
    assert np.linalg.norm(track[-1] - track[-10]) < 2e-4, "and is at rest"
    faults = [e for e in session.events if e.kind == "arm_fault"]
    assert len(faults) == 1 and "right arm" in faults[0].message and "ConnectionError" in faults[0].message
    assert session.estop.engaged and arm.stopped_at is not None
    health = {h.name: h for h in session.health()}
    assert health["right arm"].state == "dead" and "ConnectionError" in health["right arm"].error
    assert health["left arm"].state == "ok" and session.status()["arm_faults"]["right"]
    session.commands.push_text("resume")
    session.run(max_ticks=1)
    assert session.estop.engaged, "resume cannot release a halted arm"
    assert "cannot resume" in [e for e in session.events if e.kind == "rejected"][-1].message
    session.stop()


def _realtime_session(sim, library, arm, *, stall_after=2.0, offset=(0.25, 0.0, 0.1)):
    """The arms on their control threads, on wall time. A loaded test machine can starve a thread for
    ~0.2 s, so tests that are not about stalls give the stall check a wide limit."""
    config = SessionConfig(device_threads=False, arm=ArmControlConfig(stall_after=stall_after))
    return sim_session(sim, config=config, arms={"right": arm}, library=library, offset=offset)


def test_a_dead_control_thread_stops_its_arm_at_once(sim, library):
    arm = FaultyArm(sim.world.arms["right"])
    session, _ = _realtime_session(sim, library, arm)
    session.start()
    try:
        session.run(duration_s=1.0)
        arm.fail_after = arm.reads
        track = []
        session.run(duration_s=1.0, until=lambda s: track.append((time.perf_counter(), _palm(sim))) and False)
    finally:
        with pytest.raises(TypeteleError, match="ConnectionError"):
            session.stop()  # the thread's error surfaces again at stop
    assert not session.arms["right"].loop.running
    after = [p for t, p in track if t >= arm.fault_at]
    assert _travel(after) < 0.01, "the dead thread's handler stopped the arm"
    assert arm.stopped_at - arm.fault_at < 0.05
    assert any(e.kind == "arm_fault" and "right arm control failed" in e.message for e in session.events)
    assert session.estop.engaged


def test_a_stalled_control_thread_is_caught_by_the_session(sim, library):
    arm = FaultyArm(sim.world.arms["right"], mode="block")
    session, inputs = _realtime_session(sim, library, arm, stall_after=0.4, offset=(0.3, 0.0, 0.1))
    session.start()
    try:
        session.run(duration_s=0.5)
        arm.fail_after = arm.reads  # the next pose read never returns
        track = []
        session.run(duration_s=1.5, until=lambda s: track.append((time.perf_counter(), _palm(sim))) and False)
        faults = [e for e in session.events if e.kind == "arm_fault"]
        assert len(faults) == 1 and "stalled" in faults[0].message
        limit = session.config.arm.stall_after
        # the stall counts from the last tick's start, which precedes the blocked read by that tick's own work
        # (tens of ms on a busy machine)
        assert limit - 0.05 <= arm.stopped_at - arm.fault_at < limit + 0.2
        after = [p for t, p in track if t >= arm.fault_at]
        assert _travel(after) < 0.2 * (limit + 0.2) + 0.01, "stopped within the stall limit, not run away"
        assert np.linalg.norm(after[-1] - after[-20]) < 2e-4, "at rest"
        assert np.linalg.norm(after[-1] - inputs.wrists["right"].pos) > 0.05, "short of the target: halted"
    finally:
        arm.release()
        session.stop()


def test_a_control_thread_that_ends_quietly_is_caught_by_the_session(sim, library):
    session, _ = _realtime_session(sim, library, sim.world.arms["right"])
    session.start()
    try:
        session.run(duration_s=0.5)
        session.arms["left"].loop._stop.set()  # the loop ends without its handler running
        session.run(duration_s=0.2)
        faults = [e for e in session.events if e.kind == "arm_fault"]
        assert faults and "left arm control thread ended" in faults[0].message
        assert session.estop.engaged and {h.name: h.state for h in session.health()}["left arm"] == "dead"
    finally:
        session.stop()


def test_sessions_on_the_simulated_rig_clamp_targets_into_the_table_box(sim, library):
    session, inputs = sim_session(sim, config=SessionConfig.simulated(), library=library)
    assert sim.rig.workspace == table_workspaces()
    for side in ("left", "right"):
        box = table_workspace(side)
        assert session.arms[side].config.workspace == box
        assert np.all(box.lower < sim.rig.world_T_base[side].inverse().compose(sim.rig.world_T_palm(side)).pos)
    start = sim.rig.world_T_palm("left")
    inputs.wrists["left"] = Pose(start.pos + np.array([0.0, 0.0, -1.0]), start.quat)  # 72 cm below the table top
    session.start()
    session.run(duration_s=0.5)
    target = session.arms["left"].target
    box = table_workspace("left")
    assert target.pos[2] == pytest.approx(box.lower[2]), "clamped onto the box's floor above the table"
    session.stop()
    assert not [e for e in session.events if e.kind == "workspace"], "the rig's own box, no fallback"


def test_a_rig_without_a_box_gets_the_table_box_and_says_so(make_session):
    session, *_ = make_session()
    assert session.arms["right"].config.workspace == table_workspace("right")
    assert [e for e in session.events if e.kind == "workspace"]


def test_non_finite_wrist_input_is_rejected_reported_and_recovered_from(make_session):
    session, fake, _glove, wrists, _ = make_session(target=Pose([0.6, 0.0, 0.3], [1, 0, 0, 0]))
    good = wrists.target
    session.start()
    session.run(duration_s=0.5)
    wrists.target = SimpleNamespace(pos=np.array([np.nan, 0.0, 0.3]), quat=np.array([1.0, 0, 0, 0]))
    session.run(duration_s=1.0)
    wrists.target = SimpleNamespace(pos=np.array([0.5, 0.0, 0.3]), quat=np.zeros(4))
    session.run(duration_s=0.5)
    sent = np.array(fake.arms["right"].sent)
    assert np.isfinite(sent).all(), "no non-finite twist reached a driver"
    assert not np.any(sent[-1]), "no valid input: the watchdog brought the arm to rest"
    assert session.arms["right"].rejected_targets > 100 and session.status()["rejected_targets"]["right"] > 100
    wrists.target = good
    session.run(duration_s=2.0)
    assert np.linalg.norm(fake.arms["right"].pose.pos - good.pos) < 2e-3, "valid targets are followed again"
    messages = [e.message for e in session.events if e.kind == "arm_input" and e.message.startswith("right")]
    assert "rejected a target" in messages[0] and "not finite" in messages[0]
    assert any("zero" in m for m in messages) and "valid targets again" in messages[-1]
    assert len(messages) < 10, "reported, not flooded"
    session.stop()


def test_a_wrist_pose_that_overflows_in_the_frame_change_is_rejected(make_session):
    session, fake, _glove, wrists, _ = make_session()
    session.start()
    session.run(max_ticks=5)
    huge = Pose([1.7e308, 0.0, 0.3], [1, 0, 0, 0])  # finite, but its world -> base transform is not
    session.wrist_mapping = type(session.wrist_mapping)(
        {s: Pose([-1.7e308, 0.0, 0.0], [1, 0, 0, 0]) for s in ("left", "right")})
    wrists.target = huge
    session.run(max_ticks=20)
    assert session.arms["right"].rejected_targets >= 1 and "not finite" in session.arms["right"].last_rejection
    assert np.isfinite(np.array(fake.arms["right"].sent)).all()
    session.stop()


def test_hands_hold_while_the_arms_are_halted(sim, library):
    arm = FaultyArm(sim.world.arms["right"])
    session, inputs = sim_session(sim, config=SessionConfig.simulated(), arms={"right": arm}, library=library)
    session.start()
    session.run(duration_s=0.5)
    arm.fail_after = arm.reads
    session.run(max_ticks=3)
    held = session.rig.hands["right"].read_joints().copy()
    inputs.flexion = 0.9
    session.run(duration_s=0.3)
    assert np.allclose(session.rig.hands["right"].read_joints(), held, atol=0.05)
    session.stop()


def test_the_fault_injector_refuses_unknown_modes():
    with pytest.raises(TypeteleError, match="fault mode"):
        FaultyArm(SimpleNamespace(), mode="explode")


def test_a_real_rigs_box_comes_from_its_rig_file_and_bounds_the_session(sim, library):
    import dataclasses
    from pathlib import Path

    from typetele.devices.rig_file import load_rig
    from typetele.teleop.hardware_rig import HardwareRig

    spec = load_rig(Path(__file__).resolve().parents[2] / "examples" / "rig.toml")
    hardware = HardwareRig(spec)  # not started: no devices here
    assert set(hardware.workspace) == {"left", "right"}
    assert hardware.workspace["left"] == spec.arms["left"].workspace
    sim.rig = dataclasses.replace(sim.rig, workspace=hardware.workspace)  # the simulated arms, the rig file's box
    session, _ = sim_session(sim, config=SessionConfig.simulated(), library=library)
    assert session.arms["left"].config.workspace == spec.arms["left"].workspace
    session.start()
    session.run(max_ticks=2)
    assert spec.arms["right"].workspace.contains(session.arms["right"].target.pos)
    session.stop()


def test_a_halted_controller_calls_kinova_stop_before_the_bridge_watchdog():
    """The Kortex bridge in its ``--fake`` mode (the Kortex test double): no arm or kortex_api runs here."""
    from typetele.control.arm_controller import ArmController
    from typetele.devices.kinova.client import KinovaArm

    kinova = KinovaArm.spawn("127.0.0.1", fake=True, watchdog_s=1.0)
    try:
        arm = FaultyArm(kinova)
        controller = ArmController(arm, ArmControlConfig(rate_hz=50.0, stale_after=1.0))
        start = kinova.read_pose()
        controller.set_target(Pose(start.pos + np.array([0.05, 0.0, 0.0]), start.quat))
        for _ in range(10):
            controller.tick()
            time.sleep(0.02)
        assert kinova.status()["moving"]
        arm.fail_after = arm.reads
        with pytest.raises(ConnectionError):
            controller.tick()
        status = kinova.status()
        assert not status["moving"] and status["last_stop_reason"] == "client asked", "Stop(), not the watchdog"
        assert controller.fault and "ConnectionError" in controller.fault
    finally:
        kinova.close()
