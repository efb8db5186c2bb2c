"""How people answer when they do not use the simulator's usual phrasings (the ``paraphrase``
fault in ``sim/faults/people.py``).

Written from how people talk, apart from the robot's parser and its word lists, so that the
parser is not tested on the words it was built from: other sentence shapes, synonyms, idioms
("why not" is a yes, "I'd rather not" a no), negated opposites ("not blonde"), hedges before an
answer, and a few pure hedges that answer nothing.

Simulator side (ground truth).
"""

from __future__ import annotations

HAIR_LENGTH = {
    "long": ("I've always liked women whose hair reaches down their back.",
             "Hair she can sit on, ideally.",
             "Definitely not short. The more hair the better.",
             "Long locks, please, flowing ones.",
             "Hmm, I am not sure... long, I suppose, down past the shoulders.",
             "Let it grow, I say: lots of it."),
    "short": ("A bob, or even shorter.",
              "I like it cut close, above the collar.",
              "A boyish crop suits a woman, I think.",
              "Nothing long, please. Short and neat.",
              "Hmm, I am not sure... shorter rather than longer.",
              "Barely touching her ears, that's how I like it."),
}

HAIR_COLOUR = {
    "dark": ("Hair as dark as coal.",
             "A brunette, for sure.",
             "Deep brown, almost black.",
             "Not blonde. Darker than that.",
             "Jet black hair is my weakness.",
             "Chestnut or darker, I'd say."),
    "bright": ("A blonde, of course.",
               "Golden hair, like honey.",
               "Light, almost white-blonde hair.",
               "Fair-haired girls, I'd say.",
               "Not dark, I like light hair.",
               "Platinum, the paler the better."),
}

FAVOURITE_COLOUR = {
    "red": ("Cherry red, no doubt.", "Red, like a fire engine.", "Oh, that's easy: red.",
            "Hmm, I am not sure... red, I think.", "Ruby red is what I'd pick."),
    "green": ("Jade, or any shade of green.", "Green as moss in spring.", "Honestly? Green.",
              "Olive green, I think.", "Mint green has always made me happy."),
    "blue": ("Navy blue.", "Cobalt blue, for sure.", "I'd say blue, like sapphires.",
             "Hmm, I am not sure... blue, probably.", "Blue. Like a cornflower."),
    "yellow": ("Canary yellow.", "Yellow, the colour of daffodils.", "Mustard yellow, believe it or not.",
               "Saffron yellow, warm and bright.", "I'd go for yellow, like butter."),
    "black": ("Jet black.", "Black like coal.", "Midnight black.", "Charcoal black, the darker the better.",
              "Hmm, I am not sure... black, I suppose."),
    "white": ("Pearl white.", "White, like milk.", "Chalk white.", "Off-white, like cream.",
              "Hmm, I am not sure... white, I guess."),
}

MARRY = {
    True: ("Why not!", "Yes, a thousand times yes.", "I'd love to.", "Sure, let's do it.",
           "Well... all right, I will.", "Hmm, I am not sure... oh, go on then, yes."),
    False: ("I'd rather not.", "Thanks, but no thanks.", "Not in a million years.",
            "I'm going to have to say no.", "Absolutely not.", "Hmm, I don't think so."),
}

APPROVE = {
    True: ("She'll do nicely.", "What a beauty! Yes.", "Why not, she looks fine.",
           "That's the one for me.", "I approve.", "Hmm, I am not sure... yes, all right, her."),
    False: ("I'd rather not.", "Hmm, she's not for me.", "No way.", "Not her, I'm afraid.",
            "Absolutely not.", "Thanks, but no."),
}

#: hedges that answer nothing: the robot has to ask again
UNSURE = ("Hmm, I am not sure.", "Let me think about it.", "I can't say right now.", "Hard to say.",
          "Ask me again later.")

TOPICS = {"hair_length": HAIR_LENGTH, "hair_colour": HAIR_COLOUR, "favourite_colour": FAVOURITE_COLOUR,
          "marry": MARRY, "approve": APPROVE}


def paraphrase(meaning, pick: float, hedge: float) -> str:
    """Say ``meaning`` (a tuple of ``(topic, value)`` pairs, e.g. ``(("marry", True),)``) in other
    words. ``pick`` and ``hedge`` are uniform draws in [0, 1): which phrasing, and whether to
    answer with a pure hedge instead (1 in 7)."""
    if hedge < 1.0 / 7.0:
        return UNSURE[int(pick * len(UNSURE)) % len(UNSURE)]
    parts = []
    for k, (topic, value) in enumerate(meaning):
        options = TOPICS[topic][value]
        parts.append(options[int((pick * (k + 1) * 7.3) % 1.0 * len(options)) if k else int(pick * len(options))])
    return " ".join(parts)
