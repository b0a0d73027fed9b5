"""What the type reranker sees of one object a hand must serve, against every type of the library.

A :class:`Query` is one object in its clause, as the parser read it (verb, relation,
part, hand said, cues) plus what the hands already hold. :func:`featurize` turns a batch
of queries into

- ``pair``: ``(n_queries, n_types, N_PAIR)`` features of each query against each type:
  cosines of the object, its head noun, the clause, the verb and the part said to the
  type's attribute texts (absolute and relative to the best type), word-level matches
  with the attributes, and the query's parse flags crossed with the type's category.
  These hold for any type, also one the reranker was never trained on.
- ``z``: ``(n_queries, N_Z)`` the query alone (object and clause embeddings, parse flags,
  a bag of cue words), for the per-type terms the reranker learns.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.library.taxonomy import CATEGORIES
from typetele.retrieval.decompose import _singular, lemma
from typetele.retrieval.scoring import (
    LARGE_WORDS,
    SMALL_WORDS,
    TypeIndex,
    category_match,
    noun_phrase,
)

FloatArray = npt.NDArray[np.float32]
VERB_CLASS_VALUES = ("grasp", "contact", "tool", "pour", "release", "handover", "use", "act", "none")
RELATION_VALUES = ("object", "instrument", "source", "substance", "implicit", "destination", "other")
HAND_VALUES = ("left", "right", "both", "other", "same")
CUE_VALUES = ("both_hands", "handover", "same_hand", "steady", "simultaneous", "large")
OTHER_FLAGS = (
    "part_said",
    "part_pair",
    "plural",
    "counted",  # "two cups", "both bottles"
    "several_objects",  # the clause names two or more objects
    "holding",  # a hand holds something when the clause starts
    "holding_both",
    "small_words",
    "large_words",
    "flat_words",
    "whole_command",  # the fallback: the whole command stands for the object
    "tool_named",  # the clause names a tool ("with the cloth")
)
FLAGS = (
    *(f"verb={v}" for v in VERB_CLASS_VALUES),
    *(f"rel={v}" for v in RELATION_VALUES),
    *(f"hand={v}" for v in HAND_VALUES),
    *(f"cue={v}" for v in CUE_VALUES),
    *OTHER_FLAGS,
)
# function and body words whose meaning the reranker learns from the corpus ("from underneath", "in one hand")
CUE_WORDS = tuple(
    [
        "underneath",
        "below",
        "bottom",
        "under",
        "beneath",
        "palm",
        "palms",
        "upturned",
        "flat",
        "side",
        "sides",
        "edge",
        "edges",
        "handle",
        "handles",
        "both",
        "two",
        "one",
        "same",
        "other",
        "single",
        "each",
        "pair",
        "steady",
        "still",
        "together",
        "over",
        "off",
        "into",
        "onto",
        "by",
        "with",
        "without",
        "letting",
        "go",
        "hand",
        "hands",
        "arm",
        "arms",
        "finger",
        "fingers",
        "fingertips",
        "left",
        "right",
        "heavy",
        "big",
        "large",
        "huge",
        "small",
        "tiny",
        "little",
        "thin",
        "long",
        "top",
        "lid",
        "cap",
        "pump",
        "trigger",
        "button",
        "open",
        "close",
        "shut",
        "down",
        "up",
        "out",
        "back",
        "across",
        "away",
        "pile",
        "around",
        "inside",
        "loop",
        "gently",
        "firmly",
        "carefully",
        "me",
        "him",
        "her",
        "them",
        "it",
        "while",
        "then",
        "also",
        "second",
        "another",
        "too",
        "once",
        "time",
        "hold",
        "keep",
        "neck",
        "body",
        "base",
        "tip",
        "end",
        "ends",
        "rim",
        "knob",
        "spout",
        "strap",
        "grip",
    ]
)
SIMS = ("obj_cat", "head_cat", "obj_doc", "obj_parts", "clause_purpose", "clause_doc", "clause_posture")
SIMS = (*SIMS, "verb_purpose", "part_parts")
LEXICAL = ("cat_match", "head_word", "verb_in_purpose", "part_taken", "part_pair_fit", "size_fit", "flat_fit")
PAIR_FEATURES = (
    *SIMS,
    *(f"{s}_rel" for s in SIMS),
    *LEXICAL,
    *(f"{f}*{c}" for f in FLAGS for c in CATEGORIES),
)
N_PAIR = len(PAIR_FEATURES)
N_Z_EXTRA = len(FLAGS) + len(CUE_WORDS)
_WORD = re.compile(r"[a-z]+")
_CUE_INDEX = {w: i for i, w in enumerate(CUE_WORDS)}


@dataclass(frozen=True)
class Query:
    """One object a hand may serve, in its clause.

    Attributes:
        object_text: the object phrase ("salt shaker"); the whole command in a fallback.
        clause_text: the clause it is in, normalised.
        verb: lemma of the clause's verb, or ``None``.
        verb_class: class of that verb (``grasp``, ``contact``, ...) or ``None``.
        relation: how the phrase relates to the verb (``object``, ``instrument``, ...).
        part: the part said ("handle"), if any.
        hand: the hand said for it (``left``, ``right``, ``both``, ``other``, ``same``) or ``None``.
        cues: cues of the clause (``both_hands``, ``handover``, ...).
        objects_in_clause: how many objects the clause names.
        holding: how many hands hold something when the clause starts (0-2).
        whole_command: the query stands for a whole command no clause could be read from.
        tool_named: the clause names a tool it is done with ("with the cloth").
    """

    object_text: str
    clause_text: str
    verb: str | None = None
    verb_class: str | None = None
    relation: str = "object"
    part: str | None = None
    hand: str | None = None
    cues: frozenset[str] = field(default_factory=frozenset)
    objects_in_clause: int = 1
    holding: int = 0
    whole_command: bool = False
    tool_named: bool = False

    def head_text(self, heads: frozenset[str]) -> str:
        head, _ = noun_phrase(self.object_text, heads)
        return head or self.object_text

    def texts(self, heads: frozenset[str]) -> list[str]:
        """The texts whose embeddings the features need."""
        out = [self.object_text, self.head_text(heads), self.clause_text, self.verb or "hold"]
        if self.part:
            out.append(self.part)
        return out

    def flags(self) -> FloatArray:
        words = _WORD.findall(self.object_text.lower())
        on = {
            f"verb={self.verb_class if self.verb_class in VERB_CLASS_VALUES else 'none'}",
            f"rel={self.relation if self.relation in RELATION_VALUES else 'other'}",
        }
        if self.hand in HAND_VALUES:
            on.add(f"hand={self.hand}")
        on |= {f"cue={c}" for c in self.cues if c in CUE_VALUES}
        head = words[-1] if words else ""
        extras = {
            "part_said": bool(self.part),
            "part_pair": bool(self.part) and (self.part.endswith("s") or "two" in self.part or "both" in self.part),
            "plural": head.endswith("s") and not head.endswith(("ss", "us")) and _singular(head) != head,
            "counted": bool({"two", "both", "pair", "couple"} & set(words)),
            "several_objects": self.objects_in_clause >= 2,
            "holding": self.holding >= 1,
            "holding_both": self.holding >= 2,
            "small_words": bool(SMALL_WORDS & set(words)),
            "large_words": bool(LARGE_WORDS & set(words)),
            "flat_words": bool({"thin", "flat", "slim", "flimsy", "sheet"} & set(words)),
            "whole_command": self.whole_command,
            "tool_named": self.tool_named,
        }
        on |= {k for k, v in extras.items() if v}
        return np.array([1.0 if f in on else 0.0 for f in FLAGS], dtype=np.float32)

    def cue_bag(self) -> FloatArray:
        bag = np.zeros(len(CUE_WORDS), dtype=np.float32)
        for w in _WORD.findall(self.clause_text.lower()):
            i = _CUE_INDEX.get(w)
            if i is not None:
                bag[i] = 1.0
        return bag


def _lexical(index: TypeIndex, q: Query) -> FloatArray:
    """``(n_types, len(LEXICAL))`` word-level matches of ``q`` with each type's attributes."""
    mention = noun_phrase(q.object_text, index.heads) if not q.whole_command else ("", frozenset())
    words = set(_WORD.findall(q.object_text.lower()))
    part_words = [_singular(w) for w in _WORD.findall((q.part or "").lower())]
    part_head = part_words[-1] if part_words else ""
    part_pair = bool(part_words) and ("two" in part_words or "both" in part_words or (q.part or "").endswith("s"))
    large, small = bool(words & LARGE_WORDS), bool(words & SMALL_WORDS)
    flat = bool(words & {"thin", "flat", "slim", "flimsy"})
    verb = lemma(q.verb) if q.verb else ""
    out = np.zeros((len(index.types), len(LEXICAL)), dtype=np.float32)
    for i, category in index.by_head.get(mention[0], []) if mention[0] else []:  # only the same head can match
        out[i, 0] = max(out[i, 0], category_match(mention, category))
    for i, t in enumerate(index.types):
        out[i, 1] = float(bool(mention[0]) and mention[0] in t.object_words)
        out[i, 2] = float(bool(verb) and verb in t.purpose_verbs)
        out[i, 3] = float(bool(part_head) and part_head in t.takes)
        out[i, 4] = float(part_pair and t.paired_parts)
        if t.size >= 0:
            out[i, 5] = (large * (t.size - 2) + small * (2 - t.size)) / 2
        out[i, 6] = float(flat and t.flat)
    return out


def featurize(index: TypeIndex, queries: Sequence[Query]) -> tuple[FloatArray, FloatArray]:
    """``(pair (n, n_types, N_PAIR), z (n, 2 * dim + N_Z_EXTRA))`` for ``queries``; every text of the
    batch is embedded in one call."""
    texts = list(dict.fromkeys(t for q in queries for t in q.texts(index.heads)))
    vectors = dict(zip(texts, index.embedder.encode(texts), strict=True)) if texts else {}
    n_types = len(index.types)
    categories = np.zeros((n_types, len(CATEGORIES)), dtype=np.float32)
    for i, t in enumerate(index.types):
        categories[i, CATEGORIES.index(t.kind.category)] = 1.0
    pair = np.zeros((len(queries), n_types, N_PAIR), dtype=np.float32)
    z = np.zeros((len(queries), 2 * index.dim + N_Z_EXTRA), dtype=np.float32)
    n_sims = len(SIMS)
    for k, q in enumerate(queries):
        obj, head, clause = vectors[q.object_text], vectors[q.head_text(index.heads)], vectors[q.clause_text]
        verb = vectors[q.verb or "hold"]
        m = index.matrix
        obj_sims, clause_sims = m @ obj, m @ clause
        sims = [
            index.best(obj_sims, "objects"),
            index.best(m @ head, "objects"),
            index.best(obj_sims, "doc"),
            index.best(obj_sims, "parts"),
            index.best(clause_sims, "purposes"),
            index.best(clause_sims, "doc"),
            index.best(clause_sims, "posture"),
            index.best(m @ verb, "purposes"),
            index.best(m @ vectors[q.part], "parts") if q.part else np.zeros(n_types, np.float32),
        ]
        s = np.stack(sims, axis=1)
        pair[k, :, :n_sims] = s
        pair[k, :, n_sims : 2 * n_sims] = s - s.max(axis=0, keepdims=True)
        pair[k, :, 2 * n_sims : 2 * n_sims + len(LEXICAL)] = _lexical(index, q)
        flags = q.flags()
        pair[k, :, 2 * n_sims + len(LEXICAL) :] = (flags[:, None] * categories[:, None, :]).reshape(n_types, -1)
        z[k] = np.concatenate([obj, clause, flags, q.cue_bag()])
    return pair, z
