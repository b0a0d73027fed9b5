"""The type file's test fields (holds, pair, function, operator): parsed, checked, round-tripped.

Real files through the real parser; each bad field gives one LibraryError naming it.
"""

from __future__ import annotations

import copy
import json

import pytest

from typetele.errors import LibraryError
from typetele.library import load_type_file, parse_type
from typetele.library.library import BUILTIN_DIR

from .conftest import write_type


def _data(name: str) -> dict:
    return json.loads((BUILTIN_DIR / f"{name}.json").read_text())


@pytest.mark.parametrize(
    ("name", "mutate", "field", "hint"),
    [
        ("tip_pinch", lambda d: d["roles"]["hand"]["holds"][0]["bodies"][0].update(mass=-1), "mass", "more than 0"),
        ("tip_pinch", lambda d: d["roles"]["hand"]["holds"][0]["bodies"][0].update(parts=[]), "parts", "non-empty"),
        (
            "tip_pinch",
            lambda d: d["roles"]["hand"]["holds"][0]["bodies"][0]["parts"][0].update(shape="none"),
            "parts[0].shape",
            "solid",
        ),
        (
            "scissors_grasp",
            lambda d: d["roles"]["hand"]["holds"][0]["bodies"][1]["hinge"].update(to="blade"),
            "hinge.to",
            "earlier body",
        ),
        (
            "scissors_grasp",
            lambda d: d["roles"]["hand"]["holds"][0]["bodies"][1]["hinge"].update(range=[0.5, -0.5]),
            "hinge.range",
            "low < high",
        ),
        (
            "curved_handle_grasp",
            lambda d: d["roles"]["hand"]["objects"][0].update(size=[0.01, 0.02, 1.0]),
            "size",
            "loop",
        ),
        ("flat_palm_press", lambda d: d["function"].update(test="wave"), "function.test", "palm_press"),
        ("flat_palm_press", lambda d: d["function"].update(posture="half"), "function.posture", "stretch"),
        ("flat_palm_press", lambda d: d["operator"].pop("close"), "operator.close", "missing"),
        ("flat_palm_press", lambda d: d.update(pair=_data("handover")["pair"]), "pair", "bimanual"),
        ("handover", lambda d: d["pair"]["palms"].pop("left"), "pair.palms", "'left' and 'right'"),
    ],
)
def test_bad_test_fields_name_the_field(tmp_path, name, mutate, field, hint) -> None:
    data = _data(name)
    mutate(data)
    path = write_type(tmp_path, data, "bad")
    with pytest.raises(LibraryError) as caught:
        load_type_file(path)
    assert field in caught.value.field
    assert hint in str(caught.value)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("name", ["scissors_grasp", "handover", "flat_palm_press", "dual_object_grasp"])
def test_test_fields_round_trip(name) -> None:
    data = _data(name)
    kind = parse_type(copy.deepcopy(data), name)
    again = kind.as_dict()
    for key in ("operator", "function", "pair"):
        assert again.get(key) == data.get(key)
    assert again["roles"] == parse_type(json.loads(json.dumps(again)), name).as_dict()["roles"]


def test_a_user_type_without_test_fields_still_loads(tmp_path) -> None:
    data = _data("tip_pinch")
    data["id"] = "old_pinch"
    for key in ("operator",):
        data.pop(key)
    for role in data["roles"].values():
        role.pop("holds", None)
    kind = load_type_file(write_type(tmp_path, data))
    assert kind.operator == {} and not kind.roles["hand"].holds and kind.function is None
