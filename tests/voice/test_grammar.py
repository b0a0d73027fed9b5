from __future__ import annotations

import pytest

from typetele.errors import UnknownNameError
from typetele.library import TypeLibrary
from typetele.retrieval import RetrievalError
from typetele.voice.grammar import CommandGrammar


@pytest.fixture(scope="module")
def grammar():
    return CommandGrammar(TypeLibrary.load([]))


@pytest.mark.parametrize(
    "said, side, type_id",
    [
        ("Switch left to tip pinch.", "left", "tip_pinch"),
        ("switch the right hand to Thick Cylinder Grasp", "right", "thick_cylinder_grasp"),
        ("change right to the three-finger load-bearing wrap", "right", "three_finger_load_bearing_wrap"),
        ("Set left hand to none", "left", None),
        ("switch right to hold and twist", "both", "hold_and_twist"),  # bimanual: both hands
        ("switch left to tip binge", "left", "tip_pinch"),  # a transcription slip
    ],
)
def test_switch(grammar, said, side, type_id):
    command = grammar.parse(said)
    assert (command.action, command.side, command.type_id) == ("switch", side, type_id)


@pytest.mark.parametrize(
    "said, action",
    [
        ("Next step.", "next"),
        ("next", "next"),
        ("go to the next step", "next"),
        ("Previous step", "previous"),
        ("go back", "previous"),
        ("Stop!", "stop"),
        ("emergency stop", "stop"),
        ("halt now", "stop"),
    ],
)
def test_navigation_and_stop(grammar, said, action):
    assert grammar.parse(said).action == action


def test_anything_else_is_a_task(grammar):
    command = grammar.parse("Pick up the kettle and pour water into the cup.")
    assert command.action == "task" and command.text == "Pick up the kettle and pour water into the cup."
    assert grammar.parse("stop the kettle from tipping over").action == "task"


def test_errors(grammar):
    with pytest.raises(UnknownNameError, match="Valid: "):
        grammar.parse("switch left to quantum banana")
    with pytest.raises(RetrievalError, match="one-hand"):
        grammar.parse("switch both hands to tip pinch")
    with pytest.raises(RetrievalError, match="nothing was said"):
        grammar.parse(" ... ")
