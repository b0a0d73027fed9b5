"""`typetele library ...` called as a user would, through the real typer app."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image
from typer.testing import CliRunner

from typetele.cli.main import app

runner = CliRunner()


def _last_json(output: str) -> dict:
    return json.loads(output.strip().splitlines()[-1])


def test_library_list_json_has_the_documented_fields() -> None:
    result = runner.invoke(app, ["library", "list", "--json"])
    assert result.exit_code == 0, result.output
    payload = _last_json(result.output)
    assert len(payload["types"]) >= 30
    first = payload["types"][0]
    assert set(first) >= {"id", "name", "category", "attributes", "hands"}
    assert set(first["attributes"]) == {
        "hand_posture",
        "object_categories",
        "contact_parts",
        "part_geometry",
        "grasp_direction",
        "purpose",
    }
    assert "leap_right" in first["hands"] and "leap_left" in first["hands"]


def test_library_show_json_filters_one_hand() -> None:
    result = runner.invoke(app, ["library", "show", "trigger_grasp", "--hand", "leap_left", "--json"])
    assert result.exit_code == 0, result.output
    payload = _last_json(result.output)
    assert payload["id"] == "trigger_grasp"
    assert list(payload["roles"]["hand"]["postures"]) == ["leap_left"]


def test_library_show_unknown_id_fails_with_close_matches() -> None:
    result = runner.invoke(app, ["library", "show", "trigger_grsp"])
    assert result.exit_code == 2
    assert "trigger_grasp" in result.output


def test_library_validate_reports_a_broken_file(tmp_path) -> None:
    assert runner.invoke(app, ["library", "validate"]).exit_code == 0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"id": "bad", "name": "Bad", "category": "nope"}))
    result = runner.invoke(app, ["library", "validate", str(bad)])
    assert result.exit_code == 2
    assert "category" in result.output and "general_grasp" in result.output


def test_library_render_writes_stretch_and_contract_side_by_side(tmp_path) -> None:
    out = tmp_path / "pinch.png"
    result = runner.invoke(app, ["library", "render", "tip_pinch", "--hand", "leap_right", "--out", str(out)])
    assert result.exit_code == 0, result.output
    image = np.asarray(Image.open(out).convert("RGB")).astype(float)
    height, width, _ = image.shape
    panel = (height - 56) // 2 - 22  # a 56 px title, then two views (palm side, side) of 22 px label + panel
    assert width == 2 * panel
    left, right = image[56:, : width // 2], image[56:, width // 2 :]
    # both panels show a hand (not blank) and they differ (the posture changes)
    assert left.std() > 10 and right.std() > 10
    assert np.abs(left - right).mean() > 1.0


def test_gallery_labels_each_type(tmp_path) -> None:
    from typetele.library import TypeLibrary
    from typetele.library.render import contact_sheet

    library = TypeLibrary.load([])
    kinds = [library.get("tip_pinch"), library.get("handover")]
    sheet = contact_sheet(kinds, "leap_left", library.vectors, columns=2, tile=120)
    assert sheet.size == (2 * 2 * 120, 2 * (120 + 22) + 44)  # two views of 22 px label + tile, a 44 px title


def test_library_validate_reports_every_bad_file_in_a_folder(tmp_path) -> None:
    from typetele.library.library import BUILTIN_DIR

    for name in ("tip_pinch", "hook_grasp"):
        (tmp_path / f"{name}.json").write_text((BUILTIN_DIR / f"{name}.json").read_text())
    (tmp_path / "tip_pinch_copy.json").write_text((BUILTIN_DIR / "tip_pinch.json").read_text())  # a duplicate id
    (tmp_path / "binary.json").write_bytes(b"\x00\xff\xfe\x80")
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    data = json.loads((BUILTIN_DIR / "lateral_pinch.json").read_text())
    data["roles"]["hand"]["postures"]["robotiq_right"] = data["roles"]["hand"]["postures"]["leap_right"]
    (tmp_path / "robotiq.json").write_text(json.dumps(data))
    result = runner.invoke(app, ["library", "validate", str(tmp_path)])
    assert result.exit_code == 2
    assert "Traceback" not in result.output and isinstance(result.exception, SystemExit)
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 4
    for bad in ("binary.json", "tip_pinch_copy.json", "deep.json", "robotiq.json"):
        (line,) = [e for e in errors if f"{bad}:" in e]
        assert "field" in line and "valid" in line
    duplicate = next(e for e in errors if "tip_pinch_copy.json:" in e)
    assert "tip_pinch.json" in duplicate.split("tip_pinch_copy.json", 1)[1]  # the first file, named too
    assert "2 of 6 type files valid" in result.output


def test_library_validate_of_a_good_folder_says_how_many_are_valid(tmp_path) -> None:
    from typetele.library.library import BUILTIN_DIR

    for name in ("tip_pinch", "handover"):
        (tmp_path / f"{name}.json").write_text((BUILTIN_DIR / f"{name}.json").read_text())
    result = runner.invoke(app, ["library", "validate", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "2 types valid on " in result.output
    assert "leap_left, leap_right" in result.output and "allegro_right" in result.output  # transferred hands too
