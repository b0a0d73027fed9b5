"""Normalising spoken and typed commands (no model needed)."""

from __future__ import annotations

import pytest

from typetele.retrieval.spoken import VerbRepair, normalise_command, normalise_words, sound_key


@pytest.mark.parametrize(
    "said, read",
    [
        ("um hold the flashlight", "hold the flashlight"),
        ("can u grab the cup", "can you grab the cup"),
        ("Okay so like grab the orange juice from the fridge", "grab the orange juice from the fridge"),
        ("could you like press the button", "could you press the button"),
        ("hey robot pass me the banana", "pass me the banana"),
        ("gimme ur keys pls", "give me your keys"),
        ("it's closed, open the jar", "it is closed, open the jar"),
        ("pick up the the cup", "pick up the cup"),
        ("you know, grab the mug", "grab the mug"),
    ],
)
def test_fillers_texting_and_contractions(said, read):
    assert normalise_command(said) == read


def test_what_is_meant_is_kept():
    # "like" as a verb or a comparison, "would like", "kind of" as a noun phrase stay
    assert normalise_command("I would like you to pour the tea") == "i would like you to pour the tea"
    assert normalise_command("grab things like cups") == "grab things like cups"
    assert normalise_command("hand me that kind of spoon") == "hand me that kind of spoon"


@pytest.mark.parametrize(
    "said, read",
    [
        ("poor the tea", "pour the tea"),
        ("lift the heavy kettle and poor some water", "lift the heavy kettle and pour some water"),
        ("then pic up the ball", "then pick up the ball"),
    ],
)
def test_misheard_verbs_are_repaired_where_a_verb_stands(said, read):
    assert normalise_command(said) == read


def test_a_word_that_sounds_like_a_verb_is_left_alone_elsewhere():
    # "poor" is an adjective here: no verb slot before it
    assert normalise_command("give the poor dog a treat") == "give the poor dog a treat"
    assert normalise_command("hold the cup in your left hand") == "hold the cup in your left hand"


def test_sound_key_merges_spellings_of_one_sound():
    assert sound_key("poor") == sound_key("pour") == sound_key("pore")
    assert sound_key("wring") == sound_key("ring")
    assert sound_key("knead") == sound_key("need")
    assert sound_key("pour") != sound_key("press")


def test_repair_picks_the_closest_known_verb_or_none():
    repair = VerbRepair(["pour", "press", "grab"])
    assert repair.repair("poor") == "pour"
    assert repair.repair("grap") is None or repair.repair("grap") == "grab"
    assert repair.repair("table") is None
    assert repair.repair("pour") is None  # already a verb


def test_normalise_words_for_the_voice_grammar():
    assert normalise_words("Um, switch LEFT to tip pinch!") == "switch left to tip pinch"
    assert normalise_words("uh next step please") == "next step"
