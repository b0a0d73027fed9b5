"""Bad command-line arguments: one line, exit code 2, no traceback, and no slow load before the refusal.

Every command runs through the real typer app. What each command would load first (the model,
the simulation, the experiment) is replaced by a function that fails the test if it is called:
the refusal must come from argument checking alone.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.errors import TypeteleError

runner = CliRunner()

SLOW_LOADS = (
    "typetele.retrieval.backends.make_retriever",
    "typetele.experiment.runner.run_experiment",
    "typetele.sim.scripted.ScriptedRunner",
    "typetele.sim.world.World.create",
    "typetele.teleop.demo.run_demo",
    "typetele.cli.mapping_cmds.build_mapper",
    "typetele.cli.mapping_cmds.open_source",
    "typetele.bench.mapping.run_mapping_bench",
    "typetele.bench.sim.run_sim_bench",
    "typetele.bench.recording.run_recording_bench",
    "typetele.bench.latency.run_latency_bench",
    "typetele.library.render.contact_sheet",
    "typetele.library.render.type_sheet",
    "typetele.library.adjust.adjust_type_report",
    "typetele.record.video.write_episode_video",
)


@pytest.fixture
def no_slow_loads(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a slow load ran before the arguments were checked")

    for target in SLOW_LOADS:
        monkeypatch.setattr(target, refuse, raising=False)  # raising=False: a loader newer than main


@pytest.fixture
def places(tmp_path) -> dict[str, str]:
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    binary = tmp_path / "commands.bin"
    binary.write_bytes(b"pick up the cup\n\x00\xff\xfe\x80 garbage\n")
    return {"FILE": str(a_file), "DIR": str(tmp_path), "BINARY": str(binary), "PNG": str(tmp_path / "x.png")}


CASES = [
    (["sim", "run", "pick_place", "--seeds", ""], "--seeds"),
    (["sim", "run", "pick_place", "--seeds", "a,b"], "--seeds"),
    (["sim", "run", "pick_place", "--seeds", "0,,1"], "--seeds"),
    (["sim", "run", "pick_place", "--seeds", "-1"], "--seeds"),
    (["sim", "run", "pick_place", "--seeds", "9-0"], "--seeds"),
    (["sim", "render", "pick_place", "--out", "DIR"], "--out"),
    (["sim", "render", "pick_place", "--out", "PNG", "--seed", "-4"], "--seed"),
    (["retrieve", "--batch", "BINARY"], "--batch"),
    (["retrieve", "pour the water", "--timeout", "-1"], "--timeout"),
    (["bench", "teleop", "--out", "FILE"], "--out"),
    (["bench", "teleop", "--seed", "-1"], "--seed"),
    (["bench", "teleop", "--trials", "-3"], "--trials"),
    (["bench", "teleop", "--workers", "0"], "--workers"),
    (["bench", "mapping", "--frames", "-5"], "--frames"),
    (["bench", "sim", "--frames", "-1"], "--frames"),
    (["bench", "sim", "--sim-seconds", "nan"], "--sim-seconds"),
    (["bench", "recording", "--fps", "-15"], "--fps"),
    (["bench", "recording", "--seconds", "-60"], "--seconds"),
    (["bench", "latency", "--frames", "-1"], "--frames"),
    (["demo", "--width", "-640"], "--width"),
    (["demo", "--height", "0"], "--height"),
    (["demo", "--fps", "-15"], "--fps"),
    (["demo", "--fps", "inf"], "--fps"),
    (["demo", "--episodes", "-1"], "--episodes"),
    (["demo", "--max-seconds", "-2"], "--max-seconds"),
    (["demo", "--out", "FILE"], "--out"),
    (["map", "--type", "tip_pinch", "--calibration", "c.json", "--port", "70000"], "--port"),
    (["map", "--type", "tip_pinch", "--calibration", "c.json", "--rate", "-5"], "--rate"),
    (["map", "--type", "tip_pinch", "--calibration", "c.json", "--source", "kinect"], "--source"),
    (["calibrate", "--out", "PNG", "--port", "65536"], "--port"),
    (["calibrate", "--out", "DIR", "--source", "synthetic"], "--out"),
    (["calibrate", "--out", "PNG", "--window", "-1"], "--window"),
    (["library", "gallery", "--hand", "robotiq_right", "--out", "PNG"], "--hand"),
    (["library", "gallery", "--columns", "-1", "--out", "PNG"], "--columns"),
    (["library", "render", "tip_pinch", "--hand", "nope", "--out", "PNG"], "--hand"),
    (["library", "render", "tip_pinch", "--out", "DIR"], "--out"),
    (["library", "adjust", "tip_pinch", "--finger", "index", "--new-id", "x", "--out", "FILE"], "--out"),
    (["library", "adjust", "tip_pinch", "--finger", "index", "--offset", "0,nan,0", "--new-id", "x", "--out", "DIR"],
     "--offset"),
    (["dataset", "view", "x.zarr", "--fps", "-1", "--out", "PNG"], "--fps"),
]


@pytest.mark.parametrize(("args", "named"), CASES, ids=[" ".join(a) or "empty" for a, _ in CASES])
def test_a_bad_argument_is_one_line_and_exit_code_2(no_slow_loads, places, args, named) -> None:
    args = [places.get(a, a) for a in args]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, (result.output, result.exception)
    assert isinstance(result.exception, SystemExit)  # not an exception that escaped the command
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    assert "Traceback" not in result.output and lines[0].startswith("error:")
    assert named in lines[0] or named.lstrip("-") in lines[0]


def test_unknown_hand_lists_the_valid_hands(no_slow_loads, places) -> None:
    result = runner.invoke(app, ["library", "gallery", "--hand", "robotiq_right", "--out", places["PNG"]])
    assert result.exit_code == 2 and "leap_right" in result.output and "leap_left" in result.output


def test_a_binary_batch_file_is_refused_before_the_model_is_imported(tmp_path) -> None:
    """In a fresh interpreter: the offline model's libraries are never imported."""
    binary = tmp_path / "commands.bin"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe")
    script = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from typetele.cli.main import app\n"
        f"result = CliRunner().invoke(app, ['retrieve', '--batch', {str(binary)!r}])\n"
        "print(result.exit_code)\n"
        "print(result.output.strip())\n"
        "heavy = ('torch', 'sentence_transformers', 'typetele.retrieval.offline')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True)
    code, message, imported = done.stdout.strip().splitlines()
    assert code == "2" and "UTF-8" in message and str(binary) in message
    assert imported == "[]"


def test_parse_seeds_takes_lists_and_ranges_and_refuses_the_rest() -> None:
    from typetele.cli.common import parse_seeds

    assert parse_seeds("0,1,2") == [0, 1, 2]
    assert parse_seeds("0-9") == list(range(10))
    assert parse_seeds(" 3 , 5-7,11") == [3, 5, 6, 7, 11]
    for bad in ("", " ", ",", "0,,1", "a", "1.5", "-1", "5-2", "1-2-3", "0x10", "0-100000000"):
        with pytest.raises(TypeteleError):
            parse_seeds(bad)


def test_good_arguments_still_pass(places) -> None:
    """The checks refuse only what is bad: the same commands with good values run."""
    result = runner.invoke(app, ["library", "render", "tip_pinch", "--out", places["PNG"]])
    assert result.exit_code == 0, result.output
    assert Path(places["PNG"]).stat().st_size > 0
    assert runner.invoke(app, ["sim", "tasks", "list", "--json"]).exit_code == 0
