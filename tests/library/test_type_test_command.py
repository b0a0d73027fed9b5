"""``typetele library test`` on one type and two hands: its JSON, its markdown table and its figures.

The real command in the real process, MuJoCo physics and offscreen rendering included. The full
table (every type on every hand) is the same command without type ids; it is not run here.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.library.hold_test import DIRECTIONS, MAX_DISPLACEMENT
from typetele.library.library import BUILTIN_DIR

runner = CliRunner()


@pytest.fixture(scope="module")
def tip_pinch_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("type_test")
    markdown, figures = out / "docs" / "type_tests.md", out / "docs" / "images"
    args = ["library", "test", "tip_pinch", "--hand", "leap_right", "--hand", "allegro_right", "--json"]
    args += ["--markdown", str(markdown), "--figures", str(figures), "--figure-size", "48"]
    result = runner.invoke(app, args)
    return result, markdown, figures


def test_json_reports_each_hold_per_gravity_direction(tip_pinch_run) -> None:
    result, _, _ = tip_pinch_run
    data = json.loads(result.output)
    assert data["hands"] == ["leap_right", "allegro_right"]
    reports = {r["hand"]: r for r in data["types"]}
    assert set(reports) == {"leap_right", "allegro_right"}
    leap = reports["leap_right"]
    assert leap["type"] == "tip_pinch" and leap["ok"] and leap["self_collision"]["ok"]
    assert [h["name"] for h in leap["holds"]] == ["bead", "ball"]
    for hold in leap["holds"]:
        assert set(hold["displacement_mm"]) == set(DIRECTIONS)
        assert max(hold["displacement_mm"].values()) < MAX_DISPLACEMENT * 1000
    assert leap["function"] is None and leap["pair"] is None
    assert data["passed"] + data["failed"] == 2
    assert result.exit_code == (1 if data["failed"] else 0)  # exit code 1 when any fails


def test_markdown_has_a_summary_per_hand_and_a_row_per_hold_with_its_figure(tip_pinch_run) -> None:
    _, markdown, _ = tip_pinch_run
    text = markdown.read_text(encoding="utf-8")
    assert "| hand | types | hold and pair tests pass |" in text
    assert "| leap_right | 1 | 1/1 | 0/0 | 1/1 | 1/1 |" in text
    rows = [line for line in text.splitlines() if line.startswith("| tip_pinch |")]
    assert [row.split(" | ")[1:3] for row in rows] == [
        ["leap_right", "bead"],
        ["leap_right", "ball"],
        ["allegro_right", "bead"],
        ["allegro_right", "ball"],
    ]
    assert "![tip_pinch on leap_right](images/tip_pinch_leap.webp)" in rows[0]
    assert "![tip_pinch on allegro_right](images/tip_pinch_allegro.webp)" in rows[2]
    assert rows[1].endswith("|  |")  # one figure per type and hand, on its first row


def test_figures_show_stretch_and_contract_from_two_sides(tip_pinch_run) -> None:
    _, _, figures = tip_pinch_run
    assert sorted(p.name for p in figures.iterdir()) == ["tip_pinch_allegro.webp", "tip_pinch_leap.webp"]
    for path in figures.iterdir():
        image = np.asarray(Image.open(path).convert("RGB"))
        assert image.shape == (96, 96, 3)  # 2 x 2 panels of 48 px
        stretch, contract = image[:48, :48].astype(int), image[:48, 48:].astype(int)
        assert np.abs(stretch - contract).mean() > 1.0  # the hand closes between the panels


def test_a_hand_without_postures_for_the_type_is_a_clear_error(tmp_path) -> None:
    data = json.loads((BUILTIN_DIR / "tip_pinch.json").read_text(encoding="utf-8"))
    data["id"] = "leap_only_pinch"
    for role in data["roles"].values():
        role["postures"] = {k: v for k, v in role["postures"].items() if k.startswith("leap_")}
    (tmp_path / "leap_only_pinch.json").write_text(json.dumps(data), encoding="utf-8")
    result = runner.invoke(
        app, ["library", "test", "leap_only_pinch", "--hand", "shadow_right", "--user-dir", str(tmp_path)]
    )
    assert result.exit_code != 0
    assert "shadow_right" in result.output and "Traceback" not in result.output
