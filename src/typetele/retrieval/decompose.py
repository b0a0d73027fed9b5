"""Split an operator's command into steps and the objects each hand must serve.

A light, rule-based reading of English manipulation commands: clauses are cut at
sequencers ("then", "after that", full stops), each clause's verb is classed (grasp,
contact, tool use, pouring, release, hand-over) and its noun phrases are classed by the
word before them (direct object, instrument, source, destination, part). Only the
function words and verb classes below are listed; objects are never listed, so any
object name works.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field

# ----------------------------------------------------------------- word classes
DETERMINERS = frozenset(
    [
        "the",
        "a",
        "an",
        "this",
        "that",
        "these",
        "those",
        "my",
        "your",
        "his",
        "her",
        "its",
        "their",
        "our",
        "some",
        "any",
        "each",
        "every",
        "another",
        "other",
        "one",
        "two",
        "three",
        "single",
        "few",
        "several",
    ]
)
PRONOUNS = frozenset(
    [
        "it",
        "them",
        "this",
        "that",
        "these",
        "those",
        "one",
        "ones",
        "him",
        "her",
        "myself",
        "yourself",
        "itself",
        "themselves",
        "ourselves",
        "himself",
        "herself",
    ]
)
PREPOSITIONS = frozenset(
    [
        "into",
        "in",
        "onto",
        "on",
        "to",
        "toward",
        "towards",
        "from",
        "with",
        "by",
        "at",
        "of",
        "off",
        "out",
        "over",
        "under",
        "inside",
        "through",
        "across",
        "around",
        "behind",
        "beside",
        "between",
        "near",
        "along",
        "against",
        "within",
        "without",
        "upon",
        "underneath",
        "below",
        "above",
        "beneath",
        "via",
        "using",
        "for",
        "so",
        "as",
        "like",
    ]
)
CONJUNCTIONS = frozenset(
    [
        "and",
        "or",
        "then",
        "while",
        "after",
        "before",
        "until",
        "but",
        "also",
        "still",
        "again",
        "first",
        "finally",
        "next",
    ]
)
FILLERS = frozenset(
    [
        "i",
        "you",
        "we",
        "me",
        "please",
        "want",
        "wants",
        "would",
        "like",
        "need",
        "needs",
        "let",
        "lets",
        "could",
        "should",
        "must",
        "will",
        "just",
        "now",
        "up",
        "down",
        "away",
        "back",
        "together",
        "apart",
        "open",
        "closed",
        "shut",
        "steady",
        "still",
        "gently",
        "carefully",
        "slowly",
        "firmly",
        "quickly",
        "tightly",
        "dry",
        "clean",
        "flat",
        "empty",
        "full",
        "there",
        "here",
        "is",
        "are",
        "be",
        "been",
        "being",
        "am",
        "do",
        "does",
        "make",
        "sure",
        "try",
        "same",
        "time",
        "simultaneously",
        "once",
        "more",
        "then",
        "too",
        "very",
        "all",
    ]
)
BODY = frozenset(
    [
        "hand",
        "hands",
        "palm",
        "palms",
        "finger",
        "fingers",
        "thumb",
        "thumbs",
        "fingertip",
        "fingertips",
        "arm",
        "arms",
        "wrist",
        "side",
        "edge",
        "fist",
        "knuckles",
    ]
)
# nouns that follow a light verb ("take a sip") or name what a tool makes ("drill a hole"): never held
EVENT_NOUNS = frozenset(
    [
        "drink",
        "sip",
        "bite",
        "look",
        "step",
        "break",
        "rest",
        "photo",
        "picture",
        "breath",
        "seat",
        "hole",
        "circle",
        "line",
        "mark",
        "note",
        "name",
        "signature",
        "cut",
        "slice",
        "turn",
        "foam",
        "pieces",
        "half",
        "halves",
        "wipe",
        "hand",
        "favor",
        "favour",
        "moment",
        "go",
    ]
)
SUBSTANCES = frozenset(
    [
        "water",
        "milk",
        "juice",
        "coffee",
        "tea",
        "soup",
        "sauce",
        "ketchup",
        "mustard",
        "mayonnaise",
        "soap",
        "lotion",
        "shampoo",
        "cleaner",
        "detergent",
        "oil",
        "vinegar",
        "wine",
        "beer",
        "liquid",
        "contents",
        "content",
        "sugar",
        "salt",
        "pepper",
        "flour",
        "rice",
        "cereal",
        "sand",
        "soil",
        "glue",
        "paint",
        "cream",
        "honey",
        "jam",
        "syrup",
        "batter",
        "foam",
        "dough",
        "powder",
        "seeds",
        "ink",
        "gel",
        "toothpaste",
        "soda",
        "lemonade",
        "broth",
        "gravy",
        "smoothie",
        "ice",
    ]
)
PARTICLES = frozenset(["up", "down", "out", "off", "away", "back", "over"])
PARTS = frozenset(
    [
        "handle",
        "handles",
        "lid",
        "lids",
        "cap",
        "caps",
        "edge",
        "edges",
        "rim",
        "side",
        "sides",
        "knob",
        "trigger",
        "button",
        "pump",
        "top",
        "bottom",
        "neck",
        "body",
        "grip",
        "base",
        "spout",
        "strap",
        "straps",
        "loop",
        "loops",
        "corner",
        "corners",
        "end",
        "ends",
        "tip",
    ]
)

VERB_CLASSES: dict[str, str] = {}
for _cls, _words in {
    "grasp": "pick grab grasp take lift hold carry get collect bring remove raise catch hug keep fetch "
    "retrieve store move transfer balance support lug clutch cradle grip seize snatch swing wave wield dip "
    "drink sip eat taste stack pack unpack load unload haul drag hoist steady stabilize stabilise secure brace",
    "contact": "press push poke tap touch pull sweep wipe slide knock ring open close shut turn twist "
    "unscrew screw rotate roll pat flatten scrape tilt shake squeeze wring crush type click flip switch "
    "unlock lock unplug plug insert pinch scrub wash rinse polish rub dust crack hit strike pry peel fold "
    "crumple tear rip knead stroke pet smooth nudge shove jab dial honk buzz squash mash",
    "tool": "cut snip saw drill write draw sign stir spread spray hammer tighten loosen glue paint brush scoop "
    "mark staple whisk chop slice mix sketch squirt beat mist water trim prune clip sew sand file sharpen "
    "vacuum mince dice grate carve shave comb drive nail measure weld solder",
    "pour": "pour empty dump tip dispense sprinkle fill serve refill ladle drizzle splash",
    "release": "place put drop release set lay leave throw toss hang return deposit stow",
    "handover": "hand pass give handover",
    "use": "use",
}.items():
    for _w in _words.split():
        VERB_CLASSES[_w] = _cls
# verbs that are also common nouns: a verb only where the clause starts with them ("water the plants"),
# a noun elsewhere ("a glass of water", "with the hammer")
NOUN_VERBS = frozenset(
    [
        "water",
        "mist",
        "hammer",
        "nail",
        "file",
        "brush",
        "paint",
        "sand",
        "dice",
        "comb",
        "glue",
        "mark",
        "type",
        "ladle",
        "clip",
        "saw",
        "drill",
        "staple",
        "spray",
        "tip",
        "vacuum",
        "dust",
        "switch",
        "ring",
        "plug",
        "lock",
        "stack",
        "pack",
        "load",
        "support",
        "store",
        "squash",
        "press",
        "crack",
        "drink",
        "set",
    ]
)
# words that may introduce a clause before its verb ("could you please ...", "I want to ...")
LEAD_WORDS = frozenset(
    [
        "to",
        "please",
        "can",
        "could",
        "would",
        "will",
        "you",
        "i",
        "we",
        "want",
        "need",
        "like",
        "let",
        "lets",
        "let's",
        "us",
        "me",
        "also",
        "now",
        "just",
        "first",
        "then",
        "and",
        "kindly",
        "go",
        "try",
        "help",
        "should",
        "must",
        "gently",
        "carefully",
        "slowly",
        "quickly",
    ]
)

# words that never name an object: requests, politeness, hedges, time, and the hands' sides
NON_OBJECT = frozenset(
    [
        "help",
        "mind",
        "love",
        "sec",
        "quick",
        "real",
        "bit",
        "moment",
        "minute",
        "ahead",
        "us",
        "if",
        "when",
        "because",
        "unless",
        "though",
        "whether",
        "something",
        "anything",
        "everything",
        "stuff",
        "thanks",
        "thank",
        "okay",
        "ok",
        "wait",
        "way",
        "lot",
        "left",
        "right",
        "please",
        "kindly",
        "maybe",
        "perhaps",
        "probably",
        "really",
        "again",
        "someone",
        "somebody",
    ]
)
SIDES = frozenset(["left", "right", "other", "both", "one", "same", "two", "your", "my", "the", "his", "her"])
SUBJECTS = frozenset(["you", "u", "i", "we", "he", "she", "they", "someone", "somebody", "anyone"])

_IRREGULAR = {
    "took": "take",
    "taken": "take",
    "held": "hold",
    "brought": "bring",
    "caught": "catch",
    "got": "get",
    "kept": "keep",
    "put": "put",
    "set": "set",
    "cut": "cut",
    "wrote": "write",
    "written": "write",
    "drew": "draw",
    "drawn": "draw",
    "threw": "throw",
    "thrown": "throw",
    "laid": "lay",
    "gave": "give",
    "spread": "spread",
    "shut": "shut",
    "hung": "hang",
    "swept": "sweep",
    "drank": "drink",
}
SEQUENCERS = re.compile(
    r"(?:[.;!?](?:\s|$))|\b(?:and\s+then|then|after\s+that|afterwards|afterward|next|finally|lastly|before\s+that)\b",
    re.IGNORECASE,
)
SIMULTANEOUS = re.compile(r"\b(?:while|whilst|at\s+the\s+same\s+time|simultaneously|meanwhile|still\s+holding)\b", re.I)
HAND_PHRASE = re.compile(
    r"\b(?:with|in|using|by|from|to|into|on)?\s*(?:the|my|your|his|her|its|their|one)?\s*"
    r"(?P<which>left|right|other|same|one|both|two)\s+(?:hand|hands|arm|arms|palm)\b"
    r"|\b(?:with|in|using|into)\s+(?:the\s+|your\s+|my\s+)?(?P<bare>left|right)\b(?!\s+(?:side|one|of)\b)"
    r"|\bwith\s+(?:the\s+)?other\b(?!\s+\w+\s+\w)",
    re.IGNORECASE,
)


def _which(match: re.Match[str]) -> str:
    return (match.group("which") or match.group("bare") or "other").lower()


_TOKEN = re.compile(r"[a-z][a-z0-9'-]*|\d+(?:\.\d+)?|[,]")


def lemma(word: str) -> str:
    """A crude verb lemma: irregular forms, then -ing / -ed / -s endings."""
    w = word.lower()
    if w in _IRREGULAR:
        return _IRREGULAR[w]
    if w in VERB_CLASSES:
        return w
    for suffix, repl in (
        ("ying", "y"),
        ("ing", ""),
        ("ing", "e"),
        ("ied", "y"),
        ("ed", ""),
        ("ed", "e"),
        ("es", ""),
        ("s", ""),
    ):
        if w.endswith(suffix) and len(w) - len(suffix) >= 2:
            stem = w[: -len(suffix)] + repl
            if stem in VERB_CLASSES:
                return stem
            if len(stem) > 2 and stem[-1] == stem[-2] and stem[:-1] in VERB_CLASSES:  # "grabbed"
                return stem[:-1]
    return w


def verb_class(word: str) -> str | None:
    return VERB_CLASSES.get(lemma(word))


def _singular(word: str) -> str:
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "sses", "xes")):
        return word[:-2]
    if word.endswith("s") and not word.endswith(("ss", "us", "is")) and len(word) > 3:
        return word[:-1]
    return word


@dataclass
class Mention:
    """A noun phrase that a hand may have to serve.

    Attributes:
        text: the phrase, with "X of Y" turned into "Y X" ("large box lid").
        head: its last noun, singular.
        verb: lemma of the clause's verb, or ``None``.
        relation: ``object`` (direct object), ``instrument`` (with/using), ``source`` (pour from),
            ``destination`` (into/onto/...), ``location``, or ``implicit`` (a tool only the verb names).
        part: the part it is taken by ("handle"), if said.
        hand: ``left``/``right``/``both``/``other``, if said.
        pronoun: the phrase is "it"/"them" (refers back).
    """

    text: str
    head: str
    verb: str | None
    relation: str
    clause: str
    part: str | None = None
    hand: str | None = None
    pronoun: bool = False
    modifiers: tuple[str, ...] = ()
    start: int = -1
    substance_of: str | None = None


@dataclass
class Clause:
    """One clause: its text, verb, mentions and cues."""

    text: str
    verb: str | None
    verb_class: str | None
    mentions: list[Mention]
    sequential: bool  # starts after "then" / a full stop (not "and" / "while")
    simultaneous: bool
    cues: set[str] = field(default_factory=set)
    verb_listed: bool = True  # the verb is a known action word (not read as a verb from its position alone)


def _char_starts(tokens: list[str]) -> list[int]:
    """Character offset of each token in ``" ".join(tokens)``."""
    out, pos = [], 0
    for tok in tokens:
        out.append(pos)
        pos += len(tok) + 1
    return out


def _hand_of(text: str) -> str | None:
    found = [_which(m) for m in HAND_PHRASE.finditer(text)]
    for which in found:
        which = which.lower()
        if which in ("left", "right"):
            return which
        if which in ("both", "two"):
            return "both"
        if which in ("other",):
            return "other"
    return None


def _cues(text: str) -> set[str]:
    t = text.lower()
    cues: set[str] = set()
    if re.search(
        r"\b(?:both|two)\s+(?:hands|arms|palms)\b|\bwith\s+both\b|\bbimanual|"
        r"\b(?:both|two)\s+(?:\w+\s+)?(?:handles|grips|ends)\b",
        t,
    ):
        cues.add("both_hands")
    if re.search(
        r"\bhand(?:s|ing|ed)?\s+(?:\w+\s+){0,3}over\b|\bhandover\b|\bpass(?:es|ed|ing)?\b.*\b(?:hand|other)\b|"
        r"\bfrom\s+(?:the\s+|one\s+)?(?:left|right|one)\s+hand\s+(?:in)?to\s+(?:the\s+)?(?:right|left|other)\b|"
        r"\btransfer\w*\b.*\b(?:hand|other)\b|\bgive\w*\b.*\bother\s+hand\b|"
        r"\b(?:to|into|in)\s+(?:your\s+|the\s+|my\s+)?other\s+hand\b|\b(?:swap|switch)\w*\b.*\bhand\b",
        t,
    ):
        cues.add("handover")
    if re.search(
        r"\b(?:one|same)\s+hand\b.*\b(?:two|both|also|second|while|still|same\s+time)\b|"
        r"\b(?:also|second|another)\b.*\bsame\s+hand\b|\bsame\s+hand\b.*\bstill\b|"
        r"\btwo\s+\w+(?:\s+\w+)?\s+(?:objects\s+)?(?:with|in)\s+one\s+hand|"
        r"\b(?:same|one|single)\s+hand\b.*\bwithout\s+(?:letting\s+go|releasing|dropping|putting)|"
        r"\bwithout\s+(?:letting\s+go|releasing|dropping|putting)\b.*\b(?:same|one|single)\s+hand\b|"
        r"\b(?:both|together|two\s+\w+)\s+in\s+(?:the\s+)?(?:same|one|a\s+single)\s+hand\b|"
        r"\b\w+\s+and\s+(?:the\s+|a\s+)?\w+(?:\s+\w+)?\s+in\s+(?:one|the\s+same|a\s+single)\s+hand\b",
        t,
    ):
        cues.add("same_hand")
    if re.search(r"\bsteady|\bstill\b(?!\s+holding)|\bin\s+place\b|\bstabili[sz]", t):
        cues.add("steady")
    if SIMULTANEOUS.search(t):
        cues.add("simultaneous")
    if re.search(r"\b(?:big|large|huge|bulky|giant|oversized|wide|heavy)\b", t):
        cues.add("large")
    return cues


def _tokens(text: str) -> list[str]:
    return _TOKEN.findall(text.lower().replace("’", "'"))


def _is_function(tok: str) -> bool:
    return (
        tok == ","
        or tok in NON_OBJECT
        or (tok in LEAD_WORDS and tok != "can")
        or tok in DETERMINERS
        or tok in PREPOSITIONS
        or tok in CONJUNCTIONS
        or tok in FILLERS
        or tok in PRONOUNS
        or (tok.endswith("ly") and len(tok) > 4)
    )


def _at_clause_start(tokens: list[str], i: int) -> bool:
    """Whether only lead words ("could you please", "I want to") or a hand phrase come before token ``i``."""
    j = i - 1
    while j >= 0 and (
        tokens[j] in LEAD_WORDS
        or tokens[j] in BODY
        or tokens[j] in DETERMINERS
        or tokens[j] in ("with", "using", "left", "right", "other", "same", "both", ",")
    ):
        j -= 1
    return j < 0


def _opens_object(tokens: list[str], i: int) -> bool:
    """Whether an object starts at token ``i``: a determiner, "it"/"them", or a particle before one."""
    tok = tokens[i] if i < len(tokens) else ""
    if tok in DETERMINERS or tok in ("it", "them"):
        return True
    nxt = tokens[i + 1] if i + 1 < len(tokens) else ""
    return tok in PARTICLES and (nxt in DETERMINERS or nxt in ("it", "them"))


def _content_flags(tokens: list[str]) -> list[bool]:
    """Whether each token belongs to a noun phrase; a verb word does only inside one ("the spray bottle")."""
    flags: list[bool] = []
    for i, tok in enumerate(tokens):
        nxt = tokens[i + 1] if i + 1 < len(tokens) else ""
        prev = tokens[i - 1] if i > 0 else ""
        if _is_function(tok) or (tok == "can" and (prev in ("i", "you", "we", "it") or nxt in SUBJECTS)):
            flags.append(False)  # "can" the modal, not the can
        elif (
            len(tok) > 4 and tok.endswith(("ing", "ed")) and prev not in DETERMINERS and (not nxt or _is_function(nxt))
        ):
            flags.append(False)  # "the card lying on", "the tray balanced on"; not "the frying pan"
        elif verb_class(tok) and prev not in DETERMINERS and _opens_object(tokens, i + 1):
            flags.append(False)  # a verb before its object: "the mug grab it", "the bottle spray the plant"
        elif verb_class(tok):
            if tok in NOUN_VERBS and prev not in DETERMINERS:
                flags.append(not _at_clause_start(tokens, i))  # "water the plants" / "pour water into"
            elif prev in BODY or prev == "of":
                flags.append(prev == "of")  # "with your left hand hold ..."; "a glass of water"
            else:
                flags.append(i > 0 and (tokens[i - 1] in DETERMINERS or flags[i - 1]))
        elif (
            _opens_object(tokens, i + 1)
            and nxt not in ("one", "two", "three")
            and tok not in ("both", "either", "neither")
            and _at_clause_start(tokens, i)
        ):
            flags.append(False)  # an unlisted verb: "scrub the pot", "could you fold the towel", "jot down my"
        else:
            flags.append(True)
    return flags


def unlisted_verbs(tokens: list[str], flags: list[bool]) -> set[int]:
    """Positions of words read as verbs by position alone (not in :data:`VERB_CLASSES`)."""
    return {
        i
        for i, tok in enumerate(tokens)
        if not flags[i]
        and not verb_class(tok)
        and not _is_function(tok)
        and tok not in ("can", "both", "either", "neither")
        and tok not in BODY
        and tok.isalpha()
    }


def _phrases(tokens: list[str], flags: list[bool]) -> list[tuple[int, int]]:
    """Spans ``[start, end)`` of runs of content words."""
    spans: list[tuple[int, int]] = []
    start = None
    for i, content in enumerate(flags):
        if content and start is None:
            start = i
        elif not content and start is not None:
            spans.append((start, i))
            start = None
    if start is not None:
        spans.append((start, len(tokens)))
    return spans


def _relation(tokens: list[str], start: int, verb_cls: str | None) -> str:
    j = start - 1
    while j >= 0 and (
        tokens[j] in DETERMINERS
        or (tokens[j] in FILLERS and (not verb_class(tokens[j]) or (j > 0 and tokens[j - 1] in DETERMINERS)))
    ):
        j -= 1  # "pick up the", "with that empty"; but "to open the", "empty the": verbs
    before = tokens[j] if j >= 0 else ""
    if before in (*PARTICLES, "on", "in") and j > 0 and verb_class(tokens[j - 1]):
        return "object"  # "take out the screwdriver", "pick up the ball", "turn on the tap"
    if j >= 1 and tokens[j - 1] == "to" and before not in PREPOSITIONS and not verb_class(before):
        return "purpose"  # "to pause the video", "to make foam": what the action is for
    if before in ("with", "using", "via") or lemma(before) == "use":
        return "instrument"
    if before == "from":
        return "source" if verb_cls == "pour" else "location"
    if before == "by":
        return "part"
    if before == "of":
        return "location"  # "out of the bowl", "in front of the sink": not held
    if before in (
        "into",
        "in",
        "onto",
        "on",
        "to",
        "toward",
        "towards",
        "at",
        "over",
        "under",
        "inside",
        "across",
        "through",
        "beside",
        "near",
        "behind",
        "against",
        "off",
        "around",
        "along",
        "underneath",
        "below",
        "above",
        "upon",
        "within",
        "out",
        "between",
    ):
        return "destination"
    return "object"


def _make_mention(
    tokens: list[str], span: tuple[int, int], verb: str | None, verb_cls: str | None, clause: str
) -> Mention | None:
    words = [w for w in tokens[span[0] : span[1]] if not w.isdigit()]
    if not words:
        return None
    head = _singular(words[-1])
    owned = span[0] > 0 and tokens[span[0] - 1] in ("its", "their")  # "by its edges": a part, not a hand's edge
    if (head in BODY and not owned) or head in EVENT_NOUNS or words[-1] in EVENT_NOUNS:
        return None
    return Mention(
        text=" ".join(words),
        head=head,
        verb=verb,
        relation=_relation(tokens, span[0], verb_cls),
        clause=clause,
        modifiers=tuple(words[:-1]),
        start=span[0],
    )


def _merge_of(tokens: list[str], spans: list[tuple[int, int]]) -> list[tuple[tuple[int, int], tuple[int, int] | None]]:
    """Pairs ``(span, of-span)`` where "X of (the) Y" joins Y to X."""
    out: list[tuple[tuple[int, int], tuple[int, int] | None]] = []
    skip: set[int] = set()
    for k, span in enumerate(spans):
        if k in skip:
            continue
        other = None
        if k + 1 < len(spans):
            between = tokens[span[1] : spans[k + 1][0]]
            if between and between[0] == "of" and all(t in DETERMINERS or t == "of" for t in between):
                other = spans[k + 1]
                skip.add(k + 1)
        out.append((span, other))
    return out


def parse_clause(text: str, sequential: bool, simultaneous: bool, inherited_verb: str | None = None) -> Clause:
    """Read one clause: its verb, its mentions with relations, and cues."""
    tokens = _tokens(text)
    flags = _content_flags(tokens)
    unlisted = unlisted_verbs(tokens, flags)
    verbs = [
        (i, lemma(t))
        for i, t in enumerate(tokens)
        if not flags[i] and (verb_class(t) or i in unlisted) and not (t in BODY and i > 0 and tokens[i - 1] in SIDES)
    ]  # "your right hand" names a hand, not the verb "to hand"
    use_at = next((i for i, v in verbs if v == "use"), None)
    main = [(i, v) for i, v in verbs if v != "use"]
    verb = main[0][1] if main else ("use" if use_at is not None else inherited_verb)
    verb_cls = (VERB_CLASSES.get(verb) or ("act" if main and main[0][0] in unlisted else None)) if verb else None
    cut = tokens.index("without") if "without" in tokens else len(tokens)  # "without letting go of the pen"
    mentions: list[Mention] = []
    for span, of_span in _merge_of(tokens, _phrases(tokens[:cut], flags[:cut])):
        mention = _make_mention(tokens, span, verb, verb_cls, text)
        if mention is None:
            continue
        if of_span is not None:
            owner = _make_mention(tokens, of_span, verb, verb_cls, text)
            if owner is not None:
                if mention.head in PARTS:  # "the handle of the pan": the pan, by its handle
                    mention = Mention(
                        text=f"{owner.text} {mention.text}",
                        head=owner.head,
                        verb=verb,
                        relation=mention.relation,
                        clause=text,
                        part=mention.head,
                        modifiers=owner.modifiers,
                        start=mention.start,
                    )
                else:  # "a glass of water", "the jar of jam": the container
                    mention.text = f"{mention.text} of {owner.text}"
        if (
            use_at is not None
            and mention.relation == "object"
            and mention.start > use_at
            and not any(i < mention.start for i, _ in main if i > use_at)
        ):
            mention.relation = "instrument"  # "use the scissors to cut ..."
        mentions.append(mention)
    for i, tok in enumerate(tokens[:cut]):  # "place it", "cut it with ...": refers back
        if tok in ("it", "them") and i > 0:
            mentions.append(
                Mention(
                    text=tok,
                    head=tok,
                    verb=verb,
                    relation=_relation(tokens, i, verb_cls),
                    clause=text,
                    pronoun=True,
                    start=i,
                )
            )
    mentions.sort(key=lambda m: m.start)
    for k, m in enumerate(mentions):
        named_before = any(not x.pronoun for x in mentions[:k])
        if m.head in PARTS and m.start > 0 and tokens[m.start - 1] in ("its", "their") and not m.part and named_before:
            m.relation = "part"  # "press its pump": the part of what is already named ("twist off its lid": the lid)
        if m.head in SUBSTANCES and " of " not in m.text and m.relation in ("object", "destination"):
            m.substance_of = m.relation  # "pour the milk": what it was before it was read as a substance
            m.relation = "substance"
    if any(m.relation == "substance" for m in mentions):
        for m in mentions:
            if m.relation == "location" and tokens[max(m.start - 1, 0)] in DETERMINERS | {"from"}:
                m.relation = "source"  # "squeeze ketchup from the sauce bottle"
    for k, m in enumerate(mentions):  # "the bag by its handles": the bag, taken by its handles
        if m.relation != "part":
            continue
        owner = next(  # the nearest object before it ("the book from the desk by its edges": the book)
            (x for x in reversed(mentions[:k]) if x.relation in ("object", "instrument", "source", "substance")),
            None,
        )
        if owner is not None and not owner.pronoun and not owner.part:
            owner.part = m.text
    if verb_cls == "act":  # an unlisted verb works a tool if the clause names one, else handles its object
        verb_cls = "tool" if any(m.relation == "instrument" for m in mentions) else "grasp"
    hands = [(m.start(), _which(m)) for m in HAND_PHRASE.finditer(" ".join(tokens))]
    char_starts = _char_starts(tokens)
    held = [m for m in mentions if m.relation in ("object", "instrument", "source", "part")]
    for k, m in enumerate(held):
        begin = char_starts[m.start] if m.start >= 0 else 0
        end = char_starts[held[k + 1].start] if k + 1 < len(held) else 10**9
        after = [w for pos, w in hands if begin <= pos < end]
        chosen = after[0] if after else (hands[0][1] if len(hands) == 1 and len(held) == 1 else None)
        if chosen is None and len(hands) == 1 and k == 0 and len({x.text for x in held if not x.pronoun}) <= 1:
            chosen = hands[0][1]
        m.hand = (
            {
                "both": "both",
                "two": "both",
                "left": "left",
                "right": "right",
                "other": "other",
                "one": None,
                "same": "same",
            }.get(chosen)
            if chosen
            else None
        )
    return Clause(
        text=text,
        verb=verb,
        verb_class=verb_cls,
        mentions=mentions,
        sequential=sequential,
        simultaneous=simultaneous or bool(SIMULTANEOUS.search(text)),
        cues=_cues(text),
        verb_listed=bool(verb) and not (main and main[0][0] in unlisted),
    )


_LEADING_HAND = re.compile(
    r"^\s*(?:with|using|in)\s+(?:the|my|your|his|her|their|one|its)?\s*(?:left|right|other|same|free)?\s*"
    r"(?:hand|palm|fingers)\s*,?\s*"
)


def _split_and(text: str) -> list[str]:
    """Split at "and" / "while" only where a new verb follows ("pick it up and place it")."""
    parts = re.split(r"\s*(,\s*and|,|\band\b|\bwhile\b|\bwhilst\b)\s+", text)
    out: list[str] = [parts[0]]
    for k in range(1, len(parts), 2):
        joiner, rest = parts[k], parts[k + 1]
        first = _LEADING_HAND.sub("", rest.lower(), count=1)  # "and with your right hand hit it ..."
        first = _tokens(first)[:3]
        starts_verb = any(verb_class(t) for t in first[:2]) and not (first and first[0] in DETERMINERS)
        if not starts_verb and len(first) > 1 and first[1] in DETERMINERS and first[1] not in ("one", "two"):
            starts_verb = first[0].isalpha() and not _is_function(first[0]) and first[0] not in BODY  # "and bend the"
        if starts_verb or joiner in ("while", "whilst"):
            out.append(("while " if joiner in ("while", "whilst") else "") + rest)
        else:
            out[-1] = f"{out[-1]}{joiner if joiner == ',' else ' ' + joiner} {rest}"
    return out


def _split_run_on(text: str) -> list[str]:
    """Split where a verb and its object follow an object with no "and" or comma between (transcripts:
    "pick up the spray bottle spray the window")."""
    tokens = _tokens(text)
    flags = _content_flags(tokens)

    def names_a_hand(i: int) -> bool:  # "using your right hand", "with both hands"
        j = i + 1
        while j < len(tokens) and (tokens[j] in DETERMINERS or tokens[j] in SIDES):
            j += 1
        return j < len(tokens) and tokens[j] in BODY

    cuts = [
        i
        for i in range(1, len(tokens))
        if verb_class(tokens[i])
        and not flags[i]
        and flags[i - 1]
        and _opens_object(tokens, i + 1)
        and not names_a_hand(i)
    ]
    if not cuts:
        return [text]
    bounds = [0, *cuts, len(tokens)]
    return [" ".join(tokens[a:b]) for a, b in itertools.pairwise(bounds) if a < b]


def decompose(command: str) -> list[Clause]:
    """The clauses of ``command`` in order."""
    text = " ".join(command.replace("\n", " ").split())
    clauses: list[Clause] = []
    pieces = [p for p in SEQUENCERS.split(text) if p is not None]
    # re.split keeps no separators (no groups), so every piece after the first follows a sequencer
    previous_verb: str | None = None
    for index, piece in enumerate(pieces):
        piece = piece.strip(" ,")
        if not piece:
            continue
        parts = [run for part in _split_and(piece) for run in _split_run_on(part)]
        for k, part in enumerate(parts):
            simultaneous = part.startswith("while ")
            clause = parse_clause(
                part, sequential=(k == 0 and index > 0), simultaneous=simultaneous, inherited_verb=previous_verb
            )
            if clause.verb is not None:
                previous_verb = clause.verb
            clauses.append(clause)
    return clauses
