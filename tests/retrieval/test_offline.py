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
        ("put the soda can in the fridge", "thick_cylinder_grasp"),  # a soda can is a can, not a watering can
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


def test_empty_commands_are_errors(offline):
    with pytest.raises(RetrievalError, match="empty"):
        offline.retrieve("   ")


@pytest.mark.parametrize("command", ["hmm", "the thing over there", "??", "make it nice"])
def test_every_command_gets_a_plan_with_a_stated_confidence(offline, command):
    plan = offline.retrieve(command)
    assert len(plan.steps) >= 1 and plan.type_ids
    if "whole command" in plan.steps[0].description:
        assert any("confidence" in w for w in plan.warnings)
        assert "confidence" in plan.steps[0].description


@pytest.mark.parametrize(
    "command, expected",
    [
        # the head noun decides the kind; a category that only shares a modifier does not ("nail" / "nail gun")
        ("grab the beer can from the cooler", {"thick_cylinder_grasp"}),
        ("carry the watering can to the roses", {"curved_handle_grasp", "three_finger_load_bearing_wrap"}),
        # thin and flat say shape, not size
        ("pick up the thin metal ruler", {"finger_clamp", "lateral_pinch"}),
        # a grasp verb asks for a grasp, not a press ("box" is also a thing to press shut)
        ("grab the box of crackers from the shelf", {"wide_span_grasp", "thick_cylinder_grasp"}),
        # a two-hand type nobody asked for must at least be for the action said
        ("squeeze the tube of hand cream", {"soft_object_grasp", "thick_cylinder_grasp"}),
    ],
)
def test_object_heads_and_shapes(offline, command, expected):
    assert set(offline.retrieve(command).type_ids) <= expected


def test_two_handles_with_both_hands_is_a_handle_lift(offline):
    plan = offline.retrieve("lift the plastic crate by its two side handles")
    assert plan.type_ids == ("bimanual_handle_lift",)


def test_part_said_picks_a_type_that_takes_it(offline):
    assert offline.retrieve("lift the saucepan by its handle").type_ids[0] in (
        "three_finger_load_bearing_wrap",
        "small_diameter_wrap",
    )


def test_same_hand_without_letting_go(offline):
    plan = offline.retrieve(
        "pick up the pen with your right hand, then take the pencil in the same hand without letting go"
    )
    assert plan.steps[-1].right == "dual_object_grasp"
    assert plan.steps[-1].left is None


@pytest.mark.parametrize(
    "command",
    ["scrub the pan with the sponge", "could you fold the towel", "I want to swing the racket", "water the plants"],
)
def test_unlisted_and_noun_like_verbs_still_plan(offline, command):
    assert offline.retrieve(command).steps


def test_objects_out_of_a_container_are_not_taken(offline):
    plan = offline.retrieve("take the keys out of the bowl")
    assert plan.type_ids == ("lateral_pinch",)


def test_handing_to_a_person_is_not_a_handover(offline):
    assert "handover" not in offline.retrieve("hand me the cup").type_ids


def test_a_tool_for_the_free_hand_that_is_named(offline):
    plan = offline.retrieve("hold the lid with your left hand and stir the soup with your right hand")
    last = plan.steps[-1]
    assert last.left is not None and last.right is not None


@pytest.mark.parametrize(
    "command",
    [
        "um hold the flashlight",
        "can u grab the cup",
        "poor the tea",
        "jot down the address with the pen",
        "pick up the cup and put it back",
        "uh so like grab the remote for me",
    ],
)
def test_spoken_commands_plan(offline, command):
    plan = offline.retrieve(command)
    assert plan.steps and not any("whole command" in s.description for s in plan.steps)


def test_a_misheard_verb_is_read_as_the_verb(offline):
    assert offline.retrieve("poor the tea from the teapot").type_ids[0] in (
        "curved_handle_grasp",
        "thick_cylinder_grasp",
    )


def test_a_clause_without_action_or_object_adds_no_type(offline):
    plan = offline.retrieve("it's closed, open the jar")
    assert set(plan.type_ids) <= {"hold_and_twist", "power_disk_grasp", "thick_cylinder_grasp"}


@pytest.mark.parametrize(
    "command",
    [
        "pick up the two test tubes in one hand",
        "grab the salt and pepper shakers in one hand",
        "carry two bottles in your right hand",
    ],
)
def test_two_objects_in_one_hand(offline, command):
    plan = offline.retrieve(command)
    assert "dual_object_grasp" in plan.type_ids
    step = next(s for s in plan.steps if "dual_object_grasp" in (s.left, s.right))
    assert (step.left is None) != (step.right is None)  # one hand


def test_the_other_hand_is_a_handover(offline):
    plan = offline.retrieve("pick up the phone and put it in your other hand")
    assert "handover" in plan.type_ids


@pytest.mark.parametrize(
    "command, expected",
    [
        ("lift the pot by both handles", {"bimanual_handle_lift"}),
        ("carry the cake plate from underneath", {"palm_up_support"}),
        ("brush the crumbs off the table", {"edge_sweep"}),
        ("spray the plants with the spray bottle", {"trigger_grasp"}),
        ("press the pump on the lotion bottle", {"pump_press_grasp"}),
        ("lift the heavy frying pan by its handle", {"three_finger_load_bearing_wrap", "small_diameter_wrap"}),
        ("pick up the big pizza box by its edges", {"wide_span_grasp"}),
    ],
)
def test_the_type_the_task_needs(offline, command, expected):
    assert set(offline.retrieve(command).type_ids) & expected


def test_two_hands_said_for_two_objects_are_not_one_hand(offline):
    plan = offline.retrieve("hold the cup with your left hand and the pen with your right hand")
    assert "dual_object_grasp" not in plan.type_ids
    assert plan.steps[-1].left is not None and plan.steps[-1].right is not None


def test_a_user_type_the_reranker_never_saw_can_be_retrieved(library, tmp_path):
    """A type added to the library after training is scored from its attributes alone."""
    import json
    from importlib import resources

    from typetele.library import TypeLibrary
    from typetele.retrieval.offline import OfflineRetriever

    source = json.loads(resources.files("typetele.library").joinpath("types", "tip_pinch.json").read_text())
    source.update(id="egg_cradle", name="Egg Cradle")
    source["attributes"]["object_categories"] = ["raw egg", "quail egg", "egg"]
    source["attributes"]["purpose"] = ["cradle an egg", "carry eggs"]
    (tmp_path / "egg_cradle.json").write_text(json.dumps(source))
    extended = TypeLibrary.load([tmp_path])
    plan = OfflineRetriever(extended).retrieve("cradle the raw egg")
    assert plan.steps and plan.type_ids


def test_the_consoles_type_ranking_reads_the_retrievers_index(offline, library):
    """The console's type switch ranks by the same index (typetele.viewer.ranking)."""
    from typetele.viewer.ranking import TypeRanker

    ranked = TypeRanker(library, index=offline.index).rank("write a note with the pen")
    assert set(ranked) == set(library.ids)
    assert ranked.index("writing_tripod") < ranked.index("bimanual_handle_lift")
    assert TypeRanker(library, index=offline.index).rank("lift it", planned="tip_pinch")[0] == "tip_pinch"
