"""A generated corpus of operator commands with the types each named object needs.

Commands are drawn from families of situations (take an object, work a tool, press a
button, pour, open a jar, carry something big with both hands, hold a plate from
underneath, pass an object to the other hand, hold two objects in one hand, steady a
workpiece for a tool...), over the object classes of :mod:`corpus_data` and the
library's own object categories and purposes, in written or spoken style: leads and
tails, indirect requests, hands said or not, one to three clauses, pronouns, and the
noise of transcripts (fillers, no punctuation, texting forms, misheard words, split
compounds, typos). Everything is seeded: the same seed gives the same corpus.
"""

from __future__ import annotations

import random
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import ClassVar

from typetele.library import TypeLibrary
from typetele.retrieval import corpus_data as K

_BIMANUAL_CONTEXT = {"dual_object_grasp", "handover", "bimanual_squeeze", "bimanual_handle_lift"}
_BIMANUAL_CONTEXT |= {"hold_and_twist", "stabilize_and_operate"}
ADJECTIVES = [
    "red",
    "blue",
    "green",
    "black",
    "white",
    "yellow",
    "wooden",
    "metal",
    "plastic",
    "old",
    "new",
    "dirty",
    "clean",
    "empty",
    "full",
    "hot",
    "cold",
    "wet",
    "dry",
    "grey",
    "orange",
    "pink",
    "purple",
    "brown",
    "shiny",
    "striped",
    "silver",
    "ceramic",
    "spare",
    "kids",
    "favourite",
    "other",
]
DETERMINERS = ("the", "the", "the", "the", "that", "this", "my", "your", "a")


def _split(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


Types = tuple[str, ...]  # suitable type ids, the preferred first


def _codes(text: str) -> Types:
    return tuple(dict.fromkeys(K.CODES[c] for c in text.split()))


def _union(*groups: Types) -> Types:
    return tuple(dict.fromkeys(t for g in groups for t in g))


@dataclass(frozen=True)
class ObjectClass:
    name: str
    objects: tuple[str, ...]
    hold: Types
    actions: dict[str, Types]
    use_verbs: tuple[str, ...] = ()
    use_targets: tuple[str, ...] = ()
    parts: tuple[str, ...] = ()

    def types(self, action: str) -> Types:
        return self.actions.get(action, self.hold)


@dataclass(frozen=True)
class Target:
    """An object of a command and the types that serve it, the preferred first (``hand``: the hand said)."""

    text: str
    types: Types
    hand: str | None = None


@dataclass(frozen=True)
class Sample:
    command: str
    targets: tuple[Target, ...]
    style: str
    family: str


@dataclass
class _Clause:
    text: str
    targets: list[Target] = field(default_factory=list)
    obj: str | None = None  # the object later clauses may call "it"
    holdable: bool = True  # the object ends in a hand (a later "it" may be handed over)


def load_classes(library: TypeLibrary) -> dict[str, ObjectClass]:
    """The classes of :mod:`corpus_data`; ids no longer in ``library`` are dropped."""
    out: dict[str, ObjectClass] = {}
    for name, spec in K.CLASSES.items():
        actions = {}
        for part in _split(spec.get("actions", "").replace(";", ",")):
            group, codes = part.split(":")
            actions[group.strip()] = tuple(t for t in _codes(codes) if t in library)
        out[name] = ObjectClass(
            name=name,
            objects=tuple(_split(spec["objects"])),
            hold=tuple(t for t in _codes(spec["hold"]) if t in library),
            actions=actions,
            use_verbs=tuple(_split(spec.get("use_verbs", ""))),
            use_targets=tuple(_split(spec.get("use_targets", ""))),
            parts=tuple(_split(spec.get("parts", ""))),
        )
    return out


class CorpusGenerator:
    """Draws :class:`Sample` commands; ``seed`` fixes the corpus."""

    FAMILIES: ClassVar[dict[str, int]] = {
        "grasp": 14,
        "place": 5,
        "to_person": 4,
        "indirect": 5,
        "use_tool": 12,
        "library_purpose": 7,
        "press": 5,
        "pull": 4,
        "push_panel": 4,
        "open_twist": 5,
        "turn_knob": 3,
        "pour": 5,
        "squeeze": 3,
        "sweep": 4,
        "support": 5,
        "big_bimanual": 4,
        "two_handles": 4,
        "handover": 6,
        "dual": 6,
        "stabilize": 4,
        "implicit_tool": 4,
        "throw": 2,
        "part": 4,
        "several": 4,
        "two_hands": 4,
        "contrast": 10,
    }
    GRASPABLE: ClassVar[list[str]] = [
        "ball",
        "small_round",
        "tiny",
        "small",
        "cylinder",
        "loop_handle",
        "bag",
        "rod",
        "utensil",
        "heavy_handle",
        "flat_thin",
        "key",
        "stylus",
        "soft",
        "disk",
        "wide_flat",
        "scissors",
        "trigger",
        "pump",
        "twist_open",
    ]
    DUAL_CLASSES = ("cylinder", "stylus", "small", "tiny", "loop_handle", "small_round", "key")

    def __init__(self, library: TypeLibrary, seed: int = 0) -> None:
        self.library = library
        self.rng = random.Random(seed)
        self.classes = load_classes(library)
        self.ids = set(library.ids)
        self._library_entries = [
            (kind.id, category, tuple(kind.attributes.purpose))
            for kind in library
            if kind.id not in _BIMANUAL_CONTEXT
            for category in kind.attributes.object_categories
        ]
        self._types_of_category: dict[str, Types] = {}
        for type_id, category, _ in self._library_entries:
            self._types_of_category[category] = _union(self._types_of_category.get(category, ()), (type_id,))
        for cls in self.classes.values():  # a library category that is also in a class keeps the class's types
            for obj in cls.objects:
                if obj in self._types_of_category:
                    self._types_of_category[obj] = _union(self._types_of_category[obj], cls.hold)

    # ------------------------------------------------------------------ helpers
    def _pick(self, options: str | tuple[str, ...] | list[str]) -> str:
        seq = options.split("|") if isinstance(options, str) and "|" in options else options
        seq = _split(seq) if isinstance(seq, str) else seq
        return self.rng.choice(list(seq))

    def _ids(self, types: Types) -> Types:
        return tuple(t for t in types if t in self.ids)

    def _object(self, cls: ObjectClass) -> tuple[str, str]:
        """``(phrase with determiner, bare object text)``."""
        obj = self.rng.choice(cls.objects)
        if self.rng.random() < 0.25:
            obj = f"{self.rng.choice(ADJECTIVES)} {obj}"
        return f"{self.rng.choice(DETERMINERS)} {obj}", obj

    def _hand(self) -> tuple[str, str | None]:
        r = self.rng.random()
        if r > 0.35:
            return "", None
        side = self.rng.choice(("left", "right"))
        form = self.rng.choice(
            (" with your {s} hand", " with the {s} hand", " in your {s} hand", " using your {s} hand", " with {s}")
        )
        return form.format(s=side), side

    def _class(self, names: list[str] | tuple[str, ...]) -> ObjectClass:
        return self.classes[self.rng.choice(list(names))]

    def _tail(self) -> str:
        r = self.rng.random()
        if r < 0.15:
            return f" from the {self._pick(K.PLACES)}"
        if r < 0.25:
            return f" off the {self._pick(K.PLACES)}"
        if r < 0.35:
            return f" to the {self._pick(K.DESTINATIONS)}"
        return ""

    # ------------------------------------------------------------------ families
    def _grasp(self) -> _Clause:
        cls = self._class(self.GRASPABLE)
        phrase, obj = self._object(cls)
        hand, side = self._hand()
        verb = self._pick(K.GRASP_VERBS)
        if verb.endswith((" up", " out", " down", " over")) and self.rng.random() < 0.4:
            base, particle = verb.rsplit(" ", 1)
            text = f"{base} {phrase} {particle}{hand}{self._tail()}"
        else:
            text = f"{verb} {phrase}{hand}{self._tail()}"
        return _Clause(text, [Target(obj, cls.hold, side)], obj)

    def _place(self) -> _Clause:
        cls = self._class(self.GRASPABLE)
        phrase, obj = self._object(cls)
        prep = self.rng.choice(("in", "into", "on", "onto", "on top of", "next to", "back in", "inside"))
        text = f"{self._pick(K.PLACE_VERBS)} {phrase} {prep} the {self._pick(K.DESTINATIONS)}"
        return _Clause(text, [Target(obj, cls.hold)], obj)

    def _to_person(self) -> _Clause:
        cls = self._class(self.GRASPABLE)
        phrase, obj = self._object(cls)
        return _Clause(f"{self._pick(K.HANDS_TO_PERSON)} {phrase}", [Target(obj, cls.hold)], obj)

    def _indirect(self) -> _Clause:
        cls = self._class(self.GRASPABLE)
        phrase, obj = self._object(cls)
        return _Clause(self._pick(K.INDIRECT).format(o=phrase), [Target(obj, cls.hold)], obj)

    def _use_tool(self) -> _Clause:
        cls = self._class([n for n, c in self.classes.items() if c.use_verbs])
        phrase, obj = self._object(cls)
        verb, target = self.rng.choice(cls.use_verbs), self.rng.choice(cls.use_targets)
        hand, side = self._hand()
        form = self.rng.choice(
            (
                "{v} {t} with {o}{h}",
                "use {o} to {v} {t}",
                "take {o}{h} and {v} {t}",
                "{v} {t} using {o}",
                "grab {o} and {v} {t}",
                "with {o}{h}, {v} {t}",
                "pick up {o} and {v} {t} with it",
            )
        )
        types = cls.types("use")
        return _Clause(form.format(v=verb, t=target, o=phrase, h=hand), [Target(obj, types, side)], obj)

    def _library_purpose(self) -> _Clause:
        type_id, category, purposes = self.rng.choice(self._library_entries)
        types = self._ids(_union((type_id,), self._types_of_category.get(category, ())))
        purpose = self.rng.choice(purposes)
        det = self.rng.choice(DETERMINERS)
        if self.library.get(type_id).category == "non_grasp":  # the hand itself acts: "press the dough"
            verb = purpose.split()[0]
            text = f"{verb} {det} {category}"
            if type_id == "palm_up_support":
                text += self.rng.choice((" from below", " from underneath", " on your palm"))
            return _Clause(text, [Target(category, types)], category, holdable=False)
        form = self.rng.choice(
            ("{p} with {d} {c}", "use {d} {c} to {p}", "take {d} {c} and {p}", "{g} {d} {c}", "{g} {d} {c} to {p}")
        )
        text = form.format(p=purpose, d=det, c=category, g=self._pick(K.GRASP_VERBS))
        return _Clause(text, [Target(category, types)], category)

    def _press(self) -> _Clause:
        cls = self.classes["button"]
        phrase, obj = self._object(cls)
        verbs = K.SWITCH_VERBS if "switch" in obj or "toggle" in obj else K.PRESS_VERBS
        hand, side = self._hand()
        text = f"{self._pick(verbs)} {phrase}{hand}"
        if self.rng.random() < 0.2:
            text = f"{text} with your finger"
        return _Clause(text, [Target(obj, cls.types("press"), side)], obj, holdable=False)

    def _pull(self) -> _Clause:
        cls = self.classes["pull"]
        phrase, obj = self._object(cls)
        hand, side = self._hand()
        verb = self._pick(K.PULL_VERBS)
        text = f"{verb} {phrase}{hand}"
        if self.rng.random() < 0.3:
            text += self.rng.choice((" by its handle", " by the handle", " open", " towards you"))
        return _Clause(text, [Target(obj, cls.hold, side)], obj, holdable=False)

    def _push_panel(self) -> _Clause:
        cls = self.classes["panel"]
        phrase, obj = self._object(cls)
        verb = self._pick(K.PUSH_PANEL)
        tail = self.rng.choice(("", " with your palm", " with the palm of your hand", " with your flat hand", ""))
        if verb in ("push", "press") and self.rng.random() < 0.6:
            tail = self.rng.choice((" shut", " closed", " flat", " down")) + tail
        return _Clause(f"{verb} {phrase}{tail}", [Target(obj, cls.types("press"))], obj, holdable=False)

    def _open_twist(self) -> _Clause:
        cls = self.classes["twist_open"]
        phrase, obj = self._object(cls)
        closing = self.rng.random() < 0.25
        verb = self._pick(K.CLOSE_VERBS if closing else K.OPEN_VERBS)
        types = cls.types("open")
        if "cap" in verb or "bottle" in obj:
            types = _union(types, _codes("PRS TRI"))
        text = f"{verb} {phrase}"
        if verb in ("open", "close") and self.rng.random() < 0.3:
            text += self.rng.choice((" by twisting the lid", " by unscrewing the cap", " by its lid"))
        targets = [Target(obj, self._ids(types))]
        part = next((p for p in ("cap", "lid") if p in verb), None)
        if part:  # "take the cap off the bottle": the cap is what the parser finds
            targets.append(Target(part, self._ids(types)))
        return _Clause(text, targets, obj)

    def _turn_knob(self) -> _Clause:
        cls = self.classes["knob"]
        phrase, obj = self._object(cls)
        text = f"{self._pick(K.TURN_VERBS)} {phrase}" + self.rng.choice(("", " to the left", " all the way", " a bit"))
        return _Clause(text, [Target(obj, cls.hold)], obj, holdable=False)

    def _pour(self) -> _Clause:
        cls = self._class(("loop_handle", "cylinder", "heavy_handle", "twist_open"))
        phrase, obj = self._object(cls)
        liquid, dest = self._pick(K.LIQUIDS), self._pick("cup, glass, mug, bowl, pot, sink, pan, jug, bottle")
        form = self.rng.choice(
            (
                ("pour {l} from {o} into the {d}", obj),
                ("pour {l} out of {o}", obj),
                ("pour some {l} from {o}", obj),
                ("fill the {d} with {l} from {o}", obj),
                ("empty {o} into the {d}", obj),
                ("pour the {l} into the {d}", liquid),
                ("tilt {o} and pour the {l} into the {d}", obj),
                ("pour me some {l}", liquid),
            )
        )
        types = cls.types("pour") if form[1] == obj else self._ids(_codes("TC CH"))
        text = form[0].format(l=liquid, o=phrase, d=dest)
        return _Clause(text, [Target(form[1], types)], obj if form[1] == obj else None)

    def _squeeze(self) -> _Clause:
        cls = self._class(("soft", "cylinder", "ball"))
        phrase, obj = self._object(cls)
        if cls.name == "soft" and self.rng.random() < 0.4:
            return _Clause(f"{self._pick(K.WRING_VERBS)} {phrase}", [Target(obj, cls.types("wring"))], obj)
        return _Clause(f"{self._pick(K.SQUEEZE_VERBS)} {phrase}", [Target(obj, cls.types("squeeze"))], obj)

    def _sweep(self) -> _Clause:
        cls = self.classes["debris"]
        phrase, obj = self._object(cls)
        verb = self._pick(K.SWEEP_VERBS)
        where = self.rng.choice(
            (
                f" off the {self._pick(K.SURFACES)}",
                " into a pile",
                " into your other hand",
                f" off the {self._pick(K.SURFACES)} with the side of your hand",
                " aside",
                f" into the {self._pick('bin, dustpan, bowl, box, sink, trash')}",
                " away",
                " together with your hand",
            )
        )
        return _Clause(f"{verb} {phrase}{where}", [Target(obj, cls.hold)], obj, holdable=False)

    def _support(self) -> _Clause:
        obj = self.rng.choice(list(K.SUPPORTED))
        phrase = f"{self.rng.choice(DETERMINERS)} {obj}"
        verb = self._pick("carry, hold, take, bring, support, lift, balance, pick up, get")
        how = self.rng.choice(
            (
                "from underneath",
                "from below",
                "on your palm",
                "on your upturned palm",
                "on your open hand",
                "with your palm under it",
                "flat on your hand",
                "from the bottom",
                "with your hand underneath",
                "on the flat of your hand",
                "palm up",
                "resting on your palm",
            )
        )
        text = f"{verb} {phrase} {how}" if self.rng.random() < 0.8 else f"{verb} {phrase} to the table {how}"
        return _Clause(text, [Target(obj, self._ids(_codes("SUP")))], obj)

    def _big_bimanual(self) -> _Clause:
        cls = self.classes["bulky"]
        phrase, obj = self._object(cls)
        verb = self._pick("lift, carry, pick up, hug, move, grab, hold, raise, bring")
        how = self.rng.choice(
            (" with both hands", " with both arms", " using two hands", " with two hands", " in both arms", "", "")
        )
        if not how and self.rng.random() < 0.5:
            phrase = phrase.replace(obj, f"{self._pick('big, huge, heavy, large, giant, bulky')} {obj}")
        return _Clause(f"{verb} {phrase}{how}", [Target(obj, cls.hold)], obj, holdable=False)

    def _two_handles(self) -> _Clause:
        cls = self.classes["two_handled"]
        phrase, obj = self._object(cls)
        verb = self._pick("lift, carry, pick up, move, raise, grab, take, bring")
        how = self.rng.choice(
            (
                " by both handles",
                " by its two handles",
                " by the handles on each side",
                " by the side handles",
                " by both of its handles",
                " with both hands",
                " holding both handles",
                " by its handles",
            )
        )
        return _Clause(f"{verb} {phrase}{how}", [Target(obj, self._ids(_codes("HLIFT")))], obj, holdable=False)

    def _handover_text(self, phrase: str) -> str:
        side = self.rng.choice(("left", "right"))
        other = "right" if side == "left" else "left"
        return self.rng.choice(
            (
                f"pass {phrase} to your other hand",
                f"hand {phrase} over to your {side} hand",
                f"move {phrase} from your {other} hand to your {side} hand",
                f"put {phrase} in your other hand",
                f"switch {phrase} to your other hand",
                f"transfer {phrase} to the {side} hand",
                f"swap {phrase} into your {side} hand",
                f"give {phrase} to your other hand",
                f"pass {phrase} from the {other} hand to the {side} hand",
                f"hand {phrase} over to the other hand",
                f"move {phrase} to your other hand",
                f"change {phrase} to the {side} hand",
            )
        )

    def _handover(self) -> _Clause:
        cls = self._class(self.GRASPABLE)
        phrase, obj = self._object(cls)
        return _Clause(self._handover_text(phrase), [Target(obj, self._ids(_codes("HOV")))], obj)

    def _dual(self) -> _Clause:
        a, b = self._class(self.DUAL_CLASSES), self._class(self.DUAL_CLASSES)
        (pa, oa), (pb, ob) = self._object(a), self._object(b)
        side = self.rng.choice(("left", "right", None))
        hand = f"your {side} hand" if side else self.rng.choice(("one hand", "the same hand", "a single hand"))
        dual = self._ids(_codes("DUAL"))
        if self.rng.random() < 0.3 and not oa.endswith("s"):
            plural = oa + ("es" if oa.endswith(("sh", "ch", "x")) else "s")
            verb = self._pick("pick up, carry, hold, grab, take")
            text = f"{verb} {self.rng.choice(('two', 'both', 'the two'))} {plural} in {hand}"
            return _Clause(text, [Target(plural, dual, side)], plural)
        verb = self._pick("pick up, hold, carry, grab, take, get")
        text = self.rng.choice(
            (
                f"{verb} {pa} and {pb} in {hand}",
                f"{verb} {pa} and {pb} together in {hand}",
                f"{verb} both {pa} and {pb} with {hand}",
                f"hold {pa} and {pb} in {hand} at the same time",
            )
        )
        return _Clause(text, [Target(oa, dual, side), Target(ob, dual, side)], ob)

    def _stabilize(self) -> _Clause:
        work = self._pick(K.WORKPIECES)
        tool = self.rng.choice(list(K.TOOLS_FOR_WORK))
        verb = self._pick(K.TOOLS_FOR_WORK[tool])
        stab = self._ids(_codes("STAB"))
        tool_types = _union(self._tool_types(tool), stab)
        work_types = _union(stab, self._ids(_codes("PALM CLAMP")))
        side = self.rng.choice(("left", "right"))
        other = "right" if side == "left" else "left"
        text = self.rng.choice(
            (
                f"hold the {work} steady and {verb} it with the {tool}",
                f"hold the {work} with one hand and {verb} it with the {tool} in the other",
                f"steady the {work} with your {side} hand while you {verb} it with the {tool}",
                f"keep the {work} still with your {side} hand and {verb} it with the {tool} in your {other}",
                f"hold the {work} in place and {verb} it using the {tool}",
                f"{verb} the {work} with the {tool} while holding it steady",
                f"hold the {work} down and {verb} it with the {tool}",
            )
        )
        return _Clause(text, [Target(work, work_types), Target(tool, tool_types)], tool)

    def _tool_types(self, tool: str) -> Types:
        for cls in self.classes.values():
            if tool in cls.objects:
                return cls.types("use")
        return self._ids(_codes("TFW SDW"))

    def _implicit_tool(self) -> _Clause:
        verb = self.rng.choice(list(K.IMPLICIT_TOOL_VERBS))
        codes, targets = K.IMPLICIT_TOOL_VERBS[verb]
        return _Clause(f"{verb} {self._pick(targets)}", [Target(verb, self._ids(_codes(codes)))], None, holdable=False)

    def _throw(self) -> _Clause:
        cls = self._class(("ball", "small_round"))
        phrase, obj = self._object(cls)
        verb = self._pick(K.THROW_VERBS)
        tail = self.rng.choice(("", " to me", " into the basket", " across the table", " back", " over here"))
        return _Clause(f"{verb} {phrase}{tail}", [Target(obj, cls.types("throw"))], obj)

    def _part(self) -> _Clause:
        cls = self._class([n for n, c in self.classes.items() if c.parts and n in self.GRASPABLE])
        phrase, obj = self._object(cls)
        part = self.rng.choice(cls.parts)
        det = self.rng.choice(("its", "the"))
        verb = self._pick(K.GRASP_VERBS)
        text = self.rng.choice((f"{verb} {phrase} by {det} {part}", f"{verb} the {part} of the {obj}"))
        return _Clause(text, [Target(obj, cls.hold)], obj)

    def _contrast(self) -> _Clause:
        """An object of a special context (two in one hand, from underneath, a tool on a workpiece) taken
        the plain way, so that the object alone does not decide the context."""
        r = self.rng.random()
        if r < 0.4:
            cls = self._class(self.DUAL_CLASSES)
            phrase, obj = self._object(cls)
            types = cls.hold
        elif r < 0.75:
            obj = self.rng.choice([o for o, codes in K.SUPPORTED.items() if codes])
            phrase, types = f"{self.rng.choice(DETERMINERS)} {obj}", self._ids(_codes(K.SUPPORTED[obj]))
        else:
            obj = self.rng.choice(list(K.TOOLS_FOR_WORK))
            phrase, types = f"{self.rng.choice(DETERMINERS)} {obj}", self._tool_types(obj)
        hand, side = self._hand()
        return _Clause(f"{self._pick(K.GRASP_VERBS)} {phrase}{hand}{self._tail()}", [Target(obj, types, side)], obj)

    def _several(self) -> _Clause:
        """Several objects of one verb, taken one after another."""
        picked = [self._class(self.GRASPABLE) for _ in range(self.rng.choice((2, 2, 3)))]
        objs = [self._object(c) for c in picked]
        phrases = [p for p, _ in objs]
        listed = ", ".join(phrases[:-1]) + (", and " if len(phrases) > 2 and self.rng.random() < 0.5 else " and ")
        verb = self._pick("collect, pick up, grab, gather, bring, take, put away, fetch, get")
        tail = self.rng.choice(("", f" from the {self._pick(K.PLACES)}", " one by one", ""))
        targets = [Target(o, c.hold) for (_, o), c in zip(objs, picked, strict=True)]
        return _Clause(f"{verb} {listed}{phrases[-1]}{tail}", targets, None, holdable=False)

    def _two_hands(self) -> _Clause:
        """Two objects, one in each hand, said in one clause."""
        a, b = self._class(self.GRASPABLE), self._class(self.GRASPABLE)
        (pa, oa), (pb, ob) = self._object(a), self._object(b)
        side = self.rng.choice(("left", "right"))
        other = "right" if side == "left" else "left"
        prep = self.rng.choice(("with your", "in your", "with the", "using your"))
        verb = self._pick("hold, pick up, grab, take, carry, lift, get")
        text = self.rng.choice(
            (
                f"{verb} {pa} {prep} {side} hand and {pb} {prep} {other} hand",
                f"{verb} {pa} {prep} {side} and {pb} {prep} {other}",
                f"{prep} {side} hand {verb} {pa} and {prep} {other} hand {verb} {pb}",
                f"{verb} {pa} {prep} {side} hand and {pb} with the other",
                f"{verb} {pa} and {pb} with your other hand",
                f"{verb} {pa}, then {self._pick(K.GRASP_VERBS)} {pb} with your other hand",
                f"{verb} {pa} and take {pb} in the other hand",
            )
        )
        return _Clause(text, [Target(oa, a.hold, side), Target(ob, b.hold, other)], ob)

    # ------------------------------------------------------------------ commands
    def _clause(self) -> _Clause:
        family = self.rng.choices(list(self.FAMILIES), weights=list(self.FAMILIES.values()))[0]
        clause = getattr(self, f"_{family}")()
        clause.family = family  # type: ignore[attr-defined]
        return clause

    def _follow_up(self, first: _Clause) -> _Clause | None:
        """A clause about the object of ``first`` ("... and put it in the sink", "... hand it over")."""
        if not first.obj or not first.holdable:
            return None
        r = self.rng.random()
        if r < 0.45:
            prep = self.rng.choice(("in", "into", "on", "back on", "back in", "onto"))
            return _Clause(f"{self._pick(K.PLACE_VERBS)} it {prep} the {self._pick(K.DESTINATIONS)}")
        if r < 0.7:
            return _Clause(self._handover_text("it"), [Target(first.obj, self._ids(_codes("HOV")))])
        if r < 0.85:
            return _Clause(
                self.rng.choice(("shake it", "turn it around", "hold it up", "bring it here", "give it a wipe"))
            )
        return None

    def sample(self) -> Sample:
        spoken = self.rng.random() < 0.45
        clauses = [self._clause()]
        r = self.rng.random()
        if r < 0.2:
            follow = self._follow_up(clauses[0])
            if follow:
                clauses.append(follow)
        elif r < 0.5:
            clauses.append(self._clause())
            if self.rng.random() < 0.3:
                clauses.append(self._clause())
        family = "+".join(getattr(c, "family", "follow") for c in clauses)
        text = self._join([c.text for c in clauses], spoken)
        targets = tuple(t for c in clauses for t in c.targets)
        text = self._style(text, spoken, with_lead=not family.startswith("indirect"))
        return Sample(text, targets, "spoken" if spoken else "written", family)

    def _join(self, texts: list[str], spoken: bool) -> str:
        out = texts[0]
        for t in texts[1:]:
            if spoken:
                joiner = self.rng.choice(
                    (" then ", " and then ", " and ", " after that ", " and uh ", " then um ", " ")
                )
            else:
                joiner = self.rng.choice(
                    (", then ", " and then ", ". Then ", ", and ", " and ", "; then ", ". After that, ")
                )
            out = f"{out}{joiner}{t}"
        if len(texts) > 1 and self.rng.random() < 0.15:
            out = f"first {out}"
        return out

    def _style(self, text: str, spoken: bool, with_lead: bool = True) -> str:
        rng = self.rng
        if not spoken:
            lead = self._pick(K.WRITTEN_LEADS) if with_lead else ""
            text = f"{lead}{text}{self._pick(K.WRITTEN_TAILS)}"
            text = text[0].upper() + text[1:]
            end = "?" if lead.strip().lower().startswith(("could", "can", "would")) else "."
            return text + end if rng.random() < 0.85 else text
        text = f"{self._pick(K.SPOKEN_LEADS) if with_lead else ''}{text}{self._pick(K.SPOKEN_TAILS)}".lower()
        text = re.sub(r"[.;,!?]", "", text)
        words = text.split()
        out: list[str] = []
        for i, w in enumerate(words):
            if w == "you" and rng.random() < 0.25:
                w = "u"
            elif w == "your" and rng.random() < 0.25:
                w = "ur"
            elif w in K.MISHEARD and rng.random() < 0.12:
                w = rng.choice(_split(K.MISHEARD[w]))
            elif w == "the" and rng.random() < 0.06:
                continue
            elif len(w) > 6 and rng.random() < 0.02:
                k = rng.randrange(1, len(w) - 2)
                w = w[:k] + w[k + 1] + w[k] + w[k + 2 :]  # a typo: two letters swapped
            out.append(w)
            if i < len(words) - 1 and rng.random() < 0.05:
                out.append(rng.choice(_split(K.FILLER_WORDS)))
            elif rng.random() < 0.015:
                out.append(w)  # a repeated word
        text = " ".join(out)
        for compound, split in (("screwdriver", "screw driver"), ("toothbrush", "tooth brush"), ("teapot", "tea pot")):
            if compound in text and rng.random() < 0.3:
                text = text.replace(compound, split)
        return text

    def generate(self, n: int) -> Iterator[Sample]:
        for _ in range(n):
            yield self.sample()


def generate(library: TypeLibrary, n: int, seed: int = 0) -> list[Sample]:
    """``n`` samples of the corpus of ``seed``."""
    return list(CorpusGenerator(library, seed).generate(n))
