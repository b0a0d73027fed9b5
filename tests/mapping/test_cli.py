import json

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.mapping import Calibration

runner = CliRunner()


@pytest.fixture
def type_dir(tmp_path, type_factory):
    folder = tmp_path / "types"
    folder.mkdir()
    (folder / "cli_power.json").write_text(json.dumps(type_factory("cli_power").as_dict()))
    return folder


def test_calibrate_synthetic_then_map_replay(tmp_path, type_dir):
    out, stream = tmp_path / "op.json", tmp_path / "cal.jsonl"
    args = ["calibrate", "--source", "synthetic", "--settle", "0.1", "--window", "0.1"]
    result = runner.invoke(app, [*args, "--operator", "ana", "--out", str(out), "--record", str(stream), "--json"])
    assert result.exit_code == 0, result.output
    assert "CONTRACT" in result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["operator"] == "ana" and summary["span_mm"]["right"]["index"] > 50
    assert Calibration.load(out).operator == "ana"

    again = runner.invoke(
        app,
        [
            "calibrate",
            "--source",
            "replay",
            "--file",
            str(stream),
            "--settle",
            "0.1",
            "--window",
            "0.1",
            "--out",
            str(tmp_path / "b.json"),
        ],
    )
    assert again.exit_code == 0, again.output

    mapped = runner.invoke(
        app,
        ["map", "--type", "cli_power", "--library", str(type_dir), "--calibration", str(out), "--source", "replay",
         "--file", str(stream), "--duration", "0.3", "--rate", "20", "--json"],
    )  # fmt: skip
    assert mapped.exit_code == 0, mapped.output
    assert " r=[" in mapped.output
    last = json.loads(mapped.output.strip().splitlines()[-1])
    assert last["type"] == "cli_power" and len(last["right"]["joints"]) == 16 and len(last["left"]["ratios"]) == 5


def test_map_unknown_type_lists_close_matches(tmp_path, type_dir, calibration):
    cal = calibration.save(tmp_path / "c.json")
    result = runner.invoke(
        app,
        ["map", "--type", "cli_powr", "--library", str(type_dir), "--calibration", str(cal), "--source", "synthetic"],
    )
    assert result.exit_code == 2
    assert "cli_power" in result.output and "unknown type id" in result.output


def test_calibrate_replay_needs_a_file(tmp_path):
    result = runner.invoke(app, ["calibrate", "--source", "replay", "--out", str(tmp_path / "x.json")])
    assert result.exit_code == 2 and "--file" in result.output


@pytest.mark.slow
def test_bench_mapping_json_last_line():
    result = runner.invoke(app, ["bench", "mapping", "--frames", "20", "--json"])
    assert result.exit_code == 0, result.output
    figures = json.loads(result.output.strip().splitlines()[-1])
    assert set(figures) == {"frames", "typetele_us_per_frame", "dex_retargeting_us_per_frame", "speedup"}
    assert figures["frames"] == 20 and figures["typetele_us_per_frame"] > 0
    assert figures["speedup"] == pytest.approx(
        figures["dex_retargeting_us_per_frame"] / figures["typetele_us_per_frame"], rel=0.05
    )
