"""``typetele teleop --robot tcp://HOST:PORT``: the operator's command against a robot station process.

The synthetic hand and the scripted wrist motion stand in for the glove and the
headset (none can run here); the station serves the simulated robot and records
beside it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from typetele.bench.link import station_process
from typetele.errors import TypeteleError
from typetele.record import DatasetReader
from typetele.teleop.live import LiveConfig, prepare


@pytest.mark.slow
def test_teleop_drives_a_robot_station_and_reports_the_link(tmp_path: Path) -> None:
    commands = tmp_path / "commands.txt"
    commands.write_text("0.3 start recording\n2.0 stop recording\n", encoding="utf-8")
    record = tmp_path / "station"
    with station_process(camera=True, extra=("--width", "80", "--height", "60", "--record", str(record),
                                             "--record-fps", "5")) as (_, url):
        env = {k: v for k, v in os.environ.items() if k != "TYPETELE_LINK_TOKEN"}
        done = subprocess.run([sys.executable, "-m", "typetele.cli.main", "teleop", "--robot", url, "--no-console",
                               "--duration", "3", "--commands", str(commands), "--json"],
                              capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["end_reason"] == "duration reached" and summary["frames_mapped"] > 0
    assert isinstance(summary["link_latency_p99_ms"], float) and summary["link_latency_p99_ms"] > 0
    assert summary["link_drops"] == 0
    assert summary["episodes_recorded"] == 1
    said = " ".join(done.stderr.split())  # the console wraps long lines
    assert "driving the simulated robot (bare scene)" in said and "link p99" in said and "0 drops" in said
    reader = DatasetReader(record / "dataset.zarr")
    assert reader.num_episodes == 1 and len(reader.episode(0)) >= 2


@pytest.mark.parametrize(("options", "message"), [
    ({"robot": "tcp://127.0.0.1"}, "--robot 'tcp://127.0.0.1' must look like tcp://HOST:PORT"),
    ({"robot": "tcp://127.0.0.1:5555", "record": Path("out")}, "the robot station records beside the robot"),
    ({"robot": "tcp://127.0.0.1:5555", "token": "short"}, "a link token must be at least 8"),
    ({"robot": "kinova"}, r"unknown --robot 'kinova'.*tcp://HOST:PORT"),
])
def test_a_bad_robot_station_option_fails_in_prepare(options: dict, message: str) -> None:
    with pytest.raises(TypeteleError, match=message):
        prepare(LiveConfig(console=False, **options))


@pytest.mark.slow
def test_the_console_shows_a_robot_stations_robot_and_camera() -> None:
    """``teleop --robot tcp://`` with the console: the station's arms and hands posed in 3D, its camera's points."""
    import threading
    import time

    from typetele.teleop.live import run_live
    from typetele.viewer.console import ConsoleError

    with station_process(camera=True, extra=("--width", "80", "--height", "60")) as (_, url):
        box: dict = {}
        ready = threading.Event()

        def on_start(session, console):
            box["session"], box["console"] = session, console
            ready.set()

        env_token = os.environ.pop("TYPETELE_LINK_TOKEN", None)
        try:
            prepared = prepare(LiveConfig(robot=url, console_port=0))
        finally:
            if env_token is not None:
                os.environ["TYPETELE_LINK_TOKEN"] = env_token
        thread = threading.Thread(target=lambda: box.setdefault("summary", run_live(
            prepared, log=lambda text: None, on_start=on_start)), daemon=True)
        thread.start()
        try:
            assert ready.wait(180), "the session did not start"
            console = box["console"]
            deadline = time.monotonic() + 60
            page: dict = {}
            while time.monotonic() < deadline:
                try:
                    page = console.page()
                except ConsoleError:
                    page = {}
                if page.get("poses_shown", 0) > 20 and page.get("cloud_points", 0) > 0:
                    break
                time.sleep(0.1)
            assert page.get("robot_bodies", 0) > 20, "the arms and hands have their meshes"
            assert page.get("poses_shown", 0) > 20, "and are posed from the station's state"
            assert page.get("cloud_points", 0) > 0, "the station's camera reached the scene"
        finally:
            box["session"].request_end("test done")
            thread.join(60)
    assert "test done" in box["summary"].end_reason
