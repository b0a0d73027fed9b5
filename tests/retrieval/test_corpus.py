"""The generated training corpus (no model needed)."""

from __future__ import annotations

from collections import Counter

from typetele.retrieval.corpus import CorpusGenerator, generate
from typetele.retrieval.evaluation import load_environments


def test_the_same_seed_gives_the_same_corpus_and_another_seed_another(library):
    a, b, c = generate(library, 50, seed=1), generate(library, 50, seed=1), generate(library, 50, seed=2)
    assert [s.command for s in a] == [s.command for s in b]
    assert [s.command for s in a] != [s.command for s in c]


def test_every_label_is_a_library_type_and_every_family_is_drawn(library):
    samples = generate(library, 1500, seed=0)
    ids = set(library.ids)
    assert all(set(t.types) <= ids and t.types for s in samples for t in s.targets)
    families = Counter(f for s in samples for f in s.family.split("+"))
    assert set(CorpusGenerator.FAMILIES) <= set(families)
    styles = Counter(s.style for s in samples)
    assert styles["spoken"] > 400 and styles["written"] > 400
    used = {t for s in samples for target in s.targets for t in target.types}
    assert used == ids  # every type of the library is taught


def test_spoken_commands_carry_the_noise_of_transcripts(library):
    spoken = [s.command for s in generate(library, 1500, seed=3) if s.style == "spoken"]
    assert all(c == c.lower() and "." not in c and "," not in c for c in spoken)
    words = Counter(w for c in spoken for w in c.split())
    assert words["um"] + words["uh"] > 30 and words["u"] + words["ur"] > 10


def test_the_robot_exclusive_contexts_are_labelled_with_their_types(library):
    samples = generate(library, 3000, seed=4)
    by_family = {}
    for s in samples:
        by_family.setdefault(s.family, []).append(s)
    assert all(t.types == ("dual_object_grasp",) for s in by_family["dual"] for t in s.targets)
    assert all(t.types == ("handover",) for s in by_family["handover"] for t in s.targets)
    assert all(t.types == ("palm_up_support",) for s in by_family["support"] for t in s.targets)
    assert all(t.types == ("bimanual_handle_lift",) for s in by_family["two_handles"] for t in s.targets)


def test_no_held_out_command_is_in_the_corpus(library):
    """The held-out set was written apart from the corpus: none of its commands can be generated."""
    corpus = {s.command.lower().strip(" .?") for s in generate(library, 24000, seed=0)}
    heldout = {e.command.lower().strip(" .?") for e in load_environments("heldout", library)}
    assert not corpus & heldout
