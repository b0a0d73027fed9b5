"""Score library types against an object mention: embeddings over the attribute texts plus
structured cues (exact object categories, purpose verbs, size words, body-part words)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from typetele.library import ManipulationType, TypeLibrary
from typetele.retrieval.decompose import BODY, Mention, _singular, lemma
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

# weights of the score components (embedding similarities are cosines in [-1, 1])
W_OBJECT, W_ACTION, W_PART, W_DOC = 0.45, 0.25, 0.10, 0.20
W_PART_SAID = 0.30  # when the command names the part ("by its handle"), it weighs more
B_CATEGORY, B_HEAD, B_VERB, B_BODY, B_SIZE, B_BODY_CONTACT = 0.12, 0.06, 0.08, 0.05, 0.05, 0.12
B_VARIANTS = 0.03  # per further category with the same head noun ("button", "small button", "elevator button")
B_PART_WORD, B_PART_PAIR, B_FLAT = 0.06, 0.10, 0.06
MODIFIER_OF = 0.8  # cosine kept for a category that names the object only as a modifier ("nail gun")
PART_MISMATCH = 0.6  # object evidence kept for a type that does not take the part said ("by its handles")
GENERAL_MATCH = 0.6  # share of B_CATEGORY when one side names a kind of the other ("can" / "soda can")
# "with the palm", "on the upturned palm", "with the side of the hand": the hand itself is the tool
BODY_CONTACT = re.compile(
    r"\b(?:with|on|using|by)\s+(?:the\s+|my\s+|your\s+|its\s+|one\s+)?(?:\w+\s+)?"
    r"(palm|side|edge|fingertip|knuckles|finger)\b"
)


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
class _TypeText:
    kind: ManipulationType
    objects: tuple[str, ...]
    purposes: tuple[str, ...]
    parts: tuple[str, ...]
    doc: str
    object_words: frozenset[str]  # singular nouns of the object categories
    purpose_verbs: frozenset[str]
    posture_words: frozenset[str]
    size: int  # largest size rank of the representative objects (-1: none)
    categories: tuple[tuple[str, frozenset[str]], ...] = ()  # noun_phrase of each object category
    part_words: frozenset[str] = frozenset()  # singular words of the contact parts
    takes: frozenset[str] = frozenset()  # words of its contact parts, part geometry and category heads
    paired_parts: bool = False  # the contact parts come in twos ("two handles")
    flat: bool = False  # its part geometry is thin or flat ("thin sheet", "thin flat plate")


def _type_text(kind: ManipulationType) -> _TypeText:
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
    return _TypeText(
        kind=kind,
        objects=tuple(objects),
        purposes=tuple(a.purpose),
        parts=tuple(a.contact_parts) + tuple(a.part_geometry),
        doc=doc,
        object_words=frozenset(_singular(w) for c in a.object_categories for w in _words(c)),
        purpose_verbs=frozenset(lemma(w) for p in a.purpose for w in _words(p)[:1]),
        posture_words=frozenset(_singular(w) for w in _words(f"{a.hand_posture} {kind.description}")) & BODY
        | frozenset(w for w in _words(f"{a.hand_posture} {kind.description}") if w in BODY),
        size=max(sizes, default=-1),
        categories=tuple(noun_phrase(c) for c in a.object_categories),
        part_words=frozenset(_singular(w) for p in a.contact_parts for w in _words(p)),
        takes=frozenset(_singular(w) for p in (*a.contact_parts, *a.part_geometry) for w in _words(p))
        | frozenset(noun_phrase(c)[0] for c in a.object_categories),
        paired_parts=any(_words(p)[:1] == ["two"] for p in a.contact_parts),
        flat=any(re.search(r"\b(?:thin|flat)\b.*\b(?:sheet|plate|strip)\b", g) for g in a.part_geometry),
    )


@dataclass
class Query:
    """What one mention asks of a type; texts are embedded in one batch."""

    mention: Mention
    object_text: str
    action_text: str
    part_text: str | None
    clause_text: str
    head_text: str | None = None  # the head noun alone, when the object text has modifiers


class TypeIndex:
    """The library's attribute texts, embedded once, and the scoring of queries against them."""

    def __init__(self, library: TypeLibrary, embedder: Embedder) -> None:
        self.library = library
        self.embedder = embedder
        types = [_type_text(k) for k in library]
        # single-word category heads: the ends of closed compounds ("tooth|brush", "tea|pot", "basket|ball")
        self.heads = frozenset(h for t in types for h, _ in t.categories if len(h) >= 3)
        self.types = [
            replace(t, categories=tuple(noun_phrase(c, self.heads) for c in t.kind.attributes.object_categories))
            for t in types
        ]
        self.ids = [t.kind.id for t in self.types]
        self.bimanual = np.array([t.kind.bimanual for t in self.types])
        self.non_grasp = np.array([t.kind.category == "non_grasp" for t in self.types])
        texts: list[str] = []
        self._slices: dict[str, list[slice]] = {"objects": [], "purposes": [], "parts": []}
        for t in self.types:
            for field in ("objects", "purposes", "parts"):
                start = len(texts)
                texts.extend(getattr(t, field))
                self._slices[field].append(slice(start, len(texts)))
        doc_start = len(texts)
        texts.extend(t.doc for t in self.types)
        self._modifier_rows: dict[str, list[int]] = {}  # word -> object rows where it only modifies the head
        for t, sl in zip(self.types, self._slices["objects"], strict=True):
            for row, text in zip(range(sl.start, sl.stop), t.objects, strict=True):
                c_head, _ = noun_phrase(text)
                for w in {_singular(w) for w in _words(_QUALIFIED.split(text.lower(), maxsplit=1)[0])[:-1]}:
                    if w != c_head:
                        self._modifier_rows.setdefault(w, []).append(row)
        matrix = embedder.encode(texts)
        self._matrix = matrix
        self._docs = matrix[doc_start:]

    def encode(self, texts: Sequence[str]) -> dict[str, FloatArray]:
        unique = list(dict.fromkeys(texts))
        vectors = self.embedder.encode(unique) if unique else np.zeros((0, self._matrix.shape[1]), np.float32)
        return dict(zip(unique, vectors, strict=True))

    def _max_sim(self, vector: FloatArray, field: str) -> FloatArray:
        sims = self._matrix @ vector
        return np.array([sims[s].max() if s.stop > s.start else 0.0 for s in self._slices[field]], dtype=np.float32)

    def purpose_similarity(self, vector: FloatArray) -> FloatArray:
        """(n_types,) best cosine of ``vector`` to each type's purposes."""
        return self._max_sim(vector, "purposes")

    def _object_similarity(self, query: Query, vectors: dict[str, FloatArray]) -> FloatArray:
        """Best category cosine per type; with a compound ("soda can"), the head noun alone counts half, so
        that the kind of object ("can") weighs as much as what it is for ("soda")."""
        sims = self._matrix @ vectors[query.object_text]
        if query.head_text and query.head_text in vectors:
            sims = np.maximum(sims, 0.5 * (sims + self._matrix @ vectors[query.head_text]))
        head, _ = noun_phrase(query.object_text, self.heads)
        rows = self._modifier_rows.get(head)
        if rows is not None:  # "nail" is not a "nail gun", "bottle" not a "bottle cap": another object
            sims = sims.copy()
            sims[rows] *= MODIFIER_OF
        return np.array([sims[sl].max() if sl.stop > sl.start else 0.0 for sl in self._slices["objects"]], np.float32)

    def score(self, query: Query, vectors: dict[str, FloatArray]) -> FloatArray:
        """(n_types,) score of every type for ``query``; higher is better."""
        m = query.mention
        obj = self._object_similarity(query, vectors)
        act = self._max_sim(vectors[query.action_text], "purposes")
        doc = self._docs @ vectors[query.clause_text]
        part = self._max_sim(vectors[query.part_text], "parts") if query.part_text else np.zeros_like(obj)
        if query.part_text:  # the part said ("by its handle") against the types' contact parts
            score = (W_OBJECT - W_PART_SAID + W_PART) * obj + W_PART_SAID * part
        else:  # the object's own shape against the types' part geometry ("button": "small button")
            score = W_OBJECT * obj + W_PART * self._max_sim(vectors[query.object_text], "parts")
        score = score + W_ACTION * act + W_DOC * doc
        clause_words = {_singular(w) for w in _words(query.clause_text)}
        modifiers = set(m.modifiers) | set(_words(query.object_text))
        body_contact = set(BODY_CONTACT.findall(query.clause_text.lower()))
        wants_large = bool(modifiers & LARGE_WORDS)
        wants_small = bool(modifiers & SMALL_WORDS)
        wants_flat = bool(modifiers & {"thin", "flat", "slim", "flimsy"})
        mention_np = noun_phrase(query.object_text, self.heads) if m.relation != "implicit" else ("", frozenset())
        part_words = [_singular(w) for w in _words(m.part or "")]
        part_head = part_words[-1] if part_words else ""
        part_pair = bool(part_words) and (
            "two" in part_words or "both" in part_words or (m.part or "").rstrip().endswith("s")
        )
        for i, t in enumerate(self.types):
            matches = sorted((category_match(mention_np, c) for c in t.categories), reverse=True)
            best = matches[0] if matches else 0.0
            if part_head and part_head not in t.takes:
                # the command says which part to take; a type that takes another is not backed by its objects
                score[i] -= (1 - PART_MISMATCH) * (W_OBJECT - W_PART_SAID + W_PART) * obj[i]
                best *= PART_MISMATCH
            score[i] += B_CATEGORY * best
            score[i] += B_VARIANTS * sum(1 for x in matches[1:3] if x > 0)
            if m.verb and lemma(m.verb) in t.purpose_verbs:
                score[i] += B_VERB
            score[i] += B_BODY * len(clause_words & t.posture_words - {"hand", "hands", "finger", "fingers"})
            if body_contact and t.kind.category == "non_grasp" and body_contact & t.posture_words:
                score[i] += B_BODY_CONTACT
            if part_head and part_head in t.part_words:
                score[i] += B_PART_WORD  # "by its handle": a type that takes a handle
                if part_pair and t.paired_parts:
                    score[i] += B_PART_PAIR  # "by its two side handles"
            if wants_flat and t.flat:
                score[i] += B_FLAT
            if t.size >= 0 and wants_large:
                score[i] += B_SIZE * (t.size - 2) / 2
            if t.size >= 0 and wants_small:
                score[i] += B_SIZE * (2 - t.size) / 2
        return score
