from __future__ import annotations

import pytest

from typetele.errors import UnknownNameError
from typetele.retrieval import RetrievalError, build_plan, plan_from_dict
from typetele.retrieval.plan import make_step


def test_bimanual_type_fills_both_hands_with_roles(library):
    step = make_step("open the jar", None, "hold_and_twist", library)
    assert (step.left, step.right) == ("hold_and_twist", "hold_and_twist")
    plan = build_plan("open the jar", "offline", [("open the jar", "hold_and_twist", None)], library)
    assert plan.roles(0, library) == {"left": "holder", "right": "twister"}


def test_single_hand_roles_and_idle_hand(library):
    plan = build_plan("c", "offline", [("pick", None, "tip_pinch")], library)
    assert plan.roles(0, library) == {"left": None, "right": "hand"}
    assert plan.type_ids == ("tip_pinch",)
    assert plan.uses() == [(0, "right", "tip_pinch")]


def test_unknown_id_names_close_matches(library):
    with pytest.raises(UnknownNameError, match="tip_pinch"):
        make_step("x", "tip_pnch", None, library)


def test_bimanual_type_conflicting_with_other_hand(library):
    with pytest.raises(RetrievalError, match="takes both hands"):
        make_step("x", "handover", "tip_pinch", library)


def test_json_round_trip(library):
    plan = build_plan("cut", "offline", [("cut the strip", "scissors_grasp", "finger_clamp")], library)
    data = plan.as_dict()
    assert data == {
        "command": "cut",
        "backend": "offline",
        "steps": [{"description": "cut the strip", "left": "scissors_grasp", "right": "finger_clamp"}],
    }
    assert plan_from_dict(data, library) == plan


@pytest.mark.parametrize(
    "data, message",
    [
        ([], "JSON object"),
        ({"command": "c", "backend": "b"}, "'steps'"),
        ({"command": "c", "backend": "b", "steps": [{"left": None}]}, "steps\\[0\\]"),
        ({"command": "c", "backend": "b", "steps": [{"description": "d", "left": 3}]}, "steps\\[0\\].left"),
    ],
)
def test_bad_plan_json_names_the_field(library, data, message):
    with pytest.raises(RetrievalError, match=message):
        plan_from_dict(data, library)
