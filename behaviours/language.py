"""Understanding what people answer: by tokens, phrases and small lexicons, never by substrings.

The original system matched keywords inside the recognized text, so "no" matched inside "know".
Here every answer is split into word tokens first ("don't" becomes "do not", "I'd" becomes "I
would"), then into clauses at punctuation and at "but"; negations are tokens; idioms are token
sequences ("why not" is a yes, "no idea" is no answer); synonyms map to the label they mean
("scarlet" is red, "cropped" is short).

A wrong label is worse than asking again, so every parser returns a label only when the answer
says it plainly, and None otherwise (the caller asks again):

- a hedge ("not sure", "I don't know", "maybe", "hard to say", "let me think", "no idea",
  "either", "both") is no answer, never a no;
- a reply that asks back or does not understand ("Pardon?", "What do you mean?") is no answer;
- two different labels, or a yes and a no in the same breath, are no answer; after "but" the
  later part decides ("I know it's sudden, but yes", "not red but blue");
- a negated label is not that label ("anything but red" is None); for a choice of two ("long or
  short?") a single negated label means the other one ("not long" is short).

"I don't know" alone is a hedge; "I don't know him (well enough)" is a reason given for a refusal:
"know" with a negation before it and a person after it is a no, not a hedge.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

from robot_api.messages import COLOURS, HAIR_COLOURS, HAIR_LENGTHS

_TOKEN = re.compile(r"[a-z]+(?:'[a-z]+)?")
_CLAUSE_END = re.compile(r"[.,;:!?()\u2014\u2013]|\s-\s|\.\.\.")

Phrase = tuple[str, ...]


def tokens(text: str) -> list[str]:
    """Lower-case word tokens (apostrophes kept inside words: "don't")."""
    return _TOKEN.findall(text.lower().replace("\u2019", "'"))


# ------------------------------------------------------------------ normalising tokens

_NT_STEMS = {"can't": "can", "cant": "can", "won't": "will", "wont": "will", "shan't": "shall", "ain't": "is",
             "dont": "do", "doesnt": "does", "didnt": "did", "isnt": "is", "arent": "are", "wasnt": "was",
             "werent": "were", "couldnt": "could", "wouldnt": "would", "shouldnt": "should", "havent": "have",
             "hasnt": "has", "hadnt": "had", "mustnt": "must", "neednt": "need", "cannot": "can"}
_SUFFIXES = {"'d": "would", "'ll": "will", "'re": "are", "'ve": "have", "'m": "am"}


def _normalise(toks: Iterable[str]) -> list[str]:
    """Contractions spelled out, so that every negation is the token "not": "don't" -> "do not",
    "can't" -> "can not", "I'd" -> "I would", "she's" -> "she" (the "'s" dropped: is or has or
    the possessive, none of which decides an answer)."""
    out: list[str] = []
    for t in toks:
        if t in _NT_STEMS:
            out += [_NT_STEMS[t], "not"]
        elif t.endswith("n't"):
            out += [t[:-3], "not"]
        elif t.endswith("'s"):
            out.append(t[:-2])
        elif "'" in t and t[t.index("'"):] in _SUFFIXES:
            i = t.index("'")
            out += [t[:i], _SUFFIXES[t[i:]]]
        elif t in ("dunno", "donno"):
            out += ["do", "not", "know"]
        elif t == "gonna":
            out += ["going", "to"]
        else:
            out.append(t.replace("'", ""))
    return out


class _Clause:
    """The normalised tokens of one clause, whether it is a question, and whether it follows a
    contrast ("but", "however", "yet" at its start)."""

    __slots__ = ("toks", "question", "contrast")

    def __init__(self, toks: list[str], question: bool, contrast: bool):
        self.toks, self.question, self.contrast = toks, question, contrast


#: Words after which "but" means "except" ("anything but red"), not a contrast.
_EXCEPT_BEFORE_BUT = frozenset({"anything", "everything", "any", "all", "whatever", "anyone", "everyone",
                                "colour", "color", "colours", "colors", "one", "ones"})
_CONTRAST = frozenset({"but", "however"})
_CONCESSION = frozenset({"although", "though", "albeit"})


def _clauses(text: str) -> list[_Clause]:
    """Clauses of the answer: split at punctuation and at contrast words. A concession
    ("although I hardly know him") is left out: the main clause decides."""
    text = text.lower().replace("\u2019", "'")
    out: list[_Clause] = []
    pos = 0
    pieces: list[tuple[str, str]] = []
    for m in _CLAUSE_END.finditer(text):
        pieces.append((text[pos:m.start()], m.group()))
        pos = m.end()
    pieces.append((text[pos:], ""))
    for chunk, end in pieces:
        toks = _normalise(_TOKEN.findall(chunk))
        cur: list[str] = []
        contrast = False
        skip = False
        for i, t in enumerate(toks):
            if t in _CONTRAST and not (t == "but" and i > 0 and (toks[i - 1] in _EXCEPT_BEFORE_BUT
                                                                  or toks[i - 1] == "nothing")):
                if cur and not skip:
                    out.append(_Clause(cur, False, contrast))
                cur, contrast, skip = [], True, False
                continue
            if t in _CONCESSION or (t == "even" and i + 1 < len(toks) and toks[i + 1] in _CONCESSION):
                if cur and not skip:
                    out.append(_Clause(cur, False, contrast))
                cur, skip = [], True
                continue
            cur.append(t)
        if cur and not skip:
            out.append(_Clause(cur, end == "?", contrast))
    return out


def _find(toks: Sequence[str], phrase: Phrase, start: int = 0) -> int:
    """Index of the first occurrence of ``phrase`` (a token sequence, "*" matching any one
    token) in ``toks`` at or after ``start``, or -1."""
    n = len(phrase)
    for i in range(start, len(toks) - n + 1):
        if all(p == "*" or p == toks[i + k] for k, p in enumerate(phrase)):
            return i
    return -1


def _consume(toks: list[str], phrases: Iterable[Phrase]) -> int:
    """Remove every occurrence of the phrases from ``toks`` (in place, longest phrases first);
    return how many were found. A removed phrase leaves a "|" token, so that the words before
    and after it do not form a new phrase."""
    found = 0
    for ph in sorted(phrases, key=len, reverse=True):
        i = _find(toks, ph)
        while i >= 0:
            toks[i:i + len(ph)] = ["|"]
            found += 1
            i = _find(toks, ph, i + 1)
    return found


def _has(toks: Sequence[str], phrases: Iterable[Phrase]) -> bool:
    return any(_find(toks, ph) >= 0 for ph in phrases)


def _phrases(*items: str) -> frozenset[Phrase]:
    return frozenset(tuple(s.split()) for s in items)


# ------------------------------------------------------------------ the lexicons

NEGATIONS = frozenset({"no", "not", "never", "nope", "nah", "nothing", "none", "neither", "nor", "nobody",
                       "hardly", "barely"})
#: Strong yes tokens: a negation beside them makes the answer unclear, not a no.
YES_STRONG = frozenset({"yes", "yeah", "yep", "yup", "yea", "aye", "yay", "affirmative"})
#: Words that mean yes unless negated ("I like her" / "I don't like her", "Certainly not").
YES_WORDS = frozenset({"sure", "surely", "delighted", "absolutely", "gladly", "certainly", "definitely", "love",
                       "like", "lovely", "course", "will", "ok", "okay", "alright", "indeed", "happily", "willingly",
                       "accept", "agree", "adore", "fancy", "beautiful", "gorgeous", "pretty", "wonderful", "perfect",
                       "honoured", "honored", "thrilled", "happy", "glad", "pleased", "great", "marvellous",
                       "marvelous", "charming", "stunning", "fantastic", "splendid", "excellent", "naturally",
                       "obviously", "totally", "exactly", "right", "fine", "cute", "sweet", "lovelier", "darling",
                       "heavenly", "dreamy", "keen", "fond", "marry"})
#: Idioms that mean yes, negations inside them included ("why not", "I can't wait").
YES_IDIOMS = _phrases(
    "why not", "why would i not", "who would not", "no doubt", "without a doubt", "without doubt", "no problem",
    "not a problem", "can not wait", "could not be happier", "never been happier", "could not agree more",
    "nothing would make me happier", "nothing would please me more", "nothing would make me more happy",
    "would not miss", "not mind", "not bad", "not too bad", "not half bad", "not say no", "never say no",
    "not refuse", "how could i refuse", "how could i say no", "not turn * down", "not turn down",
    "no reason not to", "do not see why not", "not hesitate")
#: Idioms that mean yes unless negated ("Of course" / "Of course not", "I will" / "I will not").
SOFT_YES_IDIOMS = _phrases(
    "you bet", "by all means", "with pleasure", "of course", "think so", "guess so", "suppose so", "believe so",
    "hope so", "afraid so", "i do", "i will", "all right", "sounds good", "sounds great", "sounds wonderful",
    "sounds lovely", "the one")
#: Strong no tokens and refusal idioms (a soft yes word beside them is still a no: "absolutely no way").
NO_STRONG = frozenset({"no", "nope", "nah", "never", "negative", "refuse", "decline", "hate", "dislike", "detest",
                       "loathe", "ugly", "awful", "horrible", "terrible", "disgusting", "hideous", "yuck", "ew",
                       "eww", "gross", "nay"})
NO_IDIOMS = _phrases(
    "no way", "rather not", "afraid not", "not really", "not at all", "not a chance", "no chance", "not interested",
    "not my type", "no thanks", "no thank you", "will pass", "i pass", "not for me", "someone else",
    "somebody else", "out of the question", "over my dead body", "in your dreams", "forget it", "rather die",
    "not in a million years", "already married", "already engaged", "married already", "have a boyfriend",
    "have a husband", "have a partner", "have a fiance", "seeing someone", "in love with someone",
    "hardly know", "barely know", "not even know", "do not think so", "think not", "guess not", "suppose not",
    "not on your life", "not likely", "too old", "too young", "too ugly", "too grumpy", "too mean", "too soon",
    "too sudden", "too fast", "too early", "too smelly", "too strange", "too weird", "too short", "too tall",
    "too fat", "too bald", "too scary", "not possible", "impossible", "no no")
#: Hedges: no answer at all, never a no.
HEDGES = _phrases(
    "not sure", "not * sure", "not certain", "not * certain", "unsure", "uncertain", "maybe", "perhaps",
    "possibly", "probably", "hard to say", "difficult to say", "hard to tell", "difficult to tell", "let me think", "let me see", "no idea", "no clue",
    "not a clue", "not have a clue", "either", "both", "neither", "can not decide", "not decide", "not decided",
    "undecided", "can not say", "can not tell", "who knows", "depends", "only if", "think about it",
    "need to think", "have to think", "need time", "need some time", "give me time", "give me a moment",
    "give me a minute", "give me a second", "not yet", "not now", "later", "we will see", "might", "may be",
    "whatever", "i wonder", "good question", "tough question", "so so", "on the fence", "fifty fifty", "torn",
    "sort of", "kind of", "kinda", "sorta", "not care", "no preference", "either way", "whichever",
    "do not know yet", "mixed feelings", "ask me later", "ask me again", "could go either")
#: A reply that asks back, did not understand, or complains about something missing (the ring, the
#: picture, a name it does not know): not an answer ("Sorry, I don't know what you mean").
NOT_AN_ANSWER = frozenset({"mean", "pardon", "repeat", "who", "anyone", "picture", "photo", "photograph", "show",
                           "ring", "huh", "excuse", "rephrase", "louder"})
NOT_UNDERSTOOD = _phrases(
    "not catch", "not quite catch", "not hear", "not quite hear", "not understand", "not quite understand",
    "not understood", "not follow", "not following", "not get", "not quite get", "not get that", "come again",
    "say again", "say that again", "speak up", "what was that", "what did you say", "not know what",
    "not know who", "not know which")
#: Words a question back starts with ("Really?", "Me?", "Will I?").
_QUESTION_START = frozenset({"what", "who", "why", "where", "when", "which", "how", "really", "seriously", "are",
                             "is", "do", "does", "did", "can", "could", "would", "will", "should", "me", "him",
                             "her", "huh", "eh", "sorry", "pardon", "excuse", "marry", "am", "you", "shall"})
#: A person after "know" ("I don't know him well enough"): a reason for a refusal, not a hedge.
_KNOW_OBJECTS = frozenset({"him", "her", "them", "you", "gargamel", "he", "she", "this", "that", "the", "a", "any",
                           "anything", "enough", "well"})


def _hedged(toks: list[str]) -> bool:
    """A hedge in these (normalised) tokens? "I don't know" is one unless a person follows
    ("I don't know him"); "either" after a negation means "also not" ("I don't like her
    either"), not a hedge."""
    t = [x for x in toks if x != "|"]
    for ph in HEDGES:
        i = _find(t, ph)
        if i < 0:
            continue
        if ph == ("either",) and "not" in t[:i]:
            continue
        if ph == ("or",) and i == 0:
            continue  # "Or..."
        return True
    for i, x in enumerate(t):
        if x in ("know", "knows") and any(n in NEGATIONS for n in t[max(0, i - 3):i]):
            nxt = t[i + 1] if i + 1 < len(t) else None
            if nxt not in _KNOW_OBJECTS or nxt in ("anything", "any"):
                return True
    return False


def _question_back(cl: _Clause) -> bool:
    return cl.question and bool(cl.toks) and cl.toks[0] in _QUESTION_START


# ------------------------------------------------------------------ yes / no

def parse_yes_no(text: str) -> bool | None:
    """True for yes, False for no, None when unclear.

    Clause by clause: yes idioms ("why not", "I can't wait") and refusal idioms ("I'd rather
    not", "no way", "not my type") are read first, then the strong words ("yes", "no", "never"),
    then negations ("I don't like her", "Certainly not") and soft yes words ("Of course", "I'd
    love to"). A hedge anywhere, a question back, a reply that did not understand or that
    complains about something missing ("Where is the ring?") is no answer. A yes and a no
    together are unclear, unless a "but" separates them: then the later part decides ("I know
    it's sudden, but yes"). "I don't know" is a hedge; "No, I don't know him well enough" and "I
    hardly know him" are refusals.
    """
    raw = set(tokens(text))
    clauses = _clauses(text)
    all_toks = [t for c in clauses for t in c.toks]
    if raw & NOT_AN_ANSWER or _has(all_toks, NOT_UNDERSTOOD):
        return None
    votes: list[tuple[int, bool]] = []  # (+1 yes or -1 no, after a contrast) of each deciding clause
    for cl in clauses:
        toks = list(cl.toks)
        strong_yes = _consume(toks, YES_IDIOMS) > 0
        strong_no = _consume(toks, NO_IDIOMS) > 0
        soft = _consume(toks, SOFT_YES_IDIOMS) > 0
        if _hedged(toks):  # after the idioms: "I hardly know him" is a refusal, not a hedge
            return None
        if _question_back(cl) and not (strong_yes or strong_no):
            continue  # "Really?", "Will I?": a question back decides nothing
        words = set(toks)
        strong_yes = strong_yes or bool(words & YES_STRONG)
        strong_no = strong_no or bool(words & NO_STRONG)
        neg = bool(words & NEGATIONS)
        soft = soft or bool(words & YES_WORDS)
        if strong_yes and (strong_no or neg):
            return None  # "yes and no"
        if strong_yes or strong_no or neg or soft:
            # a soft yes beside a negation is a no: "Certainly not", "I don't like her"
            votes.append((1 if strong_yes or (soft and not (strong_no or neg)) else -1, cl.contrast))
    if not votes:
        return None
    last_contrast = max((i for i, (_, c) in enumerate(votes) if c), default=0)
    vals = {v for v, _ in votes[last_contrast:]}  # after the last "but", the later part decides
    if len(vals) != 1:
        return None
    return vals.pop() > 0


# ------------------------------------------------------------------ labels (colour, hair)

COLOUR_WORDS: dict[str, frozenset[str]] = {
    "red": frozenset({"red", "reds", "reddish", "redder", "scarlet", "crimson", "ruby", "rubies", "cherry", "cherries",
                      "rose", "roses", "vermilion", "vermillion", "carmine", "cardinal", "burgundy", "maroon", "wine",
                      "claret", "blood", "tomato", "tomatoes", "strawberry", "strawberries", "brick", "poppy",
                      "poppies", "cerise", "garnet", "fiery", "ladybird", "ladybug"}),
    "green": frozenset({"green", "greens", "greenish", "emerald", "emeralds", "grass", "grassy", "forest", "forests",
                        "lime", "limes", "olive", "olives", "leaf", "leaves", "leafy", "jade", "mint", "minty", "moss",
                        "mossy", "sage", "pine", "pines", "fern", "ferns", "clover", "shamrock", "pea", "peas",
                        "spinach", "meadow", "meadows", "frog", "frogs", "avocado", "pistachio", "jungle"}),
    "blue": frozenset({"blue", "blues", "bluish", "bluey", "azure", "navy", "sky", "skies", "sea", "seas", "ocean",
                       "oceans", "cobalt", "sapphire", "sapphires", "indigo", "cerulean", "ultramarine", "denim",
                       "cornflower", "cornflowers", "bluebell", "bluebells", "blueberry", "blueberries", "periwinkle",
                       "lapis"}),
    "yellow": frozenset({"yellow", "yellows", "yellowish", "golden", "gold", "lemon", "lemons", "sunflower",
                         "sunflowers", "sunny", "sun", "sunshine", "canary", "banana", "bananas", "butter", "buttery",
                         "buttercup", "buttercups", "daffodil", "daffodils", "mustard", "saffron", "dandelion",
                         "dandelions", "corn", "yolk"}),
    "black": frozenset({"black", "blacks", "blackish", "ebony", "jet", "night", "nights", "coal", "raven", "ravens",
                        "onyx", "charcoal", "midnight", "ink", "inky", "pitch", "soot", "sooty", "obsidian", "licorice",
                        "liquorice", "tar", "crow", "crows", "panther"}),
    "white": frozenset({"white", "whites", "whitish", "snow", "snowy", "snowflake", "snowflakes", "ivory", "milk",
                        "milky", "pearl", "pearls", "pearly", "chalk", "chalky", "alabaster", "porcelain", "cream",
                        "creamy", "lily", "lilies", "swan", "swans", "cotton", "cloud", "clouds"}),
}
assert set(COLOUR_WORDS) == set(COLOURS)
LENGTH_WORDS: dict[str, frozenset[str]] = {
    "long": frozenset({"long", "longer", "longest", "lengthy", "waist", "flows", "flowing", "flow", "past",
                       "shoulders", "mane", "rapunzel", "hips", "knees", "floor"}),
    "short": frozenset({"short", "shorter", "shortest", "cropped", "crop", "pixie", "ears", "ear", "bob", "bobbed",
                        "buzz", "buzzed", "buzzcut", "shaved", "shaven", "crew", "chin", "boyish", "trimmed"}),
}
#: Hair-length phrases read before single words ("above the shoulders" is short although
#: "shoulders" alone says long).
LENGTH_PHRASES: dict[str, frozenset[Phrase]] = {
    "short": _phrases("above the shoulders", "above the shoulder", "above her shoulders", "above shoulders",
                      "above the ears", "above the chin", "cut short", "no longer than", "not longer than",
                      "nothing longer than", "nothing longer", "nothing past", "nothing over", "nothing below",
                      "nothing beyond", "nothing under", "not past", "not over", "not below", "not beyond",
                      "never past", "never over", "never below", "no further than", "no lower than",
                      "no more than", "not much longer than", "up to the ears", "up to the chin"),
    "long": _phrases("past the shoulders", "below the shoulders", "beyond the shoulders", "over the shoulders",
                     "down her back", "down the back", "down to the waist", "to the waist", "very long",
                     "no shorter than", "not shorter than", "nothing shorter than", "nothing shorter",
                     "nothing above", "at least to the shoulders", "at least shoulder"),
}
assert set(LENGTH_WORDS) == set(HAIR_LENGTHS)
HAIR_COLOUR_WORDS: dict[str, frozenset[str]] = {
    "dark": frozenset({"dark", "darker", "darkest", "black", "brown", "brunette", "brunettes", "raven", "night",
                       "ebony", "jet", "chestnut", "chocolate", "coffee", "espresso", "mahogany", "coal", "charcoal",
                       "sable", "midnight", "dusky"}),
    "bright": frozenset({"bright", "brighter", "brightest", "blonde", "blond", "blondes", "blonds", "blondish", "fair",
                         "fairer", "light", "lighter", "golden", "gold", "sunshine", "sunny", "wheat", "platinum",
                         "flaxen", "honey", "straw", "sandy", "silver", "silvery", "pale", "yellow", "white"}),
}
assert set(HAIR_COLOUR_WORDS) == set(HAIR_COLOURS)

#: Tokens that negate the labels of their clause ("not red", "I don't like red", "red is not my
#: colour"); "nothing" and "never" only outside the praise idioms below.
_LABEL_NEGATIONS = frozenset({"not", "no", "never", "nothing", "none", "neither", "nor", "hate", "dislike", "detest",
                              "loathe", "nobody"})
#: Praise idioms with a negation inside ("nothing beats blue", "you can't go wrong with green").
_PRAISE_IDIOMS = _phrases(
    "nothing beats", "nothing like", "nothing compares", "nothing tops", "nothing but", "none other than",
    "nothing better than", "can not go wrong", "never go wrong", "can not beat", "can not resist",
    "can not get enough", "never tire", "never get tired", "could not live without", "can not live without",
    "not mind", "no doubt", "without a doubt", "without doubt", "without any doubt", "without question",
    "without hesitation", "without fail", "no question", "can not stop", "never stop")
#: Exclusion: labels after these are excluded ("anything but red", "blue rather than red").
_EXCLUDE = _phrases("anything but", "everything but", "any but", "all but", "whatever but", "any colour but",
                    "any color but", "except", "excepting", "apart from", "other than", "rather than",
                    "instead of", "more than", "besides", "but not", "just not", "as long as it is not", "without")


#: A label reply with these asks back ("What do you mean, red?").
_ASKS_BACK = frozenset({"mean", "pardon", "repeat", "rephrase", "huh"})
_LIMIT_WORDS = frozenset({"past", "over", "below", "beyond", "under", "than", "above", "to"})
_DETERMINERS = frozenset({"the", "her", "a", "an", "their", "my", "his", "your", "its"})


def _labels(text: str, words: dict[str, frozenset[str]], *, phrases: dict[str, frozenset[Phrase]] | None = None,
            base: Sequence[str] = (), complement: bool = False) -> str | None:
    """The one label of ``words`` (label -> synonyms) the answer names, or None.

    Args:
        text: the answer.
        words: label -> the single words that name or describe it.
        phrases: label -> token sequences read before single words.
        base: plain names that outrank descriptive synonyms beside them ("sea green" is green).
        complement: the labels are a choice of two: a single negated label means the other one.
    """
    clauses = _clauses(text)
    all_toks = [t for c in clauses for t in c.toks]
    if _has(all_toks, NOT_UNDERSTOOD) or set(all_toks) & _ASKS_BACK or _hedged(list(all_toks)):
        return None
    # per clause: (label, plain name?, negated?) for every mention, and whether a contrast led it in
    per_clause: list[tuple[bool, list[tuple[str, bool, bool]]]] = []
    for cl in clauses:
        if _question_back(cl):
            continue
        toks = list(cl.toks)
        _consume(toks, _PRAISE_IDIOMS)
        excl_at = min((i for i in (_find(toks, ph) for ph in _EXCLUDE) if i >= 0), default=len(toks))
        found: list[tuple[int, tuple[str, bool, bool]]] = []
        at_phrase: list[tuple[int, str]] = []
        # phrases first, longest first: a negation inside one is its own ("nothing past the ears")
        for ph, label in sorted(((ph, lab) for lab, phs in (phrases or {}).items() for ph in phs),
                                key=lambda p: -len(p[0])):
            i = _find(toks, ph)
            while i >= 0:
                j = i + len(ph)
                if ph[-1] in _LIMIT_WORDS:  # the limit it names belongs to the phrase: "... the ears"
                    k = j
                    while k < len(toks) and k < j + 2 and toks[k] in _DETERMINERS:
                        k += 1
                    if k < len(toks) and any(toks[k] in syn for syn in words.values()):
                        j = k + 1
                toks[i:j] = ["|"] * (j - i)
                at_phrase.append((i, label))
                i = _find(toks, ph, j)
        neg_clause = any(t in _LABEL_NEGATIONS for t in toks)
        found += [(i, (label, True, neg_clause or i >= excl_at)) for i, label in at_phrase]
        for i, t in enumerate(toks):
            for label, syn in words.items():
                if t in syn:
                    found.append((i, (label, t in base or t == label, neg_clause or i >= excl_at)))
        if found:
            per_clause.append((cl.contrast, [m for _, m in sorted(found)]))
    # after the last "but" that names something positively, the later part decides ("not red but
    # blue", "I like red, but blue is my favourite"); what was excluded before stays excluded
    last = max((k for k, (c, ms) in enumerate(per_clause) if c and any(not m[2] for m in ms)), default=0)
    mentions = [m for _, ms in per_clause[last:] for m in ms] + [m for _, ms in per_clause[:last] for m in ms if m[2]]
    pos = [m for m in mentions if not m[2]]
    neg = {m[0] for m in mentions if m[2]}
    if any(m[1] for m in pos):  # plain names outrank the descriptive words beside them
        pos = [m for m in pos if m[1]]
    labels = {m[0] for m in pos}
    if labels & neg:
        return None  # "red, not red"
    if len(labels) == 1:
        return labels.pop()
    if not labels and complement and len(neg) == 1 and len(words) == 2:
        (other,) = set(words) - neg
        return other
    return None


def parse_colour(text: str) -> str | None:
    """One of COLOURS named or described in the answer, or None (none, several, only excluded
    ones, or a hedge). "Sea green" is green (the plain name outranks the description beside it);
    "not red but blue" is blue; "anything but red" is None."""
    return _labels(text, COLOUR_WORDS, base=COLOURS)


def parse_hair_length(text: str) -> str | None:
    """"long" or "short" (or None). "Not long" is short; "above the shoulders" is short."""
    return _labels(text, LENGTH_WORDS, phrases=LENGTH_PHRASES, base=HAIR_LENGTHS, complement=True)


def parse_hair_colour(text: str) -> str | None:
    """"dark" or "bright" (or None). "Not blonde" is dark; "light brown" names both: None."""
    return _labels(text, HAIR_COLOUR_WORDS, complement=True)
