"""Score library types against an object mention: embeddings over the attribute texts plus
structured cues (exact object categories, purpose verbs, size words, body-part words)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.library import ManipulationType, TypeLibrary
from typetele.retrieval.decompose import BODY, Mention, _singular, lemma
from typetele.retrieval.embedding import Embedder

FloatArray = npt.NDArray[np.float32]
_WORD = re.compile(r"[a-z]+")
LARGE_WORDS = frozenset(["big", "large", "huge", "bulky", "giant", "oversized", "wide", "heavy", "long"])
SMALL_WORDS = frozenset(["small", "tiny", "little", "thin", "mini", "miniature", "slim", "narrow", "fine"])
SIZE_RANK = {"tiny": 0, "small": 1, "medium": 2, "large": 3, "extra_large": 4}

# weights of the score components (embedding similarities are cosines in [-1, 1])
W_OBJECT, W_ACTION, W_PART, W_DOC = 0.45, 0.25, 0.10, 0.20
W_PART_SAID = 0.20  # when the command names the part ("by its handle"), it weighs more
B_CATEGORY, B_HEAD, B_VERB, B_BODY, B_SIZE, B_BODY_CONTACT = 0.12, 0.06, 0.08, 0.05, 0.05, 0.12
# "with the palm", "on the upturned palm", "with the side of the hand": the hand itself is the tool
BODY_CONTACT = re.compile(
    r"\b(?:with|on|using|by)\s+(?:the\s+|my\s+|your\s+|its\s+|one\s+)?(?:\w+\s+)?"
    r"(palm|side|edge|fingertip|knuckles|finger)\b"
)


def _words(text: str) -> list[str]:
    return _WORD.findall(text.lower())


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


def _type_text(kind: ManipulationType) -> _TypeText:
    a = kind.attributes
    doc = (
        f"{kind.name}. {kind.description} Hand: {a.hand_posture}. Objects: {', '.join(a.object_categories)}. "
        f"Contact: {', '.join(a.contact_parts)}; {', '.join(a.part_geometry)}. Direction: {a.grasp_direction}. "
        f"Purpose: {', '.join(a.purpose)}."
    )
    sizes = [SIZE_RANK.get(o.size_class, -1) for role in kind.roles.values() for o in role.objects]
    return _TypeText(
        kind=kind,
        objects=tuple(a.object_categories),
        purposes=tuple(a.purpose),
        parts=tuple(a.contact_parts) + tuple(a.part_geometry),
        doc=doc,
        object_words=frozenset(_singular(w) for c in a.object_categories for w in _words(c)),
        purpose_verbs=frozenset(lemma(w) for p in a.purpose for w in _words(p)[:1]),
        posture_words=frozenset(_singular(w) for w in _words(f"{a.hand_posture} {kind.description}")) & BODY
        | frozenset(w for w in _words(f"{a.hand_posture} {kind.description}") if w in BODY),
        size=max(sizes, default=-1),
    )


@dataclass
class Query:
    """What one mention asks of a type; texts are embedded in one batch."""

    mention: Mention
    object_text: str
    action_text: str
    part_text: str | None
    clause_text: str


class TypeIndex:
    """The library's attribute texts, embedded once, and the scoring of queries against them."""

    def __init__(self, library: TypeLibrary, embedder: Embedder) -> None:
        self.library = library
        self.embedder = embedder
        self.types = [_type_text(k) for k in library]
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

    def score(self, query: Query, vectors: dict[str, FloatArray]) -> FloatArray:
        """(n_types,) score of every type for ``query``; higher is better."""
        m = query.mention
        obj = self._max_sim(vectors[query.object_text], "objects")
        act = self._max_sim(vectors[query.action_text], "purposes")
        doc = self._docs @ vectors[query.clause_text]
        part = self._max_sim(vectors[query.part_text], "parts") if query.part_text else np.zeros_like(obj)
        w_part = W_PART_SAID if query.part_text else 0.0
        score = (W_OBJECT - w_part + W_PART) * obj + W_ACTION * act + W_DOC * doc + w_part * part
        head_words = {_singular(w) for w in _words(m.head)}
        phrase = " ".join(_words(query.object_text))
        clause_words = {_singular(w) for w in _words(query.clause_text)}
        modifiers = set(m.modifiers) | set(_words(query.object_text))
        body_contact = set(BODY_CONTACT.findall(query.clause_text.lower()))
        wants_large = bool(modifiers & LARGE_WORDS)
        wants_small = bool(modifiers & SMALL_WORDS)
        for i, t in enumerate(self.types):
            if any(c.lower() in phrase or phrase in c.lower() for c in t.objects if len(c) > 2):
                score[i] += B_CATEGORY
            elif head_words & t.object_words:
                score[i] += B_HEAD
            if m.verb and lemma(m.verb) in t.purpose_verbs:
                score[i] += B_VERB
            score[i] += B_BODY * len(clause_words & t.posture_words - {"hand", "hands", "finger", "fingers"})
            if body_contact and t.kind.category == "non_grasp" and body_contact & t.posture_words:
                score[i] += B_BODY_CONTACT
            if t.size >= 0 and wants_large:
                score[i] += B_SIZE * (t.size - 2) / 2
            if t.size >= 0 and wants_small:
                score[i] += B_SIZE * (2 - t.size) / 2
        return score
