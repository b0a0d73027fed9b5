"""The type library: built-in content, validation errors, user directories, look-up."""

from __future__ import annotations

import copy
import json

import pytest

from typetele.errors import LibraryError, UnknownNameError
from typetele.library import CATEGORIES, TypeLibrary, load_type_file, parse_type

from .conftest import write_type

REQUIRED = {
    "robot_exclusive_grasp": [
        "three_finger_load_bearing_wrap",
        "dual_object_grasp",
        "wide_span_grasp",
        "scissors_grasp",
        "trigger_grasp",
        "pump_press_grasp",
        "finger_clamp",
    ],
    "general_grasp": [
        "thick_cylinder_grasp",
        "small_diameter_wrap",
        "three_finger_wrap_grasp",
        "curved_handle_grasp",
        "power_sphere_grasp",
        "precision_sphere_grasp",
        "tripod_pinch",
        "tip_pinch",
        "lateral_pinch",
        "writing_tripod",
        "hook_grasp",
        "power_disk_grasp",
        "soft_object_grasp",
    ],
    "non_grasp": ["flat_palm_press", "index_poke", "palm_up_support", "hook_pull", "edge_sweep"],
    "bimanual_symmetric": ["bimanual_squeeze", "bimanual_handle_lift"],
    "bimanual_asymmetric": ["hold_and_twist", "stabilize_and_operate", "handover"],
}


def test_builtin_library_has_the_thirty_types_in_their_categories(library: TypeLibrary) -> None:
    assert len(library) >= 30
    for category, ids in REQUIRED.items():
        for type_id in ids:
            assert library.get(type_id).category == category


def test_every_type_has_six_attributes_and_both_leap_hands(library: TypeLibrary) -> None:
    for kind in library:
        attrs = kind.attributes
        assert attrs.hand_posture and attrs.grasp_direction
        assert attrs.object_categories and attrs.contact_parts and attrs.part_geometry and attrs.purpose
        assert {"leap_left", "leap_right"} <= set(kind.hands)
        assert kind.category in CATEGORIES


def test_bimanual_types_give_each_hand_a_role(library: TypeLibrary) -> None:
    twist = library.get("hold_and_twist")
    assert twist.bimanual
    assert twist.role_for("left").name != twist.role_for("right").name
    left = library.vectors("hold_and_twist", "leap_left")
    holder = library.vectors("hold_and_twist", "leap_left", role=twist.role_for("left").name)
    assert (left.contract == holder.contract).all()
    squeeze = library.get("bimanual_squeeze")
    assert squeeze.role_for("left").name == squeeze.role_for("right").name


def test_validate_models_accepts_the_builtin_library(library: TypeLibrary) -> None:
    assert set(library.validate_models()) >= {"leap_left", "leap_right"}


def test_unknown_type_id_lists_close_matches(library: TypeLibrary) -> None:
    with pytest.raises(UnknownNameError) as caught:
        library.get("tip_pinc")
    assert caught.value.close_matches[0] == "tip_pinch"
    assert "tip_pinch" in str(caught.value)


def test_a_joint_outside_its_limit_names_the_file_the_field_and_the_limit(tmp_path, type_data) -> None:
    type_data["id"] = "broken_pinch"
    type_data["roles"]["hand"]["postures"]["leap_right"]["contract"]["if_pip"] = 3.5
    path = write_type(tmp_path, type_data)
    library = TypeLibrary.load([tmp_path], include_builtin=False)
    with pytest.raises(LibraryError) as caught:
        library.validate_models(["leap_right"])
    message = str(caught.value)
    assert str(path) in message
    assert "roles.hand.postures.leap_right.contract.if_pip" in message
    assert "-0.5060, 1.8850" in message


def test_unknown_joint_and_missing_joint_are_reported(tmp_path, type_data) -> None:
    broken = copy.deepcopy(type_data)
    broken["roles"]["hand"]["postures"]["leap_right"]["stretch"]["if_wiggle"] = 0.0
    broken["roles"]["hand"]["postures"]["leap_right"]["contract"]["if_wiggle"] = 0.0
    kind = parse_type(broken, "wiggle.json")
    with pytest.raises(LibraryError, match="no such joint"):
        TypeLibrary([kind]).validate_models(["leap_right"])
    missing = copy.deepcopy(type_data)
    del missing["roles"]["hand"]["postures"]["leap_right"]["stretch"]["th_ipl"]
    del missing["roles"]["hand"]["postures"]["leap_right"]["contract"]["th_ipl"]
    with pytest.raises(LibraryError, match=r"missing joints \['th_ipl'\]"):
        TypeLibrary([parse_type(missing, "missing.json")]).validate_models(["leap_right"])


@pytest.mark.parametrize(
    ("mutate", "field", "hint"),
    [
        (lambda d: d.update(category="grasp"), "category", "robot_exclusive_grasp"),
        (lambda d: d["attributes"].pop("purpose"), "attributes.purpose", "missing"),
        (lambda d: d["attributes"].update(object_categories=[]), "attributes.object_categories", "non-empty list"),
        (lambda d: d.update(id="Tip Pinch"), "id", "lower_snake_case"),
        (lambda d: d["roles"]["hand"]["finger_roles"].update(index="pinky"), "finger_roles.index", "little"),
        (lambda d: d["roles"]["hand"]["postures"]["leap_right"]["stretch"].update(if_mcp="wide"), "if_mcp", "radians"),
        (lambda d: d["roles"]["hand"]["objects"][0].update(shape="blob"), "objects[0].shape", "sphere"),
        (lambda d: d["hand_roles"].update(left="holder"), "hand_roles.left", "hand"),
        (lambda d: d["roles"]["hand"]["objects"][0].update(travel=-0.01), "objects[0].travel", "between 0 and 0.1"),
    ],
)
def test_schema_errors_name_field_and_valid_values(tmp_path, type_data, mutate, field, hint) -> None:
    mutate(type_data)
    path = write_type(tmp_path, type_data, "bad")
    with pytest.raises(LibraryError) as caught:
        load_type_file(path)
    assert str(path) in str(caught.value)
    assert field in caught.value.field
    assert hint in str(caught.value)


def test_invalid_json_is_reported_with_the_file(tmp_path) -> None:
    path = tmp_path / "oops.json"
    path.write_text("{ not json")
    with pytest.raises(LibraryError, match="not valid JSON"):
        TypeLibrary.load([tmp_path], include_builtin=False)


def test_a_bimanual_type_must_give_both_hands_a_role(tmp_path, library) -> None:
    data = library.get("handover").as_dict()
    del data["hand_roles"]["right"]
    with pytest.raises(LibraryError, match="both 'left' and 'right'"):
        parse_type(data, "handover.json")


def test_user_directory_adds_and_overrides_types(tmp_path, type_data, monkeypatch) -> None:
    override = copy.deepcopy(type_data)
    override["name"] = "My Tip Pinch"
    added = copy.deepcopy(type_data)
    added["id"] = "needle_pinch"
    added["name"] = "Needle Pinch"
    write_type(tmp_path, override)
    write_type(tmp_path, added)
    library = TypeLibrary.load([tmp_path])
    assert library.get("tip_pinch").name == "My Tip Pinch"
    assert library.get("needle_pinch").source.endswith("needle_pinch.json")
    assert len(library) == len(TypeLibrary.load([])) + 1
    monkeypatch.setenv("TYPETELE_LIBRARY", str(tmp_path))
    assert "needle_pinch" in TypeLibrary.load()


def test_as_dict_round_trips_through_the_parser(library: TypeLibrary) -> None:
    for kind in library:
        again = parse_type(json.loads(json.dumps(kind.as_dict())), kind.source)
        assert again.as_dict() == kind.as_dict()
