"""Hostile and broken type files: each gives one LibraryError naming the file, the field and what is valid.

Real files on disk, the real loader and the real hand models; nothing is mocked.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from typetele.errors import LibraryError
from typetele.library import TypeLibrary, load_type_file

from .conftest import write_type


def _one_line_naming(error: LibraryError, path: Path, field: str) -> str:
    message = str(error)
    assert "\n" not in message
    assert str(path) in message and field in message and "valid" in message
    return message


def test_a_non_utf8_file_names_the_file_and_the_byte_offset(tmp_path, type_data) -> None:
    path = tmp_path / "latin1.json"
    path.write_bytes(json.dumps(type_data).encode("utf-8").replace(b"Tip Pinch", b"Tip Pinch \xe9", 1))
    with pytest.raises(LibraryError) as caught:
        load_type_file(path)
    message = _one_line_naming(caught.value, path, "<file>")
    assert "UTF-8" in message and "0xe9" in message
    offset = path.read_bytes().index(b"\xe9")
    assert f"offset {offset}" in message


def test_100000_deep_nesting_is_refused_before_parsing(tmp_path) -> None:
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(LibraryError) as caught:
        load_type_file(path)
    assert "nested deeper than" in _one_line_naming(caught.value, path, "<file>")
    deep_object = tmp_path / "deep_object.json"
    deep_object.write_text('{"a":' * 100_000 + "1" + "}" * 100_000)
    with pytest.raises(LibraryError, match="nested deeper"):
        load_type_file(deep_object)


def test_brackets_inside_strings_do_not_count_as_nesting() -> None:
    from typetele.library.bounded_json import JSONInputError, check_nesting

    check_nesting(json.dumps({"description": "[" * 500 + '\\"{' * 200}), max_depth=3)
    with pytest.raises(JSONInputError):
        check_nesting('{"a": [[[[1]]]]}', max_depth=4)
    check_nesting('{"a": [[[1]]]}', max_depth=4)


@pytest.mark.parametrize(
    "number",
    ["9" * 400, "-" + "9" * 400, "9" * 400 + ".5", "1e400", "-1e400", "9" * 5000, "NaN", "Infinity", "-Infinity"],
    ids=["400-digit", "-400-digit", "400-digit float", "1e400", "-1e400", "5000-digit", "NaN", "inf", "-inf"],
)
def test_numbers_that_are_not_finite_floats_name_their_field(tmp_path, type_data, number) -> None:
    text = json.dumps(type_data)
    key = '"if_mcp": '
    at = text.index(key) + len(key)
    end = at + text[at:].index(",")
    path = tmp_path / "huge.json"
    path.write_text(text[:at] + number + text[end:])
    with pytest.raises(LibraryError) as caught:
        load_type_file(path)
    assert caught.value.field == "roles.hand.postures.leap_right.stretch.if_mcp"
    assert "finite number" in _one_line_naming(caught.value, path, caught.value.field)


def test_a_huge_number_in_an_extra_field_or_a_list_is_found_too(tmp_path, type_data) -> None:
    path = tmp_path / "extra.json"
    text = json.dumps({**type_data, "notes": {"weights": [1, 2, 0]}})
    path.write_text(text.replace("[1, 2, 0]", "[1, 2, " + "7" * 400 + "]"))
    with pytest.raises(LibraryError) as caught:
        load_type_file(path)
    assert caught.value.field == "notes.weights[2]"
    assert "400-digit" in str(caught.value)


def test_an_oversized_file_is_refused_without_parsing(tmp_path) -> None:
    from typetele.library.library import MAX_TYPE_FILE_BYTES

    path = tmp_path / "big.json"
    path.write_text('{"id": "x", "pad": "' + "x" * MAX_TYPE_FILE_BYTES + '"}')
    with pytest.raises(LibraryError, match=f"at most {MAX_TYPE_FILE_BYTES} bytes"):
        load_type_file(path)


def test_bounded_json_accepts_what_json_accepts() -> None:
    from typetele.library.bounded_json import load_bounded_json

    data = {"a": [1, -2.5, 1e300, "[{not nesting}]"], "b": {"c": None, "d": True}, "e": "\u00e9"}
    assert load_bounded_json(json.dumps(data).encode(), max_bytes=10_000, max_depth=3) == data
    assert load_bounded_json(b"\xef\xbb\xbf[1]", max_bytes=100, max_depth=1) == [1]  # a UTF-8 BOM is allowed


def test_an_unknown_hand_model_names_the_file(tmp_path, type_data) -> None:
    type_data["roles"]["hand"]["postures"]["robotiq_right"] = type_data["roles"]["hand"]["postures"]["leap_right"]
    path = write_type(tmp_path, type_data, "robotiq")
    with pytest.raises(LibraryError) as caught:
        TypeLibrary.load([tmp_path], include_builtin=False).validate_models()
    message = _one_line_naming(caught.value, path, "roles.hand.postures")
    assert "robotiq_right" in message and "leap_right" in message


def test_a_duplicate_id_in_one_folder_names_both_files(tmp_path, type_data) -> None:
    first = write_type(tmp_path, type_data, "a_pinch")
    second_data = copy.deepcopy(type_data)
    second_data["name"] = "Another Tip Pinch"
    second = write_type(tmp_path, second_data, "b_pinch")
    with pytest.raises(LibraryError) as caught:
        TypeLibrary.load([tmp_path])
    message = _one_line_naming(caught.value, second, "id")
    assert str(first) in message and "tip_pinch" in message


def test_a_user_folder_may_still_override_a_builtin_id_and_a_later_folder_an_earlier_one(tmp_path, type_data) -> None:
    for name, folder in (("Mine", tmp_path / "one"), ("Later", tmp_path / "two")):
        data = copy.deepcopy(type_data)
        data["name"] = name
        write_type(folder, data)
    library = TypeLibrary.load([tmp_path / "one", tmp_path / "two"])
    assert library.get("tip_pinch").name == "Later"


def test_validate_type_files_reports_every_bad_file(tmp_path, type_data) -> None:
    from typetele.library.library import validate_type_files

    good = write_type(tmp_path, type_data, "good")
    (tmp_path / "binary.json").write_bytes(b"\x00\xff\xfe{")
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (tmp_path / "not_json.json").write_text("{ nope")
    limits = copy.deepcopy(type_data)
    limits["id"] = "over_limit"
    limits["roles"]["hand"]["postures"]["leap_right"]["contract"]["if_pip"] = 3.5
    write_type(tmp_path, limits)
    duplicate = copy.deepcopy(type_data)
    write_type(tmp_path, duplicate, "zz_duplicate")
    report = validate_type_files([tmp_path])
    assert [t.source for t in report.valid] == [str(good)]
    bad = sorted(Path(p.source).name for p in report.problems)  # type: ignore[attr-defined]
    assert bad == ["binary.json", "deep.json", "not_json.json", "over_limit.json", "zz_duplicate.json"]
    assert all("\n" not in str(p) and p.source in str(p) for p in report.problems)  # type: ignore[attr-defined]
    assert set(report.hands) >= {"leap_left", "leap_right"}
