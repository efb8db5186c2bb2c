"""Understanding what people answer: by tokens and small lexicons, never by substrings.

The original system matched keywords inside the recognized text, so "no" matched inside "know".
Here every answer is split into word tokens first; negations are tokens; synonyms map to the
label they mean ("scarlet" is red, "cropped" is short). Each parser returns a label, or None when
the answer does not say (the caller asks again).
"""

from __future__ import annotations

import re

from perception.types import COLOURS

_TOKEN = re.compile(r"[a-z]+(?:'[a-z]+)?")

NEGATIONS = frozenset({"no", "not", "never", "nope", "don't", "dont", "won't", "doesn't", "nah", "nothing"})
YES_WORDS = frozenset({"yes", "yeah", "yep", "sure", "delighted", "absolutely", "gladly", "certainly", "definitely",
                       "love", "like", "lovely", "course", "will", "ok", "okay"})
#: Tokens of replies that are not a yes or a no: not understood, a question back, a complaint
#: about the ring or the picture ("Sorry, I don't know what you mean." is not a refusal).
NOT_AN_ANSWER = frozenset({"mean", "pardon", "repeat", "who", "anyone", "picture", "show", "ring", "sorry"})
COLOUR_WORDS: dict[str, frozenset[str]] = {
    "red": frozenset({"red", "scarlet", "crimson", "ruby", "cherry", "rose"}),
    "green": frozenset({"green", "emerald", "grass", "forest", "lime", "olive", "leaf", "leaves"}),
    "blue": frozenset({"blue", "azure", "navy", "sky", "sea", "ocean", "cobalt", "sapphire"}),
    "yellow": frozenset({"yellow", "golden", "gold", "lemon", "sunflower", "sunflowers", "sunny", "canary"}),
    "black": frozenset({"black", "ebony", "jet", "night", "coal", "raven"}),
    "white": frozenset({"white", "snow", "ivory", "milk", "pearl", "chalk"}),
}
assert set(COLOUR_WORDS) == set(COLOURS)
LENGTH_WORDS = {
    "long": frozenset({"long", "longer", "longest", "waist", "flows", "flowing", "past", "shoulders"}),
    "short": frozenset({"short", "shorter", "cropped", "pixie", "ears", "bob", "buzz"}),
}
HAIR_COLOUR_WORDS = {
    "dark": frozenset({"dark", "darker", "black", "brown", "brunette", "brunettes", "raven", "night", "ebony"}),
    "bright": frozenset({"bright", "blonde", "blond", "fair", "light", "golden", "sunshine", "wheat", "platinum"}),
}


def tokens(text: str) -> list[str]:
    """Lower-case word tokens (apostrophes kept inside words: "don't")."""
    return _TOKEN.findall(text.lower().replace("\u2019", "'"))


def parse_yes_no(text: str) -> bool | None:
    """True for yes, False for no, None when unclear (both or neither).

    Negation tokens decide "no" ("Certainly not.", "I don't like her."); a plain "yes" token
    decides "yes" even beside "know" ("I know it's sudden, but yes."). Replies that ask back or
    complain ("Pardon?", "Where is the ring?") are no answer at all.
    """
    toks = set(tokens(text))
    if toks & NOT_AN_ANSWER:
        return None
    neg = bool(toks & NEGATIONS)
    yes = "yes" in toks or "yeah" in toks or "yep" in toks
    if yes and not neg:
        return True
    if neg and not yes:
        return False
    if not neg and not yes and toks & YES_WORDS:
        return True
    return None


def _single(text: str, lexicon: dict[str, frozenset[str]]) -> str | None:
    toks = set(tokens(text))
    hits = [label for label, words in lexicon.items() if toks & words]
    return hits[0] if len(hits) == 1 else None


def parse_colour(text: str) -> str | None:
    """One of COLOURS named or described in the answer, or None (none or several)."""
    return _single(text, COLOUR_WORDS)


def parse_hair_length(text: str) -> str | None:
    return _single(text, LENGTH_WORDS)


def parse_hair_colour(text: str) -> str | None:
    return _single(text, HAIR_COLOUR_WORDS)
