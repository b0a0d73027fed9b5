"""The operator console's own logic on a live session of the real simulated robot (no browser: its callbacks
and the state it sends; ``test_console_browser.py`` drives the page in Chromium)."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from typetele.teleop.live import LiveConfig, prepare, run_live
from typetele.viewer.console import colored_cloud, health_markdown, plan_markdown, recording_markdown


def _start_session(config: LiveConfig) -> tuple[dict, threading.Thread]:
    """A live session with its console on a thread: ``box`` gets its session, console and (at the end) summary."""
    box: dict = {}
    ready = threading.Event()

    def on_start(session, console):
        box["session"], box["console"] = session, console
        ready.set()

    prepared = prepare(config)
    thread = threading.Thread(target=lambda: box.setdefault("summary", run_live(
        prepared, log=lambda text: None, on_start=on_start)), daemon=True)
    thread.start()
    assert ready.wait(180), "the session did not start"
    return box, thread


@pytest.fixture(scope="module")
def running():
    """A live session with its console (on a free port) for the whole module; ended at teardown."""
    box, thread = _start_session(LiveConfig(console_port=0, scene="pick_place", width=320, height=240))
    yield box
    box["session"].request_end("test teardown")
    thread.join(60)


def _until(condition, timeout_s=30.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_the_url_is_loopback_with_a_token(running):
    console = running["console"]
    assert console.url.startswith(f"http://127.0.0.1:{console.port}/?token=") and len(console.token) >= 16


def test_buttons_go_through_the_sessions_command_queue(running):
    session, console = running["session"], running["console"]
    console.switch("right", "tip_pinch")
    assert _until(lambda: session.types()["right"] == "tip_pinch")
    assert session.mappers["right"].type_id == "tip_pinch", "the mapper itself switched"
    console.switch("left", "bimanual_squeeze")
    assert _until(lambda: session.types() == {"left": "bimanual_squeeze", "right": "bimanual_squeeze"}), \
        "a bimanual type takes both hands"
    console.say("switch right to tripod pinch")
    assert _until(lambda: session.types()["right"] == "tripod_pinch")
    console.say("switch right to a banana grip")
    assert _until(lambda: any(e.kind == "rejected" and "banana" in e.message for e in session.events))


def test_the_estop_engages_at_once_and_resume_releases_it(running):
    session, console = running["session"], running["console"]
    console.estop()
    assert session.estop.engaged, "engaged on the console's thread, not at the next tick"
    assert _until(lambda: all(not np.any(arm.last_twist) for arm in session.arms.values()))
    assert _until(lambda: any(e.kind == "estop" and "console" in e.message for e in session.events))
    console.say("resume")
    assert _until(lambda: not session.estop.engaged)


def test_the_page_state_follows_the_session(running):
    session, console = running["session"], running["console"]
    assert _until(lambda: console.update_rate_hz() > 0 and len(console.update_times) > 20)
    assert console.error is None
    console.say("switch right to power disk grasp")
    assert _until(lambda: "Power Disk Grasp" in console.page().get("right.type", ""))
    sample = session.hand_device.slot.get()
    assert _until(lambda: len(console.page().get("right.ratios", [])) == 5)
    shown = np.array(console.page()["right.ratios"])
    assert np.all((shown >= 0) & (shown <= 1)) and sample is not None
    assert _until(lambda: all(t in session.library for t in console.page().get("right.buttons", ["-"])))
    labels = console.page()["right.buttons"]
    assert "power_disk_grasp" not in labels and len(set(labels)) == len(labels), "the others, each once"
    assert _until(lambda: "camera" in console.page().get("health", "") and "hand" in console.page()["health"])
    assert _until(lambda: console.page().get("cloud_points", 0) > 100), "the camera's points reached the scene"
    page = console.page()
    assert page["cloud_finite"] and page["cloud_top_z"] < 2.0


def test_the_page_is_served_by_a_process_of_its_own(running):
    """The page's serving never holds this process's interpreter lock: its server runs in a child."""
    import os

    console = running["console"]
    assert console._process.poll() is None and console._process.pid != os.getpid()
    assert console.page()["clients"] == console.clients == 0


def test_end_session_ends_the_run(running):
    console = running["console"]
    console.end_session()
    assert _until(lambda: "summary" in running, 30)
    assert running["summary"].end_reason == "console: End session"
    assert running["summary"].console_url == console.url


@pytest.mark.parametrize("signal_name", ["SIGKILL", "SIGSTOP"])
def test_a_dead_or_hung_page_process_never_holds_up_the_session(signal_name):
    """SIGKILL the page's process mid-session (a clear notice), or freeze it with SIGSTOP: the control loop goes on,
    and the session still ends cleanly (a page process that stopped reading is terminated, then killed)."""
    import os
    import signal

    box, thread = _start_session(LiveConfig(console_port=0, scene="none", width=160, height=120))
    session, console = box["session"], box["console"]
    process = console._process
    try:
        os.kill(process.pid, getattr(signal, signal_name))
        if signal_name == "SIGKILL":
            assert _until(lambda: any(e.kind == "console" and "page process ended" in e.message
                                      for e in session.events)), [e.message for e in session.events]
            assert console.error is not None
        ticks = len(session.tick_start)
        assert _until(lambda: len(session.tick_start) > ticks + 20), "the control loop goes on"
    finally:
        session.request_end("test: after the page died")
        thread.join(60)
    assert box["summary"].end_reason == "test: after the page died"
    assert process.poll() is not None, "the page's process is gone"


# ---------------------------------------------------------------------- the panels' text
def test_plan_markdown_marks_the_current_step():
    steps = [SimpleNamespace(description="grasp the pan", left=None, right="curved_handle_grasp"),
             SimpleNamespace(description="pour", left="tip_pinch", right="curved_handle_grasp")]
    text = plan_markdown(SimpleNamespace(command="pour the sauce", steps=steps), 1)
    lines = text.split("  \n")
    assert lines[0] == "**pour the sauce**"
    assert lines[3].startswith("**&#9654; 2. pour") and not lines[2].startswith("**")


def test_health_and_recording_text():
    health = [SimpleNamespace(name="hand", state="ok", age_s=0.004, error=None),
              SimpleNamespace(name="wrist", state="dead", age_s=1.5, error="ConnectionError: gone")]
    text = health_markdown(health, {"hand": 99.6})
    assert "**hand** ok: 100 Hz, age 4 ms" in text and "dead (ConnectionError: gone)" in text
    assert "recording** for 2.5 s; 3 episode(s)" in recording_markdown(True, 3, 2.5, True)
    assert "--record" in recording_markdown(False, 0, None, False)


def test_the_point_cloud_keeps_each_points_colour():
    from typetele.devices.robot import CameraIntrinsics, Pose, RGBDFrame

    depth = np.zeros((8, 8), np.float32)
    depth[2:6, 2:6] = 1.0
    rgb = np.zeros((8, 8, 3), np.uint8)
    rgb[2:6, 2:6] = [200, 10, 10]
    frame = RGBDFrame(rgb=rgb, depth=depth, intrinsics=CameraIntrinsics(8, 8, 8.0, 8.0, 4.0, 4.0),
                      world_T_camera=Pose.identity(), stamp=0.0)
    points, colors = colored_cloud(frame, stride=1)
    assert points.shape == (16, 3) and np.all(colors == [200, 10, 10])
    few, few_colors = colored_cloud(frame, stride=1, limit=5)
    assert few.shape == (5, 3) and few_colors.shape == (5, 3)


def test_a_subsampled_frame_gives_the_same_points_as_striding_the_full_one():
    from typetele.devices.robot import CameraIntrinsics, Pose, RGBDFrame
    from typetele.viewer.console import subsampled

    rng = np.random.default_rng(3)
    depth = rng.uniform(0.3, 2.0, (48, 64)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.2] = 0.0
    rgb = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    pose = Pose(np.array([0.1, -0.2, 1.3]), np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2]))
    frame = RGBDFrame(rgb=rgb, depth=depth, intrinsics=CameraIntrinsics(64, 48, 50.0, 52.0, 31.2, 23.7),
                      world_T_camera=pose, stamp=1.0)
    small = subsampled(frame, 4)
    assert small.depth.shape == (12, 16) and small.rgb.shape == (12, 16, 3)
    want_points, want_colors = colored_cloud(frame, stride=4, limit=10**6)
    got_points, got_colors = colored_cloud(small, stride=1, limit=10**6)
    np.testing.assert_allclose(got_points, want_points, atol=1e-5)
    assert np.array_equal(got_colors, want_colors)
