"""The offline retriever: no network, deterministic.

The command is read into clauses (:mod:`decompose`); every object a hand must serve is
scored against the library (:mod:`scoring`); hands follow the rules of the issue: an
explicit "left"/"right" wins, a bimanual type takes both hands, otherwise the right hand
acts and the left takes a second object that must be held at the same time.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from typetele.library import TypeLibrary
from typetele.retrieval.decompose import Clause, Mention, _hand_of, decompose, lemma
from typetele.retrieval.embedding import Embedder, shared_embedder
from typetele.retrieval.errors import RetrievalError
from typetele.retrieval.plan import Plan, build_plan
from typetele.retrieval.scoring import Query, TypeIndex, noun_phrase

BACKEND = "offline"
P_BIMANUAL = 0.10  # a bimanual type takes both hands: only when it clearly fits better
P_BIMANUAL_OFF_PURPOSE = 0.15  # and more when its purposes do not name the clause's verb
P_NON_GRASP_FOR_GRASP = 0.15
HELD_TOOL_MATCH = 0.55  # purpose similarity above which a held tool does the clause's action
SCENE_MATCH = 0.55  # cosine above which a mention is one of the objects in view
TYPED_RELATIONS = ("object", "instrument", "source")
# types whose use the command must ask for in so many words (a cue of decompose._cues)
CUE_GATED = {"handover": "handover", "dual_object_grasp": "same_hand"}
# "hand me the cup", "pass it to him": a person receives it, not the other hand
_TO_PERSON = re.compile(r"\b(?:hand|pass|give|bring)\w*\s+(?:me|us|him|her|them)\b|\bto\s+(?:me|us|him|her)\b", re.I)


def _hand_said(text: str) -> str | None:
    hand = _hand_of(text)
    return hand if hand in ("left", "right") else None


@dataclass
class _Held:
    key: str  # the object's text
    type_id: str
    auto: bool  # hand chosen by the default rule, not said
    steady: bool = False  # held still as a workpiece ("hold the board steady")


@dataclass
class _StepDraft:
    texts: list[str]
    hands: dict[str, _Held | None] = field(default_factory=lambda: {"left": None, "right": None})
    bimanual: str | None = None

    def description(self) -> str:
        text = "; ".join(t.strip() for t in self.texts if t.strip())
        return text[:1].upper() + text[1:] if text else "(no description)"


class OfflineRetriever:
    """Plans from a command with a packaged sentence-embedding model and the library's attributes."""

    name = BACKEND

    def __init__(self, library: TypeLibrary | None = None, embedder: Embedder | None = None) -> None:
        self.library = library if library is not None else TypeLibrary.load()
        if len(self.library) == 0:
            raise RetrievalError("the type library is empty: nothing to retrieve")
        self.embedder = embedder if embedder is not None else shared_embedder()
        self._index: TypeIndex | None = None

    @property
    def index(self) -> TypeIndex:
        if self._index is None:
            self._index = TypeIndex(self.library, self.embedder)
        return self._index

    def load(self) -> OfflineRetriever:
        """Load the model and embed the library now (else the first command does)."""
        _ = self.index
        return self

    # ------------------------------------------------------------------ public
    def retrieve(self, command: str, *, objects: Sequence[str] | None = None, image: str | None = None) -> Plan:
        """A :class:`Plan` for ``command``; ``objects`` (the objects in view) ground it.

        ``image`` is accepted for interface parity and ignored: the offline backend reads no images.
        """
        if not isinstance(command, str) or not command.strip():
            raise RetrievalError("the command is empty: say what the robot should do")
        scene = [o.strip() for o in (objects or []) if o and o.strip()]
        warnings = ["the offline backend ignores images"] if image else []
        clauses = decompose(command)
        planner = _Planner(self.index, clauses, scene)
        drafts = planner.run()
        if not drafts:
            raise RetrievalError(
                f"found no action or object to handle in {command!r}: say what to do with what "
                '("pick up the cup") or pass the objects in view with --objects'
            )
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

    def __init__(self, index: TypeIndex, clauses: list[Clause], scene: list[str]) -> None:
        self.index = index
        self.clauses = clauses
        self.scene = scene
        self.held: dict[str, _Held | None] = {"left": None, "right": None}
        self.type_of: dict[str, str] = {}  # object text -> single-hand type it was given
        self.last_object: str | None = None
        self.drafts: list[_StepDraft] = []
        self.vectors = index.encode(self._texts())
        self.scene_vectors = index.encode(scene) if scene else {}

    # ------------------------------------------------------------------ texts
    def _texts(self) -> list[str]:
        texts: list[str] = []
        for c in self.clauses:
            texts.append(c.text)
            if c.verb:
                texts.append(self._verb_phrase(c))
            for m in c.mentions:
                texts.extend(q for q in (*self._query_texts(m), self._head_text(m)) if q)
        return texts

    @staticmethod
    def _verb_phrase(c: Clause) -> str:
        objects = [m.text for m in c.mentions if m.relation in ("object", "substance") and not m.pronoun]
        return f"{c.verb} {objects[0]}" if objects else str(c.verb)

    @staticmethod
    def _query_texts(m: Mention) -> tuple[str, str, str | None]:
        action = f"{m.verb} {m.text}" if m.verb else m.text
        part = f"{m.part} of the {m.head}" if m.part else None
        obj = m.text
        if m.part and obj.endswith(f" {m.part}"):  # "pan handle" from "the handle of the pan": the pan
            obj = obj[: -len(m.part) - 1]
        return obj, action, part

    def _head_text(self, m: Mention) -> str | None:
        """The head noun alone, for a compound object ("can" of "soda can", "brush" of "hairbrush")."""
        text = self._query_texts(m)[0]
        head, _ = noun_phrase(text, self.index.heads)
        return head if m.relation != "implicit" and head and head != text else None

    def _vector(self, text: str) -> np.ndarray:
        if text not in self.vectors:
            self.vectors.update(self.index.encode([text]))
        return self.vectors[text]

    # ------------------------------------------------------------------ walk
    def run(self) -> list[_StepDraft]:
        # a goal ("prepare breakfast") names no known action: with objects in view, it is planned from them
        goal_only = not any(c.verb and c.verb_listed for c in self.clauses)
        if goal_only and not self.scene:
            goal_only = not any(c.verb for c in self.clauses)
        if goal_only and self.scene:
            self._plan_scene()
            return self.drafts
        if goal_only:
            return []  # no action word and no objects in view: nothing to ground a plan on
        for clause in self.clauses:
            self._clause(clause)
        if not self.drafts and self.scene:
            self._plan_scene()
        return self.drafts

    def _plan_scene(self) -> None:
        """A goal with no action words ("prepare breakfast"): one step per object in view."""
        for name in self.scene:
            m = Mention(text=name, head=name.split()[-1], verb=None, relation="object", clause=name)
            type_id = self._choose(m, f"handle the {name}", set())
            draft = _StepDraft([f"handle the {name}"])
            if self.index.library.get(type_id).bimanual:
                draft.bimanual = type_id
            else:
                draft.hands["right"] = _Held(name, type_id, True)
            self.drafts.append(draft)

    def _clause(self, c: Clause) -> None:
        cls = c.verb_class
        pronoun_refs = [m for m in c.mentions if m.pronoun and m.relation in (*TYPED_RELATIONS, "destination")]
        concrete = [m for m in c.mentions if not m.pronoun]
        if "handover" in c.cues or (cls == "handover" and not _TO_PERSON.search(c.text)):
            self._handover(c, concrete)
            return
        if cls == "handover":  # "hand me the remote": take it to give it, no change of hands
            c = replace(c, verb_class="grasp")
            cls = "grasp"
        held_keys = {part for h in self.held.values() if h for part in h.key.split(" + ")}
        unheld = [m for m in concrete if m.relation in ("object", "source") and m.text not in held_keys]
        if cls == "release" and unheld and not pronoun_refs:
            c = Clause(
                text=c.text,
                verb=c.verb,
                verb_class="grasp",
                mentions=c.mentions,
                sequential=c.sequential,
                simultaneous=c.simultaneous,
                cues=c.cues,
            )  # "put the cup in the sink": take it first
            cls = "grasp"
        if cls == "release":
            self._append_text(c.text)
            released = [m.text for m in concrete if m.relation == "object"] or (
                [self.last_object] if pronoun_refs else []
            )
            for side, held in self.held.items():
                if held and (held.key in released or not released):
                    self.held[side] = None
            return
        self._queue: list[Mention] = []
        typed = self._typed_mentions(c, concrete)
        if not typed and not any(self.held.values()):
            # "flatten the dough with your palm", "take the milk out": the substance is what the hand handles
            typed = [m for m in concrete if m.relation == "substance" and m.substance_of == "object"][:1]
        if not typed:
            self._append_text(c.text)
            return
        self._assign(c, typed)
        for m in self._queue:  # the rest of a list of objects, one step each
            self._assign(
                Clause(
                    text=f"{c.verb or 'take'} the {m.text}",
                    verb=c.verb,
                    verb_class=c.verb_class,
                    mentions=[m],
                    sequential=True,
                    simultaneous=False,
                    cues=c.cues,
                ),
                [m],
            )

    def _typed_mentions(self, c: Clause, concrete: list[Mention]) -> list[Mention]:
        cls = c.verb_class
        instruments = [m for m in c.mentions if m.relation == "instrument"]
        typed: list[Mention] = [m for m in instruments if not m.pronoun]
        typed += [m for m in concrete if m.relation == "source"]
        objects = [m for m in concrete if m.relation == "object"]
        both_busy = all(self.held.values())
        if cls in ("grasp", "use", "pour", None):
            typed += self._one_at_a_time(c, objects)
        elif cls == "contact":
            if not instruments and not self._held_tool_does(c):
                # with both hands busy, only the hand itself can still act (poke, press): no new grasp
                typed += [m for m in objects if not both_busy or self._is_non_grasp(m, c)]
        elif cls == "tool" and not instruments and not typed:
            pronoun = next((m for m in c.mentions if m.pronoun), None)
            hand = (objects[0].hand if objects else (pronoun.hand if pronoun else None)) or _hand_said(c.text)
            if hand in ("left", "right") and self.held[hand] is None:
                pass  # "stir the stew with your right hand" while the left holds the lid: a new tool
            elif self._held_tool_does(c, any_held=True):
                return [m for m in typed if m.relation == "implicit"]
            typed.append(
                Mention(text=str(c.verb), head=str(c.verb), verb=c.verb, relation="implicit", clause=c.text, hand=hand)
            )
        if self.scene:
            typed = [self._ground(m) for m in typed]
        known = {part for h in self.held.values() if h for part in h.key.split(" + ")}
        return [m for m in typed if m.text not in known or m.relation == "implicit"]

    def _is_non_grasp(self, m: Mention, c: Clause) -> bool:
        return self.index.library.get(self._choose(m, c.text, c.cues)).category == "non_grasp"

    def _one_at_a_time(self, c: Clause, objects: list[Mention]) -> list[Mention]:
        """Several objects of one grasp verb ("collect the doll, the broom and the ball") are taken one
        after another, unless the command gives them different hands."""
        hands = {m.hand for m in objects}
        if len(objects) <= 2 and ((len(hands) == len(objects) and None not in hands) or c.simultaneous):
            return objects
        if len(objects) > 1 and not ({"left", "right"} <= hands):
            self._queue = objects[1:]
            return objects[:1]
        return objects

    def _held_tool_does(self, c: Clause, any_held: bool = False) -> bool:
        """Whether a held object's type serves this clause's action ("flip the pancake" with a spatula)."""
        workpiece = self.last_object if any(self._refers_to_last(m) for m in c.mentions) else None
        held = [h for h in self.held.values() if h and h.key != workpiece]
        if not held or not c.verb:
            return False
        if any_held:
            return True
        sims = self.index.purpose_similarity(self._vector(self._verb_phrase(c)))
        for h in held:
            i = self.index.ids.index(h.type_id)
            if sims[i] >= HELD_TOOL_MATCH or lemma(c.verb) in self.index.types[i].purpose_verbs:
                return True
        return False

    def _refers_to_last(self, m: Mention) -> bool:
        """Whether pronoun ``m`` can stand for the last object ("them" does not stand for one watering can)."""
        if not m.pronoun or not self.last_object:
            return False
        if m.text == "them":
            last = self.last_object.split()[-1]
            return last.endswith("s") and not last.endswith("ss")
        return True

    def _ground(self, m: Mention) -> Mention:
        """Replace a mention by the object in view it names, if one is close enough."""
        if not self.scene_vectors:
            return m
        v = self._vector(m.text)
        name, best = max(((n, float(self.scene_vectors[n] @ v)) for n in self.scene), key=lambda x: x[1])
        if best < SCENE_MATCH:
            return m
        return Mention(
            text=name,
            head=name.split()[-1],
            verb=m.verb,
            relation=m.relation,
            clause=m.clause,
            part=m.part,
            hand=m.hand,
            modifiers=m.modifiers,
            start=m.start,
        )

    # ------------------------------------------------------------------ types
    def _choose(self, m: Mention, clause_text: str, cues: set[str]) -> str:
        obj_text, action_text, part_text = self._query_texts(m)
        if m.relation == "implicit":
            obj_text = action_text = m.text
        head_text = self._head_text(m)
        for t in (obj_text, action_text, part_text, clause_text, head_text):
            if t:
                self._vector(t)
        query = Query(
            mention=m,
            object_text=obj_text,
            action_text=action_text,
            part_text=part_text,
            clause_text=clause_text,
            head_text=head_text,
        )
        score = self.index.score(query, self.vectors)
        idx = self.index
        if m.hand == "both" or "both_hands" in cues:
            score = np.where(idx.bimanual, score + 1.0, score)
        elif "steady" not in cues:
            score = np.where(idx.bimanual, score - P_BIMANUAL, score)
            # a two-hand type unasked for must at least be for this action ("open the jar": hold and twist;
            # "squeeze the tube": no)
            verb = lemma(m.verb) if m.verb else ""
            agrees = np.array([verb in t.purpose_verbs for t in idx.types])
            score = np.where(idx.bimanual & ~agrees, score - P_BIMANUAL_OFF_PURPOSE, score)
        if m.hand in ("left", "right", "same") or (m.hand == "other" and "steady" not in cues):
            score = np.where(idx.bimanual, score - 1.0, score)  # one hand was named: not a two-hand type
        for type_id, cue in CUE_GATED.items():  # a hand-over, two objects in one hand: only when said
            if cue not in cues and type_id in idx.ids:
                score[idx.ids.index(type_id)] -= 1.0
        if m.verb and lemma(m.verb) in ("pick", "grab", "grasp", "take", "lift", "hold", "carry", "get", "collect"):
            score = np.where(idx.non_grasp, score - P_NON_GRASP_FOR_GRASP, score)
        return idx.ids[int(np.argmax(score))]

    # ------------------------------------------------------------------ hands and steps
    def _new_step(self, text: str) -> _StepDraft:
        draft = _StepDraft([text])
        draft.hands = {side: held for side, held in self.held.items()}
        self.drafts.append(draft)
        return draft

    def _append_text(self, text: str) -> None:
        if self.drafts:
            self.drafts[-1].texts.append(text)

    def _assign(self, c: Clause, typed: list[Mention]) -> None:
        continuing = bool(self.drafts) and (c.simultaneous or not c.verb)
        draft = self.drafts[-1] if continuing else self._new_step(c.text)
        if continuing:
            draft.texts.append(c.text)
        refers_back = any(m.pronoun for m in c.mentions) or "steady" in c.cues or c.simultaneous
        used_here: list[str] = []
        for m in typed:
            cues = set(c.cues)
            if m.relation == "implicit" and any(h and h.steady for h in self.held.values()):
                cues.add("steady")  # a tool worked on a workpiece the other hand steadies
            type_id = self._choose(m, c.text, cues)
            kind = self.index.library.get(type_id)
            if "same_hand" in c.cues and "dual_object_grasp" in self.index.library and any(self.held.values()):
                type_id = "dual_object_grasp"
                kind = self.index.library.get(type_id)
                side = next(s for s, h in self.held.items() if h)
                self.held[side] = _Held(f"{self.held[side].key} + {m.text}", type_id, self.held[side].auto)
                draft.hands[side] = self.held[side]
                used_here.append(side)
                continue
            if kind.bimanual:
                draft.bimanual = type_id
                self.held = {"left": None, "right": None}
                draft.hands = dict(self.held)
                self.last_object = m.text
                continue
            side, auto = self._side_for(m, used_here, refers_back or len(typed) > 1)
            self._put(side, _Held(m.text, type_id, auto, steady="steady" in c.cues), draft)
            used_here.append(side)
            self.type_of[m.text] = type_id
            self.last_object = m.text
        self._keep_right_acting(draft, used_here)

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

    def _handover(self, c: Clause, concrete: list[Mention]) -> None:
        name = next((m.text for m in concrete if m.relation == "object"), None) or self.last_object
        if "handover" not in self.index.library:
            self._append_text(c.text)
            return
        draft = _StepDraft([c.text], bimanual="handover")
        self.drafts.append(draft)
        giver = next((s for s, h in self.held.items() if h and h.key == name), "left")
        receiver = "right" if giver == "left" else "left"
        keep = self.type_of.get(name or "")
        self.held = {"left": None, "right": None}
        if keep and name:
            self.held[receiver] = _Held(name, keep, False)
        self.last_object = name
