"""Normalise how people say and type commands before they are read.

Transcripts and quick typing differ from written English in ways that break a parser
but not the meaning: fillers ("um", "you know", "so like"), texting forms ("u", "ur",
"gimme"), contractions, repeated words, no punctuation, and words the transcriber heard
wrong. :func:`normalise_command` removes or expands the first kinds and repairs a
misheard verb where a verb must stand ("poor the tea" -> "pour the tea"): a word that
is no known verb but sounds like one (same phonetic key, see :func:`sound_key`) in the
place of a verb, before an object.

:func:`normalise_words` is the light form the voice command grammar shares (lower
case, no punctuation, no fillers, texting forms expanded).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable

FILLERS = frozenset(["um", "umm", "uh", "uhh", "uhm", "er", "erm", "hmm", "hm", "mm", "mhm", "ah", "eh", "oh"])
FILLER_PHRASES = (("you", "know"), ("i", "mean"), ("kind", "of"), ("sort", "of"), ("or", "something"))
# words that open an utterance without being part of the request
DISCOURSE = frozenset(
    ["okay", "ok", "so", "well", "alright", "right", "yeah", "yes", "yep", "hey", "hi", "actually", "basically"]
)
ADDRESS = frozenset(["robot", "buddy", "mate", "there"])  # "hey robot", "ok buddy"
NOUN_BEFORE = frozenset(["a", "the", "what", "that", "this", "some", "any", "which", "one", "every"])  # "that kind of"
TEXTING = {
    "u": "you",
    "ya": "you",
    "ur": "your",
    "r": "are",
    "pls": "please",
    "plz": "please",
    "thx": "thanks",
    "gonna": "going to",
    "wanna": "want to",
    "gotta": "got to",
    "lemme": "let me",
    "gimme": "give me",
    "cuz": "because",
    "coz": "because",
    "n": "and",
    "&": "and",
    "w/": "with",
}
CONTRACTIONS = {
    "it's": "it is",
    "its'": "it is",
    "that's": "that is",
    "there's": "there is",
    "theres": "there is",
    "what's": "what is",
    "here's": "here is",
    "let's": "let us",
    "i'm": "i am",
    "im": "i am",
    "i'd": "i would",
    "you'd": "you would",
    "i'll": "i will",
    "you'll": "you will",
    "we'll": "we will",
    "don't": "do not",
    "dont": "do not",
    "doesn't": "does not",
    "can't": "can not",
    "cant": "can not",
    "won't": "will not",
    "isn't": "is not",
    "didn't": "did not",
    "you're": "you are",
    "we're": "we are",
    "they're": "they are",
}
# a verb must follow these (or the start of an utterance or clause)
VERB_SLOT_BEFORE = frozenset(
    ["and", "then", "to", "please", "you", "also", "now", "just", "first", "next", "finally", ",", ".", ";", "!", "?"]
)
# what may follow a verb: its object starts here
OBJECT_START = frozenset(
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
        "it",
        "them",
        "me",
        "up",
        "down",
        "out",
        "off",
        "in",
        "on",
        "over",
        "away",
        "back",
        "two",
        "both",
        "one",
    ]
)
_TOKEN = re.compile(r"[a-z0-9]+(?:['’][a-z]+)?|[.,;!?]|&|w/")


def sound_key(word: str) -> str:
    """A coarse phonetic key: silent letters dropped, like-sounding letters merged, vowels after the
    first sound removed ("poor", "pour" and "pore" -> "pr"; "wring" and "ring" -> "rnk")."""
    w = word.lower()
    for silent, sound in (("^kn", "n"), ("^wr", "r"), ("^gn", "n"), ("^wh", "w"), ("^ps", "s"), ("mb$", "m")):
        w = re.sub(silent, sound, w)
    for pattern, sound in (
        ("ph", "f"),
        ("ck", "k"),
        ("q", "k"),
        ("x", "ks"),
        ("c(?=[eiy])", "s"),
        ("c", "k"),
        ("z", "s"),
        ("dg", "j"),
        ("gh", ""),
        ("ng", "nk"),
        ("th", "0"),
        ("sh", "x"),
        ("ch", "x"),
        ("w(?![aeiou])", ""),
        ("y(?![aeiou])", ""),
    ):
        w = re.sub(pattern, sound, w)
    if not w:
        return ""
    head, rest = w[0], re.sub(r"[aeiouy]", "", w[1:])
    key = head + rest
    key = re.sub(r"(.)\1+", r"\1", key)
    return "" if key in "aeiouy" else (key[1:] if key[0] in "aeiouy" and len(key) > 1 else key)


def _edit_distance(a: str, b: str) -> int:
    previous = list(range(len(b) + 1))
    for i, ca in enumerate(a, start=1):
        current = [i]
        for j, cb in enumerate(b, start=1):
            current.append(min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (ca != cb)))
        previous = current
    return previous[-1]


class VerbRepair:
    """Finds the known verb a misheard word stands for."""

    def __init__(self, verbs: Iterable[str]) -> None:
        self.verbs = frozenset(verbs)
        self._by_key: dict[str, list[str]] = {}
        for verb in sorted(self.verbs):
            self._by_key.setdefault(sound_key(verb), []).append(verb)

    def repair(self, word: str) -> str | None:
        """The known verb that sounds like ``word`` (closest spelling first), or ``None``."""
        if word in self.verbs or len(word) < 3:
            return None
        candidates = self._by_key.get(sound_key(word), [])
        close = [v for v in candidates if _edit_distance(word, v) <= max(1, len(word) // 3)]
        return min(close, key=lambda v: (_edit_distance(word, v), v)) if close else None


def _tokens(text: str) -> list[str]:
    return _TOKEN.findall(text.lower().replace("’", "'"))


def _expand(tokens: list[str]) -> list[str]:
    out: list[str] = []
    for tok in tokens:
        out.extend((CONTRACTIONS.get(tok) or TEXTING.get(tok) or tok).split())
    return out


def _drop_fillers(tokens: list[str], is_verb: Callable[[str], bool]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        pair = tuple(tokens[i : i + 2])
        if tok in FILLERS:
            i += 1
            continue
        if pair in FILLER_PHRASES and not (pair[1] == "of" and out and out[-1] in NOUN_BEFORE):
            i += 2
            continue
        nxt = tokens[i + 1] if i + 1 < len(tokens) else ""
        liked = out and out[-1] in ("would", "you", "i", "we", "they", "looks", "look")
        if tok == "like" and not liked and (nxt in OBJECT_START or is_verb(nxt) or not nxt):
            i += 1  # "so like grab the cup", not "things like cups"
            continue
        if tok == "like" and out and out[-1] == "you" and (is_verb(nxt) or nxt in FILLERS):  # "could you like press"
            i += 1
            continue
        at_start = not out or out[-1] in (",", ".", ";", "!", "?")
        if at_start and tok in DISCOURSE and nxt not in ("", ",", "."):
            i += 1
            if nxt in ADDRESS:
                i += 1
            continue
        if at_start and tok in DISCOURSE and nxt == ",":
            i += 2
            continue
        if out and tok == out[-1] and tok.isalpha() and tok not in ("that", "had"):  # "the the cup"
            i += 1
            continue
        out.append(tok)
        i += 1
    while out and out[-1] in DISCOURSE | {"please", "thanks", "okay", ","}:
        out.pop()
    return out


def normalise_words(text: str) -> str:
    """Lower case, no punctuation, fillers out, texting forms and contractions expanded."""
    tokens = _drop_fillers(_expand(_tokens(text)), lambda _: False)
    return " ".join(t for t in tokens if t not in (",", ".", ";", "!", "?"))


def normalise_command(text: str, verbs: Iterable[str] | None = None) -> str:
    """The command as the parser should read it: lower case, sentence punctuation kept, fillers out,
    texting forms and contractions expanded, misheard verbs repaired (``verbs``: the known verbs;
    default those of :mod:`typetele.retrieval.decompose`)."""
    if verbs is None:
        from typetele.retrieval.decompose import VERB_CLASSES, verb_class

        repair = _shared_repair(frozenset(VERB_CLASSES))
        is_verb: Callable[[str], bool] = lambda w: verb_class(w) is not None  # noqa: E731
    else:
        repair = VerbRepair(verbs)
        is_verb = repair.verbs.__contains__
    tokens = _drop_fillers(_expand(_tokens(text)), is_verb)
    for i, tok in enumerate(tokens):
        before = tokens[i - 1] if i > 0 else "."
        after = tokens[i + 1] if i + 1 < len(tokens) else ""
        if tok.isalpha() and not is_verb(tok) and before in VERB_SLOT_BEFORE and after in OBJECT_START:
            fixed = repair.repair(tok)
            if fixed is not None:
                tokens[i] = fixed
    text = " ".join(tokens)
    return re.sub(r"\s+([.,;!?])", r"\1", text).strip(" ,")


_REPAIRS: dict[frozenset[str], VerbRepair] = {}


def _shared_repair(verbs: frozenset[str]) -> VerbRepair:
    if verbs not in _REPAIRS:
        _REPAIRS[verbs] = VerbRepair(verbs)
    return _REPAIRS[verbs]
