"""The library as retrieval knows it: every type's attribute texts embedded once, and the
word-level facts of its attributes (category head nouns, purpose verbs, part words, size).

Also the noun-phrase helpers that read an object phrase ("watering can" is a can for
watering; "large box" is still a box)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.library import ManipulationType, TypeLibrary
from typetele.retrieval.decompose import _singular, lemma
from typetele.retrieval.embedding import Embedder

FloatArray = npt.NDArray[np.float32]
_WORD = re.compile(r"[a-z]+")
LARGE_WORDS = frozenset(["big", "large", "huge", "bulky", "giant", "oversized", "wide", "heavy", "long"])
SMALL_WORDS = frozenset(["small", "tiny", "little", "mini", "miniature", "narrow", "fine"])
# "thin" and "flat" say shape, not size: a thin ruler is long, a flat card is wide
FLAT_WORDS = frozenset(["thin", "flat", "slim", "flimsy", "sheet", "paper", "plastic"])
# words that grade an object but do not make it another kind of object ("large box" is still a box)
GRADING_WORDS = (
    LARGE_WORDS
    | SMALL_WORDS
    | FLAT_WORDS
    | frozenset(
        [
            "light",
            "medium",
            "heavy",
            "full",
            "empty",
            "hot",
            "cold",
            "wet",
            "dry",
            "old",
            "new",
            "dirty",
            "clean",
            "red",
            "blue",
            "green",
            "yellow",
            "black",
            "white",
            "brown",
            "grey",
            "gray",
            "orange",
            "pink",
            "purple",
            "wooden",
            "metal",
            "glass",
            "ceramic",
            "round",
            "square",
            "open",
            "closed",
            "single",
            "whole",
            "ripe",
        ]
    )
)
QUALIFIERS = frozenset(["with", "without", "of", "from", "on", "in", "for"])
_QUALIFIED = re.compile(r"\s+(?:with|without|of|from|on|in|for)\s+")
SIZE_RANK = {"tiny": 0, "small": 1, "medium": 2, "large": 3, "extra_large": 4}
GENERAL_MATCH = 0.6  # category match when one side names a kind of the other ("can" / "soda can")


def _words(text: str) -> list[str]:
    return _WORD.findall(text.lower())


def noun_phrase(text: str, heads: frozenset[str] = frozenset()) -> tuple[str, frozenset[str]]:
    """The head noun (singular) of a category or object phrase and its kind-making modifiers.

    "pot with two handles" -> ("pot", {}); "watering can" -> ("can", {"watering"}); "large box" -> ("box", {}).
    A closed compound ending in one of ``heads`` is split: "toothbrush" -> ("brush", {"tooth"}).
    """
    words = _words(text)
    for k, w in enumerate(words):
        if w in QUALIFIERS and k > 0:
            words = words[:k]
            break
    if not words:
        return "", frozenset()
    head = _singular(words[-1])
    mods = {_singular(w) for w in words[:-1] if w not in GRADING_WORDS}
    if heads and head not in heads:
        tail = next(
            (h for h in sorted(heads, key=len, reverse=True) if head.endswith(h) and len(head) - len(h) >= 3), ""
        )
        if tail:
            mods.add(head[: -len(tail)])
            head = tail
    sizes = {("large" if w in LARGE_WORDS else "small") for w in words[:-1] if w in LARGE_WORDS | SMALL_WORDS}
    return head, frozenset(mods | {f"<{z}>" for z in sizes})  # a size is a modifier, but never another kind


def category_match(mention: tuple[str, frozenset[str]], category: tuple[str, frozenset[str]]) -> float:
    """How well a category names the mentioned object: 1 the same kind, ``GENERAL_MATCH`` one names a kind
    of the other ("can" and "soda can"), 0 another kind ("watering can" for a soda can) or another noun."""
    head, mods = mention
    c_head, c_mods = category
    if not head or head != c_head:
        return 0.0
    kinds, c_kinds = {w for w in mods if w[0] != "<"}, {w for w in c_mods if w[0] != "<"}
    if kinds == c_kinds or (c_kinds and c_kinds <= kinds):
        match = 1.0  # "big pot" / "pot", "heavy kettle" / "kettle"
    elif not kinds or not c_kinds or kinds & c_kinds:
        match = GENERAL_MATCH  # "pan" / "frying pan", "soda can" / "can"
    else:
        return 0.0  # "soda can" / "watering can"
    if not (c_mods - c_kinds) <= (mods - kinds):
        match = min(match, GENERAL_MATCH)  # "cereal box" / "large box": the category is for a size not said
    return match


@dataclass(frozen=True)
class TypeFacts:
    """The word-level facts of one type's attributes."""

    kind: ManipulationType
    objects: tuple[str, ...]  # object categories, and their bare forms ("cup" of "cup without handle")
    purposes: tuple[str, ...]
    parts: tuple[str, ...]  # contact parts and part geometry
    doc: str  # name, description and all attributes in one text
    posture: str  # hand posture and grasp direction
    object_words: frozenset[str]  # singular nouns of the object categories
    purpose_verbs: frozenset[str]
    size: int  # largest size rank of the representative objects (-1: none)
    categories: tuple[tuple[str, frozenset[str]], ...] = ()  # noun_phrase of each object category
    part_words: frozenset[str] = frozenset()  # singular words of the contact parts
    takes: frozenset[str] = frozenset()  # words of its contact parts, part geometry and category heads
    paired_parts: bool = False  # the contact parts come in twos ("two handles")
    flat: bool = False  # its part geometry is thin or flat ("thin sheet", "thin flat plate")


def type_facts(kind: ManipulationType, heads: frozenset[str] = frozenset()) -> TypeFacts:
    a = kind.attributes
    doc = (
        f"{kind.name}. {kind.description} Hand: {a.hand_posture}. Objects: {', '.join(a.object_categories)}. "
        f"Contact: {', '.join(a.contact_parts)}; {', '.join(a.part_geometry)}. Direction: {a.grasp_direction}. "
        f"Purpose: {', '.join(a.purpose)}."
    )
    sizes = [SIZE_RANK.get(o.size_class, -1) for role in kind.roles.values() for o in role.objects]
    objects = list(a.object_categories)
    for c in a.object_categories:
        bare = _QUALIFIED.split(c.lower(), maxsplit=1)[0].strip()
        if bare and bare != c.lower() and bare not in objects:
            objects.append(bare)  # "cup without handle" is a cup: embedded bare too
    return TypeFacts(
        kind=kind,
        objects=tuple(objects),
        purposes=tuple(a.purpose),
        parts=tuple(a.contact_parts) + tuple(a.part_geometry),
        doc=doc,
        posture=f"{a.hand_posture}; {a.grasp_direction}",
        object_words=frozenset(_singular(w) for c in a.object_categories for w in _words(c)),
        purpose_verbs=frozenset(lemma(w) for p in a.purpose for w in _words(p)[:1]),
        size=max(sizes, default=-1),
        categories=tuple(noun_phrase(c, heads) for c in a.object_categories),
        part_words=frozenset(_singular(w) for p in a.contact_parts for w in _words(p)),
        takes=frozenset(_singular(w) for p in (*a.contact_parts, *a.part_geometry) for w in _words(p))
        | frozenset(noun_phrase(c)[0] for c in a.object_categories),
        paired_parts=any(_words(p)[:1] == ["two"] for p in a.contact_parts),
        flat=any(re.search(r"\b(?:thin|flat)\b.*\b(?:sheet|plate|strip)\b", g) for g in a.part_geometry),
    )


FIELDS = ("objects", "purposes", "parts", "doc", "posture")


class TypeIndex:
    """The library's attribute texts, embedded once: ``matrix`` holds every text's unit vector and
    ``rows[field][i]`` the rows of type ``i``'s texts of that field."""

    def __init__(self, library: TypeLibrary, embedder: Embedder) -> None:
        self.library = library
        self.embedder = embedder
        plain = [type_facts(k) for k in library]
        # single-word category heads: the ends of closed compounds ("tooth|brush", "tea|pot", "basket|ball")
        self.heads = frozenset(h for t in plain for h, _ in t.categories if len(h) >= 3)
        self.types = [type_facts(k, self.heads) for k in library]
        self.ids = [t.kind.id for t in self.types]
        self.bimanual = np.array([t.kind.bimanual for t in self.types])
        self.by_head: dict[str, list[tuple[int, tuple[str, frozenset[str]]]]] = {}  # category head -> (type, np)
        for i, t in enumerate(self.types):
            for category in t.categories:
                self.by_head.setdefault(category[0], []).append((i, category))
        texts: list[str] = []
        self.rows: dict[str, list[np.ndarray]] = {f: [] for f in FIELDS}
        for t in self.types:
            for f in FIELDS:
                values = getattr(t, f)
                values = (values,) if isinstance(values, str) else values
                start = len(texts)
                texts.extend(values)
                self.rows[f].append(np.arange(start, len(texts)))
        self.matrix = embedder.encode(texts)
        # flat row lists per field, for one segment-max over all types: starts of each type's block
        self._order: dict[str, np.ndarray] = {}
        self._starts: dict[str, np.ndarray] = {}
        self._empty: dict[str, np.ndarray] = {}
        for f in FIELDS:
            blocks = [r if len(r) else np.array([0]) for r in self.rows[f]]
            self._order[f] = np.concatenate(blocks)
            self._starts[f] = np.cumsum([0] + [len(b) for b in blocks[:-1]])
            self._empty[f] = np.array([len(r) == 0 for r in self.rows[f]])

    @property
    def dim(self) -> int:
        return int(self.matrix.shape[1])

    def best(self, sims: FloatArray, field: str) -> FloatArray:
        """``(n_types,)`` best of ``sims`` (one cosine per library text) over each type's texts of ``field``."""
        out = np.maximum.reduceat(sims[self._order[field]], self._starts[field])
        out[self._empty[field]] = 0.0
        return out.astype(np.float32)

    def encode(self, texts: Sequence[str]) -> dict[str, FloatArray]:
        """Each distinct text of ``texts`` with its unit vector ``(dim,)``."""
        unique = list(dict.fromkeys(texts))
        vectors = self.embedder.encode(unique) if unique else np.zeros((0, self.dim), np.float32)
        return dict(zip(unique, vectors, strict=True))

    def purpose_similarity(self, vector: FloatArray) -> FloatArray:
        """``(n_types,)`` best cosine of ``vector (dim,)`` to each type's purposes (the console's type ranking)."""
        return self.best(self.matrix @ vector, "purposes")
