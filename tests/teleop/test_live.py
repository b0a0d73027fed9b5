"""The live session behind ``typetele teleop``: real time, real devices and threads, the real simulated robot.

The checks of :func:`prepare` and the event-driven hand path use the fake rig of
``conftest.py`` (in-memory arms and hands, a test double where the point is the
session's logic); every run of :func:`run_live` drives the real MuJoCo scene, the
real recorder and a real zarr store.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from typetele.devices.robot import Pose
from typetele.errors import TypeteleError
from typetele.teleop.live import LiveConfig, LiveSession, prepare, run_live
from typetele.teleop.session import SessionConfig, type_mappers

FAST = {"console": False, "scene": "none", "width": 160, "height": 120}
SRC = str(Path(__file__).resolve().parents[2] / "src")


def _commands(tmp_path: Path, *lines: str) -> Path:
    path = tmp_path / "commands.txt"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# ---------------------------------------------------------------------- checks before anything loads
@pytest.mark.parametrize("options, message", [
    ({"type_left": "tip_pinh"}, r"unknown type id for --type-left 'tip_pinh'\. Did you mean 'tip_pinch'"),
    ({"calibration": Path("no/such/calib.json")}, "--calibration: the file 'no/such/calib.json' does not exist"),
    ({"hand": "rokoko"}, "--hand rokoko needs --calibration FILE"),
    ({"hand": "glove"}, "unknown --hand device 'glove'"),
    ({"wrist": "replay"}, "--wrist replay needs a stream file"),
    ({"wrist": "replay:nope.jsonl"}, "the stream file 'nope.jsonl' does not exist"),
    ({"robot": "kinova"}, "unknown --robot 'kinova'"),
    ({"scene": "kitchen"}, "unknown --scene 'kitchen'"),
    ({"duration_s": 0.0}, "--duration must be > 0"),
    ({"console_port": 70000}, "--console-port must be a TCP port"),
])
def test_bad_options_fail_in_prepare_with_one_clear_line(options, message):
    with pytest.raises(TypeteleError, match=message) as info:
        prepare(LiveConfig(**options))
    assert "\n" not in str(info.value)


def test_a_command_file_with_a_bad_line_fails_before_the_session(tmp_path):
    path = _commands(tmp_path, "1 next step", "2 switch right to banana grip")
    with pytest.raises(TypeteleError, match=r"commands\.txt:2: 'switch right to banana grip' is not a command"):
        prepare(LiveConfig(commands=path))


def test_a_busy_console_port_fails_before_the_session():
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        with pytest.raises(TypeteleError, match="pick another port with --console-port"):
            prepare(LiveConfig(console_port=busy.getsockname()[1]))


def test_the_viewer_without_a_display_is_refused(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(TypeteleError, match=r"needs a desktop display.*--console"):
        prepare(LiveConfig(viewer=True))


def test_voice_without_its_pieces_names_what_is_missing():
    """Here sounddevice or PortAudio or a microphone is missing; the error says which."""
    try:
        import sounddevice as sd

        sd.query_devices(kind="input")
        pytest.skip("this machine has a microphone")
    except ImportError:
        expected = "sounddevice package and the PortAudio library"
    except OSError:
        expected = "PortAudio"
    except Exception:
        expected = "no microphone"
    with pytest.raises(TypeteleError, match=expected):
        prepare(LiveConfig(voice=True))


def test_a_task_name_picks_its_scene_and_retrieves_from_its_description():
    from typetele.sim.tasks import make_task

    prepared = prepare(LiveConfig(task="kettle", console=False))
    assert prepared.scene == "kettle" and prepared.task_command == make_task("kettle").description
    assert prepare(LiveConfig(task="wipe the table", console=False)).scene == "pick_place"


# ---------------------------------------------------------------------- the hand path
def _live_session(make_session, library, calibration):
    """A LiveSession on the fake rig, glove and wrists of ``conftest.make_session``."""
    from typetele.retrieval.plan import build_plan

    _, fake, glove, wrists, _ = make_session()
    plan = build_plan("t", "t", [("grasp", "power_sphere_grasp", "power_sphere_grasp")], library)
    session = LiveSession(SessionConfig.simulated(), rig=fake.rig, hand_input=glove, wrist_input=wrists,
                          mappers=type_mappers(library, calibration, clock=fake.clock), plan=plan, library=library,
                          clock=fake.clock)
    return session, fake, glove


def test_a_hand_sample_is_mapped_and_sent_the_moment_it_arrives(make_session, library, calibration):
    session, fake, glove = _live_session(make_session, library, calibration)
    session.start()
    glove.flexion = 0.7
    assert session.hand_device.poll(), "a new sample went into the slot"
    assert session._wake.is_set(), "the slot's arrival woke the loop"
    assert session.update_hands() is True
    assert len(fake.hands["right"].commands) == 1 and session.frames_mapped == 1
    assert list(session.hand_latency_s) == [0.0], "stamped on the session clock: no time passed"
    assert session.update_hands() is False, "the same sample is not mapped twice"
    assert session.frames_mapped == 1 and len(session.hand_latency_s) == 1
    assert len(fake.hands["right"].commands) == 2, "the controller still ticks towards its target"
    session.stop()


def test_a_sample_that_arrives_during_the_physics_is_mapped_between_its_steps(make_session, library, calibration):
    session, fake, glove = _live_session(make_session, library, calibration)
    session.start()
    session.serve_hand_sample()
    assert session.frames_mapped == 0, "no sample, nothing mapped"
    glove.flexion = 0.6
    assert session.hand_device.poll()
    session.serve_hand_sample()  # what LiveSim.advance calls between two physics steps
    assert session.frames_mapped == 1 and len(fake.hands["right"].commands) == 1
    assert not session._wake.is_set(), "the wake is taken: the loop does not map it again"
    session.serve_hand_sample()
    assert session.frames_mapped == 1
    glove.flexion = 0.3
    fake.clock.t += 0.01
    assert session.hand_device.poll()
    session.request_end("test")
    session.serve_hand_sample()
    assert session.frames_mapped == 1, "once the end is asked for, the loop's last tick does the rest"
    assert session._wake.is_set(), "and the end's wake is left for the loop"
    session.stop()


def test_stop_ends_the_session_with_the_arms_stopped(make_session, library, calibration):
    session, fake, _ = _live_session(make_session, library, calibration)
    session.start()
    session.commands.push_text("stop")
    session.step()
    assert session.end_requested.is_set() and session.estop.engaged
    assert "stop" in session.end_reason
    session.stop()
    assert not np.any(fake.arms["right"].sent[-1])


# ---------------------------------------------------------------------- whole sessions on the simulated robot
def test_a_command_file_drives_a_live_session_and_what_it_records(tmp_path):
    from typetele.record.reader import DatasetReader

    commands = _commands(tmp_path, "0.3 switch right to tip pinch", "0.5 start recording", "2.0 stop recording",
                         "2.2 start recording", "2.8 discard", "3.0 next step", "3.2 switch left to hook grasp")
    prepared = prepare(LiveConfig(duration_s=4.0, commands=commands, record=tmp_path / "rec", **FAST))
    seen: dict[str, LiveSession] = {}
    summary = run_live(prepared, log=lambda text: None, on_start=lambda s, c: seen.setdefault("s", s))
    assert "right: power_sphere_grasp -> tip_pinch (switch right to tip pinch)" in summary.type_changes
    assert "left: power_sphere_grasp -> hook_grasp (switch left to hook grasp)" in summary.type_changes
    assert summary.episodes_recorded == 1 and summary.console_url is None
    assert summary.end_reason == "duration reached" and 3.9 < summary.duration_s < 5.0
    assert summary.frames_mapped > 0 and summary.hand_rate_hz > 0
    times = {line.split(": ", 1)[1].split(":")[0]: float(line.split()[0]) for line in summary.events
             if line.split()[2] == "switch:"}
    assert times["'switch right to tip pinch'"] >= 0.3, "said at its time, not before"
    assert any("recording discarded" in line for line in summary.events)
    reader = DatasetReader(tmp_path / "rec" / "dataset.zarr")
    assert reader.num_episodes == 1 and reader.num_frames >= 2
    episode = reader.episode(0)
    assert {t for _, t in episode.types()} == {"tip_pinch"}, "recorded after the switch"
    session = seen["s"]
    assert all(not np.any(arm._twist) for arm in session.rig.arms.values()), "the arms were left with zero twist"


def test_stop_from_the_command_file_ends_the_session_and_keeps_the_recording(tmp_path):
    from typetele.record.reader import DatasetReader

    commands = _commands(tmp_path, "0.2 start recording", "1.5 stop")
    prepared = prepare(LiveConfig(duration_s=60.0, commands=commands, record=tmp_path / "rec", **FAST))
    seen: dict[str, LiveSession] = {}
    summary = run_live(prepared, log=lambda text: None, on_start=lambda s, c: seen.setdefault("s", s))
    assert "stop" in summary.end_reason and summary.duration_s < 10
    assert summary.episodes_recorded == 1, "the open episode was committed, not lost"
    assert DatasetReader(tmp_path / "rec" / "dataset.zarr").num_episodes == 1
    session = seen["s"]
    assert session.estop.engaged
    for side, arm in session.rig.arms.items():
        assert not np.any(arm._twist), f"the {side} arm was left with zero twist"


def test_replayed_streams_drive_the_session_until_they_end(tmp_path):
    from typetele.devices.replay import write_stream
    from typetele.devices.synthetic_hand import SyntheticHand, synthetic_stream
    from typetele.devices.wrist_input import WristFrame, write_wrist_stream
    from typetele.mapping.calibration import Calibration, HandCalibration

    hands = {s: SyntheticHand(side=s) for s in ("left", "right")}
    calibration = Calibration(operator="replayed", hands={
        s: HandCalibration(stretch=h.fingertips(0.0), contract=h.fingertips(1.0)) for s, h in hands.items()})
    calibration.save(tmp_path / "calib.json")
    write_stream(tmp_path / "hand.jsonl", synthetic_stream(150, rate_hz=100.0))
    from typetele.sim.constants import PALM_START_POS

    wrists = [WristFrame(Pose(PALM_START_POS["left"] + [0.02 * k / 30, 0, 0], [1, 0, 0, 0]),
                         Pose(PALM_START_POS["right"], [1, 0, 0, 0]), timestamp=k / 30) for k in range(45)]
    write_wrist_stream(tmp_path / "wrist.jsonl", wrists)
    prepared = prepare(LiveConfig(hand=f"replay:{tmp_path / 'hand.jsonl'}", wrist=f"replay:{tmp_path / 'wrist.jsonl'}",
                                  calibration=tmp_path / "calib.json", type_right="tip_pinch", **FAST))
    assert prepared.duration_s == pytest.approx(1.49 + 0.5, abs=0.02), "ends with the longer stream"
    summary = run_live(prepared, log=lambda text: None)
    assert summary.end_reason == "duration reached"
    assert 0 < summary.frames_mapped <= 150, "each replayed sample mapped at most once"


def test_a_dead_glove_is_reported_and_the_session_still_ends_cleanly(monkeypatch):
    from typetele.teleop import live_devices

    class DyingGlove(live_devices.StreamingSyntheticHand):
        def latest(self):
            frame = super().latest()
            if self._frames > 20:
                raise ConnectionError("glove unplugged")
            return frame

    monkeypatch.setattr(live_devices, "StreamingSyntheticHand", DyingGlove)
    summary = run_live(prepare(LiveConfig(duration_s=1.5, **FAST)), log=lambda text: None)
    assert any("hand: ok -> dead (ConnectionError: glove unplugged)" in line for line in summary.events)
    assert summary.end_reason == "duration reached" and summary.frames_mapped <= 21


@pytest.mark.slow
def test_ctrl_c_ends_a_teleop_process_cleanly_and_keeps_the_recording(tmp_path):
    from typetele.record.reader import DatasetReader

    commands = _commands(tmp_path, "0.2 start recording")
    env = {**os.environ, "PYTHONPATH": SRC, "MUJOCO_GL": "egl"}
    process = subprocess.Popen(
        [sys.executable, "-m", "typetele.cli.main", "teleop", "--no-console", "--scene", "none", "--width", "160",
         "--height", "120", "--duration", "120", "--commands", str(commands), "--record", str(tmp_path / "rec"),
         "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    lines: list[str] = []
    started = threading.Event()

    def read_stderr() -> None:
        assert process.stderr is not None
        for line in process.stderr:
            lines.append(line)
            if "recording started" in line:
                started.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        assert started.wait(120), "".join(lines)
        time.sleep(1.0)
        process.send_signal(signal.SIGINT)
        out, _ = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, "".join(lines)
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["end_reason"] == "Ctrl-C" and summary["episodes_recorded"] == 1
    assert set(summary) >= {"frames_mapped", "hand_rate_hz", "type_changes", "episodes_recorded", "console_url",
                            "events"}
    assert DatasetReader(tmp_path / "rec" / "dataset.zarr").num_episodes == 1
