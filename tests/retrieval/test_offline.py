"""Behaviour of the offline retriever on commands outside the evaluation set."""

from __future__ import annotations

import pytest

from typetele.retrieval import RetrievalError


def types(plan):
    return [(s.left, s.right) for s in plan.steps]


def test_default_right_hand_acts(offline):
    plan = offline.retrieve("grab the orange from the counter")
    assert types(plan) == [(None, "power_sphere_grasp")]
    assert plan.backend == "offline"


def test_explicit_hands_win(offline):
    plan = offline.retrieve("Hold the glass with the left hand and the pen with the right hand")
    ((left, right),) = types(plan)
    assert left == "thick_cylinder_grasp" and right == "writing_tripod"


def test_left_takes_the_object_held_at_the_same_time(offline):
    plan = offline.retrieve("hold the ribbon and cut it with the shears")
    last = plan.steps[-1]
    assert last.right == "scissors_grasp"
    assert last.left in ("finger_clamp", "tip_pinch", "lateral_pinch")


def test_bimanual_cue_takes_both_hands(offline):
    plan = offline.retrieve("carry the huge storage crate with both hands")
    (step,) = plan.steps
    assert step.left == step.right and step.left in ("bimanual_squeeze", "bimanual_handle_lift")


def test_handover_only_when_said(offline):
    assert "handover" not in offline.retrieve("pick up the bottle").type_ids
    assert "handover" in offline.retrieve("pick up the bottle and pass it to the other hand").type_ids


@pytest.mark.parametrize(
    "command, expected",
    [
        ("spray the weeds with the water gun", "trigger_grasp"),
        ("ring the doorbell", "index_poke"),
        ("write a shopping list with the marker", "writing_tripod"),
        ("press the pump of the shampoo bottle", "pump_press_grasp"),
        pytest.param(
            "put the soda can in the fridge",
            "thick_cylinder_grasp",
            marks=pytest.mark.xfail(strict=True, reason="known weakness: 'can' embeds near 'watering can'"),
        ),
        ("lift the saucepan by its long handle", "three_finger_load_bearing_wrap"),
    ],
)
def test_actions_and_objects_not_in_the_eval_set(offline, command, expected):
    assert expected in offline.retrieve(command).type_ids


def test_sequence_gives_one_step_per_object(offline):
    plan = offline.retrieve("pick up the needle, then pick up the apple, then press the button")
    assert plan.type_ids == ("tip_pinch", "power_sphere_grasp", "index_poke")
    assert len(plan.steps) == 3


def test_objects_in_view_ground_a_goal(offline):
    plan = offline.retrieve("make breakfast", objects=["frying pan", "spatula"])
    assert len(plan.steps) == 2
    assert plan.type_ids[0] in ("three_finger_load_bearing_wrap", "small_diameter_wrap")


def test_deterministic(offline):
    command = "open the jar of pickles, then pour them into the bowl"
    assert offline.retrieve(command) == offline.retrieve(command)


def test_empty_and_objectless_commands_are_errors(offline):
    with pytest.raises(RetrievalError, match="empty"):
        offline.retrieve("   ")
    with pytest.raises(RetrievalError, match="no action or object"):
        offline.retrieve("hmm")
