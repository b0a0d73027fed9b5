from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app


@pytest.fixture(scope="module")
def runner(offline):  # the offline fixture loads the shared model once
    return CliRunner()


def test_retrieve_json(runner):
    result = runner.invoke(app, ["retrieve", "pick up the tennis ball", "--json"])
    assert result.exit_code == 0, result.output
    plan = json.loads(result.stdout.strip().splitlines()[-1])
    assert plan["backend"] == "offline" and plan["command"] == "pick up the tennis ball"
    assert plan["steps"][0]["right"] == "power_sphere_grasp" and plan["steps"][0]["left"] is None


def test_retrieve_text_and_objects(runner):
    result = runner.invoke(app, ["retrieve", "make lunch", "--objects", "frying pan, spatula"])
    assert result.exit_code == 0, result.output
    assert "The task is divided into 2 steps" in result.stdout and "Right type:" in result.stdout


def test_batch_one_plan_per_line_in_order(runner, tmp_path):
    batch = tmp_path / "commands.txt"
    batch.write_text("press the button\n\npick up the coin\nlift the big box with both hands\n")
    result = runner.invoke(app, ["retrieve", "--batch", str(batch)])
    assert result.exit_code == 0, result.output
    plans = [json.loads(line) for line in result.stdout.strip().splitlines()]
    assert [p["command"] for p in plans] == ["press the button", "pick up the coin", "lift the big box with both hands"]
    assert plans[2]["steps"][0]["left"] == plans[2]["steps"][0]["right"] == "bimanual_squeeze"


def test_bad_backend_and_missing_command(runner):
    result = runner.invoke(app, ["retrieve", "x", "--backend", "gpt"])
    assert result.exit_code == 2 and "offline" in result.output
    result = runner.invoke(app, ["retrieve"])
    assert result.exit_code == 2 and "--batch" in result.output
