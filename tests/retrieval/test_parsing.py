from __future__ import annotations

import json

import pytest

from typetele.retrieval import ParseError
from typetele.retrieval.names import NameResolver
from typetele.retrieval.parsing import AnswerParser


@pytest.fixture(scope="module")
def parser(library):
    return AnswerParser(NameResolver(library))


def test_paper_gpt4o_example(parser, paper_answer, paper_ids):
    parsed = parser.parse(paper_answer)
    assert parsed.format == "text"
    assert [(left, right) for _, left, right in parsed.steps] == paper_ids
    assert parsed.steps[0][0].startswith("Pick up the pan with the pancake")
    assert parsed.warnings == []


def test_one_line_steps_and_markdown(parser):
    answer = (
        "The task is divided into 2 steps:\n**Step 1:** Grab the bottle.\n**Step 2:** Spray.\n"
        "The types in each step are:\n"
        "Step 1:  Left type: None  Right type: Thick Cylinder Grasp\n"
        "Step 2:  Left type: None  Right type: **Trigger Grasp** (pull the trigger)\n"
    )
    parsed = parser.parse(answer)
    assert [(left, right) for _, left, right in parsed.steps] == [
        (None, "thick_cylinder_grasp"),
        (None, "trigger_grasp"),
    ]
    assert parsed.steps[1][0] == "Spray."


def test_step_count_mismatch_is_a_warning(parser):
    answer = (
        "The task is divided into 3 steps:\nStep 1: Poke.\n"
        "The types in each step are:\nStep 1: Left type: None Right type: Index Poke"
    )
    assert parser.parse(answer).warnings


def test_both_hands_line(parser):
    parsed = parser.parse("Step 1: lift the box\nBoth hands: Bimanual Squeeze")
    assert parsed.steps[0][1:] == ("bimanual_squeeze", "bimanual_squeeze")


def test_json_answer_in_a_fence(parser):
    body = {
        "steps": [
            {"description": "cut", "left": "Scissors Grasp", "right": "side finger clamp"},
            {"description": "drop", "left": None, "right": "none"},
        ]
    }
    parsed = parser.parse(f"Here you go:\n```json\n{json.dumps(body)}\n```")
    assert parsed.format == "json"
    assert [(left, right) for _, left, right in parsed.steps] == [("scissors_grasp", "finger_clamp"), (None, None)]


def test_continuation_without_a_name_keeps_the_previous_type(parser):
    answer = "Step 1: Left type: None Right type: Tip Pinch\nStep 2: Left type: None Right type: same as before"
    assert parser.parse(answer).steps[1][2] == "tip_pinch"


@pytest.mark.parametrize(
    "answer",
    [
        "",
        "I'm sorry, I cannot help with that.",
        "Step 1: Left type: Banana Hammer Right type: Moon Grip",
        '{"steps": []}',
        '{"steps": [{"description": "x", "left": 5}]}',
    ],
)
def test_nonsense_is_a_parse_error(parser, answer):
    with pytest.raises(ParseError):
        parser.parse(answer)
