"""``typetele hw emulate leap`` as its own process, and ``hw doctor`` / ``bench leap`` against it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app

runner = CliRunner()


def start_emulator(port_file: Path, *args: str) -> tuple[subprocess.Popen, str]:
    process = subprocess.Popen([sys.executable, "-m", "typetele.cli.main", "hw", "emulate", "leap", "--port-file",
                                str(port_file), *args], stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not port_file.exists():
        assert process.poll() is None, process.stderr.read().decode()
        assert time.monotonic() < deadline, "the emulator did not write its port file"
        time.sleep(0.05)
    return process, port_file.read_text().strip()


@pytest.fixture
def emulator(tmp_path):
    process, port = start_emulator(tmp_path / "leap.port")
    yield port
    process.terminate()
    process.wait(10)


def last_json(output: str) -> dict:
    return json.loads(output.strip().splitlines()[-1])


def test_doctor_leap_json(emulator: str) -> None:
    result = runner.invoke(app, ["hw", "doctor", "--leap", emulator, "--json", "--read-seconds", "0.3"])
    assert result.exit_code == 0, result.output
    report = last_json(result.stdout)
    assert list(report) == ["devices"] and len(report["devices"]) == 1
    device = report["devices"][0]
    assert {"kind", "port", "ok", "read_hz", "errors"} <= set(device)
    assert device["kind"] == "leap" and device["port"] == emulator and device["ok"] is True
    assert device["errors"] == [] and device["read_hz"] > 0
    assert device["latency_timer"] == "unknown" and len(device["motors_found"]) == 16


def test_doctor_reports_and_reboots_faulty_motors(tmp_path) -> None:
    process, port = start_emulator(tmp_path / "leap.port", "--missing", "7", "--error", "3:overload,5:overheating")
    try:
        result = runner.invoke(app, ["hw", "doctor", "--leap", port, "--json", "--read-seconds", "0.1"])
        assert result.exit_code == 1
        device = last_json(result.stdout)["devices"][0]
        assert not device["ok"] and device["motors_missing"] == [7]
        assert any("motor 3 hardware error: overload" in e for e in device["errors"])
        assert any("motor 5 hardware error: overheating" in e for e in device["errors"])
        result = runner.invoke(app, ["hw", "doctor", "--leap", port, "--json", "--reboot", "--read-seconds", "0.1"])
        device = last_json(result.stdout)["devices"][0]
        assert device["rebooted"] == [3, 5]
        assert device["errors"] == ["motor(s) 7 did not answer (15 of 16 found)"]
    finally:
        process.terminate()
        process.wait(10)


def test_doctor_rig_checks_every_device(tmp_path, emulator: str) -> None:
    process, second = start_emulator(tmp_path / "second.port")
    try:
        rig = tmp_path / "rig.toml"
        rig.write_text(f"""
[hands.left]
port = "{emulator}"
[hands.right]
port = "{second}"
[arms.left]
ip = "127.0.0.1"
bridge_python = "{sys.executable}"
base_in_world = {{ pos = [0.0, 0.3, 0.0] }}
[camera]
serial = "f0000000"
camera_in_world = {{ pos = [1.0, 0.0, 0.7], quat = [0.0, 1.0, 0.0, 0.0] }}
""")
        result = runner.invoke(app, ["hw", "doctor", "--rig", str(rig), "--json", "--read-seconds", "0.1"])
        assert result.exit_code == 1
        devices = last_json(result.stdout)["devices"]
        assert [(d["kind"], d["port"]) for d in devices] == [
            ("leap", emulator), ("leap", second), ("kinova_gen3", "127.0.0.1:10000"), ("realsense", "f0000000")]
        assert [d["ok"] for d in devices] == [True, True, False, False]
        arm_errors = " | ".join(devices[2]["errors"])
        assert "not reachable" in arm_errors and "has no kortex_api" in arm_errors
        assert devices[3]["errors"] and devices[3]["read_hz"] is None
    finally:
        process.terminate()
        process.wait(10)


def test_doctor_needs_a_device() -> None:
    result = runner.invoke(app, ["hw", "doctor", "--json"])
    assert result.exit_code == 2 and "needs --leap PORT or --rig FILE" in result.output


def test_emulator_ends_cleanly_on_sigterm(tmp_path) -> None:
    port_file = tmp_path / "leap.port"
    process, port = start_emulator(port_file)
    assert os.path.exists(port)
    os.kill(process.pid, signal.SIGTERM)
    assert process.wait(10) == 0
    assert not port_file.exists()


def test_bench_leap_measures_the_loop() -> None:
    result = runner.invoke(app, ["bench", "leap", "--cycles", "50", "--seconds", "0.3", "--json"])
    assert result.exit_code == 0, result.output
    figures = last_json(result.stdout)
    assert figures["motors"] == 16 and figures["cycles"] == 50
    assert figures["leap_loop_hz"] > 0 and figures["cycle_ms_p99"] >= figures["cycle_ms_p50"] > 0
