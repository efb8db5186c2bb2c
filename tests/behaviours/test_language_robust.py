"""Answers understood robustly: hedges are no answer (never a no), idioms, negation scope, contrast,
synonyms, and tokens rather than substrings. The sentences are written here from general English,
independently of the simulated people's phrase tables."""

from __future__ import annotations

import pytest

from behaviours.language import parse_colour, parse_hair_colour, parse_hair_length, parse_yes_no, tokens

YES = ["Yes!", "Yeah, sure.", "Yep.", "Of course!", "Absolutely.", "Definitely!", "Gladly!", "With pleasure.",
       "I would love to.", "I'd love to.", "Why not?", "Sure, why not.", "Why not, he seems nice enough.",
       "I can't wait!", "Nothing would make me happier.", "I wouldn't say no.", "I do!", "I will.", "I accept.",
       "By all means.", "You bet!", "I'd be honoured.", "I think so.", "I guess so.", "I don't mind.",
       "She is lovely.", "She's beautiful.", "She's the one!", "Not bad at all.", "I know it's sudden, but yes.",
       "Yes, although I hardly know him.", "Although I hardly know him, yes.", "Will I? Of course!",
       "No doubt about it.", "Yes, please!", "Heck yes!", "Oh yes, I like her very much.", "Okay.", "Alright then.",
       "I'd marry him in a heartbeat.", "Yes, I know.", "Yes, no doubt."]
NO = ["No.", "Nope.", "Nah.", "Never!", "No way!", "Not really.", "I'd rather not.", "I would rather not.",
      "I'm afraid not.", "Certainly not.", "Of course not!", "Absolutely not.", "Definitely not.", "I will not.",
      "I won't.", "I don't like her.", "Not my type.", "Not my type, no.", "No, not her.", "Find me someone else.",
      "No, I don't know him well enough.", "I don't know him well enough.", "I don't know him.",
      "I hardly know him.", "I barely know the man.", "I don't think so.", "Not in a million years.",
      "Over my dead body!", "I'm already married.", "He's too old for me.", "She's ugly.", "I'd love to, but I can't.",
      "I like him, but no.", "No, but thank you for asking.", "Marry him? Never!", "Sorry, I can't.",
      "No, I don't like her either.", "No thanks.", "Knowing him, no.", "Absolutely no way."]
HEDGES = ["I don't know.", "I do not know.", "Dunno.", "I don't know, maybe.", "I'm not sure.", "I'm not so sure.",
          "Not entirely sure.", "Maybe.", "Perhaps.", "Maybe not.", "Probably.", "Hard to say.", "Difficult to say.",
          "Let me think.", "Let me think about it.", "No idea.", "I have no idea.", "No clue.", "Either.", "Both.",
          "Neither.", "I can't decide.", "Who knows?", "It depends.", "Ask me later.", "Not yet.", "Not now.",
          "I need some time to think.", "We'll see.", "I might.", "Hmm, I'm not sure, maybe yes.",
          "I don't know yet.", "I don't know what to say."]
NOT_ANSWERS = ["Pardon?", "Sorry?", "What?", "Really?", "Why would I?", "Where is the ring?", "Hmm.", "", "Um.",
               "Sorry, I didn't catch that.", "I didn't quite get that.", "Could you say that again?", "Come again?",
               "Sorry, I don't follow.", "What do you mean?", "Show me her picture first.", "Yes and no.",
               "Yes. No. I mean...", "Hello, robot.", "Nice weather today."]


@pytest.mark.parametrize("text", YES)
def test_yes(text):
    assert parse_yes_no(text) is True


@pytest.mark.parametrize("text", NO)
def test_no(text):
    assert parse_yes_no(text) is False


@pytest.mark.parametrize("text", HEDGES)
def test_a_hedge_is_no_answer_never_a_no(text):
    assert parse_yes_no(text) is None


@pytest.mark.parametrize("text", NOT_ANSWERS)
def test_questions_back_and_noise_are_no_answer(text):
    assert parse_yes_no(text) is None


def test_tokens_not_substrings():
    # "know", "snow", "nothing", "annoying", "notice" contain "no"/"not" but are not negations
    assert "no" not in tokens("I know, snow is annoying.")
    assert parse_yes_no("I know!") is None
    assert parse_yes_no("Yes, I noticed.") is True
    assert parse_colour("Snow.") == "white"  # "snow" is not "no"
    assert parse_colour("Notably red.") == "red"


def test_i_dont_know_is_a_hedge_but_not_knowing_him_is_a_reason():
    assert parse_yes_no("I don't know.") is None
    assert parse_yes_no("I don't know him.") is False
    assert parse_yes_no("Honestly, I don't really know him.") is False
    assert parse_yes_no("I don't know if I should.") is None
    assert parse_yes_no("No, I don't know him well enough.") is False


COLOURS = {
    "Red.": "red", "My favourite colour is blue.": "blue", "Scarlet.": "red", "Crimson, like a rose.": "red",
    "Sea green.": "green", "Midnight blue.": "blue", "Navy blue, like the ocean.": "blue",
    "The colour of the sky.": "blue", "Like fresh grass.": "green", "Emerald.": "green", "Jade.": "green",
    "Jet black.": "black", "Ebony.": "black", "Charcoal.": "black", "Snow white, of course.": "white",
    "Ivory.": "white", "Pearl.": "white", "Lemon yellow.": "yellow", "Golden, like the sun.": "yellow",
    "Canary yellow.": "yellow", "Daffodils!": "yellow", "Sapphire.": "blue", "Cobalt.": "blue",
    "Nothing beats yellow.": "yellow", "Nothing but black for me.": "black",
    "You can't go wrong with white.": "white", "Green, without a doubt.": "green",
    "Not red but blue.": "blue", "Not red, blue.": "blue", "Blue, not red.": "blue",
    "Red is not my colour, blue is.": "blue", "I don't like red. I like green.": "green",
    "Not yellow, not black: white.": "white", "I like red, but blue is my favourite.": "blue",
    "Black, I hate white.": "black", "Blue rather than red.": "blue", "I'd say a deep crimson red.": "red",
    "Green! Definitely green.": "green", "White wine.": "white",
}
NO_COLOUR = ["Anything but red.", "Any colour but yellow.", "Definitely not red.", "I hate black.",
             "Red or blue, I can't decide.", "Both red and blue.", "Either red or blue.", "Neither red nor blue.",
             "Maybe red.", "I'm not sure, maybe white.", "I don't know, green?", "I have no idea.", "Whatever.",
             "Hmm, let me think.", "Pardon?", "The night sky.", "What do you mean, red?", "Red, not red.",
             "Probably green.", "Hard to say, blue perhaps.", "Purple.", ""]


@pytest.mark.parametrize("text", sorted(COLOURS))
def test_colour_synonyms_and_negation_scope(text):
    assert parse_colour(text) == COLOURS[text]


@pytest.mark.parametrize("text", NO_COLOUR)
def test_unclear_or_excluded_colours_are_none(text):
    assert parse_colour(text) is None


LENGTHS = {
    "Long.": "long", "Short hair.": "short", "Long flowing hair.": "long", "Down to her waist.": "long",
    "Past the shoulders.": "long", "Hair down her back.": "long", "A pixie cut.": "short", "Cropped.": "short",
    "Short, like a bob.": "short", "Above the shoulders.": "short", "Not past the shoulders.": "short",
    "Nothing over the ears.": "short", "No longer than a bob.": "short", "Not long.": "short",
    "Not short.": "long", "I don't like it above the shoulders.": "long", "Not short, long.": "long",
    "I like them with long hair.": "long",
}


@pytest.mark.parametrize("text", sorted(LENGTHS))
def test_hair_length(text):
    assert parse_hair_length(text) == LENGTHS[text]


HAIR = {
    "Dark.": "dark", "Bright.": "bright", "Blonde.": "bright", "Blond!": "bright", "Brunettes.": "dark",
    "Black hair.": "dark", "Chestnut.": "dark", "Fair hair.": "bright", "Golden locks.": "bright",
    "Platinum blonde.": "bright", "Dark, like chocolate.": "dark", "Not blonde.": "dark", "Not dark.": "bright",
    "Flaxen.": "bright",
}


@pytest.mark.parametrize("text", sorted(HAIR))
def test_hair_colour(text):
    assert parse_hair_colour(text) == HAIR[text]


@pytest.mark.parametrize("text", ["Long or short, I don't care.", "Either.", "Both are fine.", "Whatever.",
                                  "Not too long, not too short.", "Shoulder length.", "I'm not sure.", "Medium."])
def test_hair_length_unclear(text):
    assert parse_hair_length(text) is None


@pytest.mark.parametrize("text", ["Light brown.", "I don't mind.", "Dark or bright, who cares.", "Maybe blonde.",
                                  "Red hair.", "Not dark, not bright."])
def test_hair_colour_unclear(text):
    assert parse_hair_colour(text) is None
