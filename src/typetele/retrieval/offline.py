"""The offline retriever: no network, deterministic.

The command is normalised (:mod:`spoken`), read into clauses (:mod:`decompose`), and
every object a hand must serve becomes a :class:`~typetele.retrieval.features.Query`;
the trained reranker (:mod:`reranker`) scores every type of the library for it. The
chosen type decides how the hands take it: a single-hand type goes to the hand said (or
the right hand; the left takes a second object held at the same time), a bimanual type
takes both hands, a hand-over moves the object to the other hand, and a dual-object
grasp puts the objects in one hand. A command in which nothing can be read still gets a
plan: the whole command is scored as one object, with its confidence in a warning.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from typetele.library import TypeLibrary
from typetele.retrieval.decompose import Clause, Mention, _hand_of, decompose
from typetele.retrieval.embedding import Embedder, shared_embedder
from typetele.retrieval.errors import RetrievalError
from typetele.retrieval.features import Query, featurize
from typetele.retrieval.plan import Plan, build_plan
from typetele.retrieval.reranker import Reranker, packaged_reranker, zero_shot_scores
from typetele.retrieval.scoring import TypeIndex
from typetele.retrieval.spoken import normalise_command

BACKEND = "offline"
TYPED_RELATIONS = ("object", "instrument", "source")
SCENE_MATCH = 0.55  # cosine above which a mention is one of the objects in view
NONE_ABOVE = 0.5  # probability of "no hand takes it" above which an object is left alone
DUAL_WITH = 0.2  # probability of the dual-object grasp above which a second object joins a dual one
HANDOVER, DUAL = "handover", "dual_object_grasp"
OWN_PARTS = frozenset(["lid", "lids", "cap", "caps", "top", "knob", "button", "pump", "trigger"])
HOLDS = frozenset(["palm_up_support"])  # non-grasp types that still carry the object
HOLD_BOTH = frozenset(["hold_and_twist", "bimanual_squeeze", "bimanual_handle_lift"])  # both hands keep it
_FROM_HAND = re.compile(r"\bfrom\s+(?:your\s+|the\s+|my\s+)?(left|right)\b")
_TO_HAND = re.compile(r"\b(?:to|into|in)\s+(?:your\s+|the\s+|my\s+)?(left|right)\b")


@dataclass(frozen=True)
class Choice:
    """The type chosen for one query and the probability the reranker gives it, with all probabilities."""

    type_id: str
    confidence: float
    probabilities: dict[str, float] = field(default_factory=dict, compare=False)


Chooser = Callable[[list[Query]], list[Choice | None]]


@dataclass
class _Held:
    key: str  # the object's text ("salt shaker + pepper shaker" for two in one hand)
    type_id: str
    auto: bool  # hand chosen by the default rule, not said


@dataclass
class _StepDraft:
    texts: list[str]
    hands: dict[str, _Held | None] = field(default_factory=lambda: {"left": None, "right": None})
    bimanual: str | None = None

    def description(self) -> str:
        text = "; ".join(t.strip() for t in self.texts if t.strip())
        return text[:1].upper() + text[1:] if text else "(no description)"


class OfflineRetriever:
    """Plans from a command with a packaged sentence-embedding model, the library's attributes and the
    trained type reranker.

    Args:
        library: the type library (default: the built-in one and ``TYPETELE_LIBRARY``).
        embedder: the sentence embedder (default: the packaged model, shared per process).
        reranker: ``classifier`` (default), ``lexical``, ``embedding`` (see :mod:`reranker`) or weights.
    """

    name = BACKEND

    def __init__(
        self,
        library: TypeLibrary | None = None,
        embedder: Embedder | None = None,
        reranker: str | Reranker = "classifier",
    ) -> None:
        self.library = library if library is not None else TypeLibrary.load()
        if len(self.library) == 0:
            raise RetrievalError("the type library is empty: nothing to retrieve")
        self.embedder = embedder if embedder is not None else shared_embedder()
        self._reranker_spec = reranker
        self._reranker: Reranker | None = None
        self._index: TypeIndex | None = None

    @property
    def index(self) -> TypeIndex:
        if self._index is None:
            self._index = TypeIndex(self.library, self.embedder)
        return self._index

    @property
    def reranker(self) -> Reranker | None:
        """The trained weights in use (``None`` for the untrained ``embedding`` variant)."""
        if self._reranker is None and self._reranker_spec != "embedding":
            spec = self._reranker_spec
            self._reranker = spec if isinstance(spec, Reranker) else packaged_reranker(str(spec))
            self._reranker.check(self.index.dim)
        return self._reranker

    def load(self) -> OfflineRetriever:
        """Load the model, embed the library and read the reranker now (else the first command does)."""
        _ = self.index, self.reranker
        return self

    # ------------------------------------------------------------------ public
    def choose(self, queries: list[Query]) -> list[Choice | None]:
        """The type the reranker gives each query, with its probability; ``None`` where no hand needs to
        take the object (a query for a whole command always gets a type)."""
        if not queries:
            return []
        pair, z = featurize(self.index, queries)
        reranker = self.reranker
        scores = zero_shot_scores(pair) * 10.0 if reranker is None else reranker.scores(pair, z, self.index.ids)
        out: list[Choice | None] = []
        for q, row in zip(queries, scores, strict=True):
            p = np.exp(row - row.max())
            p /= p.sum()
            best = int(np.argmax(p[:-1]))
            if p[-1] > NONE_ABOVE and not q.whole_command:  # more likely no hand takes it than any type does
                out.append(None)
                continue
            probabilities = {t: float(v) for t, v in zip(self.index.ids, p, strict=False)}
            out.append(Choice(self.index.ids[best], float(p[best]), probabilities))
        return out

    def _prefetch(self, clauses: list[Clause]) -> None:
        """Embed every text the command's queries can need in one pass of the model (the cache keeps them)."""
        heads = self.index.heads
        texts: list[str] = []
        for c in clauses:
            texts += [c.text, c.verb or "hold"]
            for m in c.mentions:
                if not m.pronoun:
                    texts += Query(object_text=object_text(m), clause_text=c.text, part=m.part).texts(heads)
        encode = getattr(self.embedder, "encode", None)
        if encode is not None and texts:
            encode(list(dict.fromkeys(texts)))

    def retrieve(self, command: str, *, objects: Sequence[str] | None = None, image: str | None = None) -> Plan:
        """A :class:`Plan` for ``command``; ``objects`` (the objects in view) ground it.

        ``image`` is accepted for interface parity and ignored: the offline backend reads no images.

        Raises:
            RetrievalError: an empty command.
        """
        return self.plan(command, objects=objects, image=image)

    def plan(
        self,
        command: str,
        *,
        objects: Sequence[str] | None = None,
        image: str | None = None,
        chooser: Chooser | None = None,
    ) -> Plan:
        """:meth:`retrieve` with another ``chooser`` of types (the corpus uses one that knows the answers)."""
        if not isinstance(command, str) or not command.strip():
            raise RetrievalError("the command is empty: say what the robot should do")
        scene = [o.strip() for o in (objects or []) if o and o.strip()]
        warnings = ["the offline backend ignores images"] if image else []
        text = normalise_command(command)
        clauses = decompose(text)
        if chooser is None:
            self._prefetch(clauses)
        planner = _Planner(self, clauses, scene, chooser or self.choose)
        drafts = planner.run()
        if not drafts:
            draft, note = planner.whole_command(text or command.strip())
            if draft is None:
                raise RetrievalError(f"no type could be chosen for {command!r}")
            drafts, warnings = [draft], [*warnings, note]
        triples = []
        for d in drafts:
            if d.bimanual:
                triples.append((d.description(), d.bimanual, d.bimanual))
            else:
                triples.append(
                    (d.description(), *(h.type_id if h else None for h in (d.hands["left"], d.hands["right"])))
                )
        return build_plan(command.strip(), BACKEND, triples, self.library, warnings)


class _Planner:
    """One command's walk through its clauses."""

    def __init__(self, retriever: OfflineRetriever, clauses: list[Clause], scene: list[str], chooser: Chooser) -> None:
        self.retriever = retriever
        self.library = retriever.library
        self.clauses = clauses
        self.scene = scene
        self.chooser = chooser
        self.held: dict[str, _Held | None] = {"left": None, "right": None}
        self.type_of: dict[str, str] = {}  # object text -> single-hand type it was given
        self.last_object: str | None = None
        self.both_hands_hold: str | None = None  # the object a two-hand type holds ("open the jar": the jar)
        self.drafts: list[_StepDraft] = []
        self._scene_vectors: dict[str, np.ndarray] | None = None

    # ------------------------------------------------------------------ walk
    def run(self) -> list[_StepDraft]:
        # a goal ("prepare breakfast") names no known action: with objects in view, it is planned from them
        goal_only = not any(c.verb and c.verb_listed for c in self.clauses)
        if goal_only and self.scene:
            self._plan_scene()
            return self.drafts
        for clause in self.clauses:
            self._clause(clause)
        if not self.drafts and self.scene:
            self._plan_scene()
        return self.drafts

    def whole_command(self, text: str) -> tuple[_StepDraft | None, str]:
        """One step for the whole command, when no clause could be read."""
        query = Query(object_text=text, clause_text=text, whole_command=True)
        (choice,) = self.chooser([query])
        if choice is None:
            return None, ""
        draft = _StepDraft([f"{text} (whole command, confidence {choice.confidence:.2f})"])
        if self.library.get(choice.type_id).bimanual:
            draft.bimanual = choice.type_id
        else:
            draft.hands["right"] = _Held(text, choice.type_id, True)
        note = (
            f"no action and object could be read in {text!r}: planned the whole command as one step with "
            f"{choice.type_id} (confidence {choice.confidence:.2f})"
        )
        return draft, note

    def _plan_scene(self) -> None:
        """A goal with no action words ("prepare breakfast"): one step per object in view."""
        queries = [Query(object_text=n, clause_text=f"handle the {n}", verb="handle") for n in self.scene]
        for name, choice in zip(self.scene, self.chooser(queries), strict=True):
            if choice is None:
                continue
            draft = _StepDraft([f"handle the {name}"])
            if self.library.get(choice.type_id).bimanual:
                draft.bimanual = choice.type_id
            else:
                draft.hands["right"] = _Held(name, choice.type_id, True)
            self.drafts.append(draft)

    def _holding(self) -> int:
        return sum(1 for h in self.held.values() if h)

    def _held_keys(self) -> set[str]:
        return {part for h in self.held.values() if h for part in h.key.split(" + ")}

    def _query(self, m: Mention, c: Clause, text: str | None = None, n_objects: int = 1) -> Query:
        obj = text or object_text(m)
        return Query(
            object_text=obj,
            clause_text=c.text,
            verb=c.verb,
            verb_class=c.verb_class,
            relation=m.relation,
            part=m.part,
            hand=m.hand,
            cues=frozenset(c.cues),
            objects_in_clause=n_objects,
            holding=self._holding(),
            tool_named=any(x.relation == "instrument" and not x.pronoun for x in c.mentions),
        )

    def _clause(self, c: Clause) -> None:
        concrete = [m for m in c.mentions if not m.pronoun]
        pronouns = [m for m in c.mentions if m.pronoun and m.relation in (*TYPED_RELATIONS, "destination")]
        held = self._held_keys()
        unheld = [m for m in concrete if m.relation in ("object", "source") and m.text not in held]
        if c.verb_class == "release" and not (unheld and not pronouns):
            if not self._handed_over(c, [m for m in concrete if m.text in held], pronouns):
                self._release(c, concrete, pronouns)
            return
        typed = self._typed_mentions(c, concrete)
        new = [m for m in typed if m.text not in held or m.relation == "implicit"]
        again = [m for m in typed if m.text in held and m.relation != "implicit"]
        refs = [m for m in pronouns if m.relation in TYPED_RELATIONS and self.last_object]
        if not new:
            # an object already held ("hand it over", "pass the cup to the other hand"): only a hand-over
            # changes how it is held
            if not self._handed_over(c, again, refs):
                self._append_text(c.text)
            return
        if self.scene:
            new = [self._ground(m) for m in new]
        queries = [self._query(m, c, n_objects=len(new)) for m in new]
        choices = self.chooser(queries)
        self._assign(c, new, choices)

    def _handed_over(self, c: Clause, again: list[Mention], refs: list[Mention]) -> bool:
        """Plan a hand-over if the reranker reads one for a held object named again or by a pronoun."""
        refs = [m for m in refs if m.relation in (*TYPED_RELATIONS, "destination") and self.last_object]
        names = [m.text for m in again] or ([self.last_object] if refs else [])
        base = (again or refs)[:1]
        if not names or not base or names[0] not in self._held_keys() | {self.both_hands_hold}:
            return False
        (choice,) = self.chooser([self._query(base[0], c, names[0])])
        if choice is None or choice.type_id != HANDOVER:
            return False
        self._handover(c, names[0])
        return True

    def _typed_mentions(self, c: Clause, concrete: list[Mention]) -> list[Mention]:
        """The objects of the clause a hand may have to serve, in order: its objects, instruments and
        sources, the substance handled when nothing is held ("pour the milk"), and a tool only the
        verb names ("stir the soup"). The reranker says which need a hand."""
        typed = [m for m in c.mentions if m.relation in TYPED_RELATIONS and not m.pronoun]
        has_tool = any(m.relation == "instrument" for m in c.mentions)
        if not any(self.held.values()) and not has_tool:
            typed += [m for m in concrete if m.relation == "substance" and m.substance_of == "object"]
        if c.verb_class == "tool" and not has_tool and c.verb:
            pronoun = next((m for m in c.mentions if m.pronoun), None)
            hand = pronoun.hand if pronoun else _hand_said(c.text)
            implicit = Mention(
                text=str(c.verb), head=str(c.verb), verb=c.verb, relation="implicit", clause=c.text, hand=hand
            )
            if not self._held_tool_does(implicit, c):
                typed.insert(0, implicit)
        return sorted(typed, key=lambda m: m.start if m.relation != "implicit" else -1)

    def _held_tool_does(self, implicit: Mention, c: Clause) -> bool:
        """Whether a held object's type is the one the tool verb asks for ("spray it" with a spray bottle)."""
        held_types = {h.type_id for h in self.held.values() if h}
        if not held_types:
            return False
        (choice,) = self.chooser([self._query(implicit, c)])
        return choice is None or choice.type_id in held_types or self._holding() == 2

    def _ground(self, m: Mention) -> Mention:
        """Replace a mention by the object in view it names, if one is close enough."""
        embedder = self.retriever.embedder
        if self._scene_vectors is None:
            self._scene_vectors = dict(zip(self.scene, embedder.encode(self.scene), strict=True))
        v = embedder.encode([m.text])[0]
        name, best = max(((n, float(self._scene_vectors[n] @ v)) for n in self.scene), key=lambda x: x[1])
        if best < SCENE_MATCH:
            return m
        return replace(m, text=name, head=name.split()[-1], pronoun=False, substance_of=None)

    # ------------------------------------------------------------------ hands and steps
    def _release(self, c: Clause, concrete: list[Mention], pronouns: list[Mention]) -> None:
        self._append_text(c.text)
        self.both_hands_hold = None
        released = [m.text for m in concrete if m.relation == "object"] or (
            [self.last_object] if pronouns and self.last_object else []
        )
        for side, held in self.held.items():
            if held and (not released or any(r in held.key.split(" + ") for r in released)):
                self.held[side] = None

    def _new_step(self, text: str) -> _StepDraft:
        draft = _StepDraft([text])
        draft.hands = dict(self.held)
        self.drafts.append(draft)
        return draft

    def _append_text(self, text: str) -> None:
        if self.drafts:
            self.drafts[-1].texts.append(text)

    def _assign(self, c: Clause, typed: list[Mention], choices: list[Choice | None]) -> None:
        pairs = [(m, ch) for m, ch in zip(typed, choices, strict=True) if ch is not None]
        if not pairs:
            self._append_text(c.text)
            return
        for m, ch in pairs:
            if ch.type_id == HANDOVER and len(pairs) > 1:  # a hand-over moves one object, not two new ones
                pairs = [(x, _without(y, HANDOVER) if y.type_id == HANDOVER else y) for x, y in pairs]
                break
            if ch.type_id == HANDOVER:
                self._handover(c, m.text)
                return
        alone = len(pairs) == 1 and not self._holding() and not _several(pairs[0][0].text)
        if alone or len({m.hand for m, _ in pairs if m.hand in ("left", "right")}) > 1:
            # two objects in one hand needs two objects, and not two hands said for them
            pairs = [(m, _without(ch, DUAL) if ch.type_id == DUAL else ch) for m, ch in pairs]
        duals = [m for m, ch in pairs if ch.type_id == DUAL]
        if duals:
            joined = [m for m, ch in pairs if ch.type_id == DUAL or ch.probabilities.get(DUAL, 0.0) >= DUAL_WITH]
            self._dual(c, joined)
            pairs = [(m, ch) for m, ch in pairs if m not in joined]
            if not pairs:
                return
        bimanual = next((ch for _, ch in pairs if self.library.get(ch.type_id).bimanual), None)
        if bimanual is not None:
            draft = self._new_step(c.text)
            draft.bimanual = bimanual.type_id
            self.held = {"left": None, "right": None}
            draft.hands = dict(self.held)
            self.last_object = pairs[-1][0].text
            self.both_hands_hold = self.last_object if bimanual.type_id in HOLD_BOTH else None
            return
        hands = {m.hand for m, _ in pairs}
        said_apart = len(pairs) <= 2 and ((len(hands) == len(pairs) and None not in hands) or c.simultaneous)
        if len(pairs) > 1 and not duals and not said_apart and not {"left", "right"} <= hands:
            # several objects of one verb ("collect the doll, the broom and the ball"): one after another
            for k, (m, ch) in enumerate(pairs):
                text = c.text if k == 0 else f"{c.verb or 'take'} the {m.text}"
                self._single(c, [(m, ch)], text)
            return
        self._single(c, pairs, c.text, duals=bool(duals))

    def _single(self, c: Clause, pairs: list[tuple[Mention, Choice]], text: str, duals: bool = False) -> None:
        """Single-hand types for ``pairs``, in one step."""
        continuing = bool(self.drafts) and (c.simultaneous or not c.verb) and not duals
        if continuing or duals:  # the same step: said at the same time, or beside two objects in one hand
            draft = self.drafts[-1]
            if continuing:
                draft.texts.append(text)
        else:
            draft = self._new_step(text)
        refers_back = any(m.pronoun for m in c.mentions) or "steady" in c.cues or c.simultaneous
        used_here: list[str] = []
        for m, ch in pairs:
            side, auto = self._side_for(m, used_here, refers_back or len(pairs) > 1)
            self._put(side, _Held(m.text, ch.type_id, auto), draft)
            used_here.append(side)
            self.type_of[m.text] = ch.type_id
            self.last_object = m.text
        self._keep_right_acting(draft, used_here)
        for side, held in self.held.items():  # a press, a poke, a pull, a sweep: the hand is free after it
            if held and self.library.get(held.type_id).category == "non_grasp" and held.type_id not in HOLDS:
                self.held[side] = None

    def _dual(self, c: Clause, mentions: list[Mention]) -> None:
        """Two objects in one hand: the hand said, else the hand already holding one, else the right."""
        said = next((m.hand for m in mentions if m.hand in ("left", "right")), None) or _hand_said(c.text)
        holding = next((s for s, h in self.held.items() if h), None)
        side = said or holding or "right"
        keys = [m.text for m in mentions]
        if self.held[side] is not None and self.held[side].key not in keys:
            keys = [self.held[side].key, *keys]
        draft = self._new_step(c.text)
        self._put(side, _Held(" + ".join(keys), DUAL, said is None), draft)
        self.last_object = mentions[-1].text

    def _side_for(self, m: Mention, used_here: list[str], together: bool) -> tuple[str, bool]:
        if m.hand in ("left", "right"):
            return m.hand, False
        last = used_here[-1] if used_here else next((s for s, h in self.held.items() if h), None)
        if m.hand == "other" and last:
            return ("left" if last == "right" else "right"), False
        if m.hand == "same" and last:
            return last, False
        if used_here:
            return ("left" if used_here[-1] == "right" else "right"), True
        occupied = [s for s, h in self.held.items() if h]
        if together and occupied:
            free = [s for s in ("right", "left") if s not in occupied]
            if free:
                return free[0], True
        return "right", True

    def _put(self, side: str, held: _Held, draft: _StepDraft) -> None:
        self.held[side] = held
        draft.hands[side] = held
        draft.bimanual = None

    def _keep_right_acting(self, draft: _StepDraft, used_here: list[str]) -> None:
        """The right hand acts: when the default rule sent a new object to the left next to an
        object the right hand took earlier (also by default), the earlier one moves to the left."""
        left, right = self.held["left"], self.held["right"]
        if used_here != ["left"] or not (left and right and left.auto and right.auto):
            return
        for d in self.drafts:
            if d is not draft and d.hands.get("right") is right and d.hands.get("left") is None:
                d.hands = {"left": right, "right": None}
        self.held = {"left": right, "right": left}
        draft.hands = dict(self.held)

    def _handover(self, c: Clause, name: str | None) -> None:
        name = name or self.last_object
        if HANDOVER not in self.library:
            self._append_text(c.text)
            return
        draft = _StepDraft([c.text], bimanual=HANDOVER)
        self.drafts.append(draft)
        text = c.text.lower()
        giver = next((s for s, h in self.held.items() if h and name and name in h.key.split(" + ")), None)
        if giver is None:
            said_from, said_to = _FROM_HAND.search(text), _TO_HAND.search(text)
            giver = said_from.group(1) if said_from else None
            if giver is None and said_to:
                giver = "right" if said_to.group(1) == "left" else "left"
        giver = giver or "right"
        receiver = "right" if giver == "left" else "left"
        keep = self.type_of.get(name or "")
        self.held = {"left": None, "right": None}
        if keep and name:
            self.held[receiver] = _Held(name, keep, False)
        self.last_object = name


def object_text(m: Mention) -> str:
    """What a hand takes of a mention: "the handle of the pan" is the pan (by its handle), but "the lid of
    the box" is the lid: a part that comes off or is worked on its own stays the object."""
    if m.part and m.text.endswith(f" {m.part}") and m.part.split()[-1] not in OWN_PARTS:
        return m.text[: -len(m.part) - 1]
    return m.text


def _without(choice: Choice, type_id: str) -> Choice:
    """The next best choice without ``type_id``."""
    rest = {t: p for t, p in choice.probabilities.items() if t != type_id}
    if not rest:  # a choice that comes without the others (the corpus's answers)
        return choice
    best = max(rest, key=rest.__getitem__)
    return Choice(best, rest[best], choice.probabilities)


def _several(text: str) -> bool:
    """Whether an object phrase names more than one object ("two test tubes", "the pens")."""
    words = text.lower().split()
    if {"two", "both", "pair", "couple", "and"} & set(words):
        return True
    last = words[-1] if words else ""
    return last.endswith("s") and not last.endswith(("ss", "us", "is")) and len(last) > 3


def _hand_said(text: str) -> str | None:
    hand = _hand_of(text)
    return hand if hand in ("left", "right") else None
