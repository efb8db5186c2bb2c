"""Answers are understood by tokens: every phrasing the simulated people use, and the traps."""

from __future__ import annotations

import pytest

from behaviours.language import parse_colour, parse_hair_colour, parse_hair_length, parse_yes_no, tokens
from sim import people


def test_know_is_not_no():
    assert "no" not in tokens("I know it's sudden, but yes.")
    assert parse_yes_no("I know it's sudden, but yes.") is True
    assert parse_yes_no("I know already: yes!") is True
    assert parse_yes_no("No, I don't know him well enough.") is False


@pytest.mark.parametrize("text", people.YES_MARRY + people.YES_APPROVE)
def test_every_yes(text):
    assert parse_yes_no(text) is True


@pytest.mark.parametrize("text", people.NO_MARRY + people.NO_APPROVE)
def test_every_no(text):
    assert parse_yes_no(text) is False


@pytest.mark.parametrize("text", people.NOT_UNDERSTOOD + people.NO_RING + people.NO_PICTURE + people.UNKNOWN_NAME
                         + (people.WRONG_RING, "Hmm.", ""))
def test_replies_that_are_not_answers(text):
    assert parse_yes_no(text) is None


@pytest.mark.parametrize("colour", sorted(people.COLOUR_PHRASES))
def test_every_colour_phrasing(colour):
    for text in people.COLOUR_PHRASES[colour]:
        assert parse_colour(text) == colour, text


def test_hair_phrasings_alone_and_combined():
    for length, phrases in people.LENGTH_PHRASES.items():
        for text in phrases:
            assert parse_hair_length(text) == length, text
    for colour, phrases in people.HAIR_COLOUR_PHRASES.items():
        for text in phrases:
            assert parse_hair_colour(text) == colour, text
    for a in people.LENGTH_PHRASES["long"]:
        for b in people.HAIR_COLOUR_PHRASES["bright"]:
            assert (parse_hair_length(f"{a} {b}"), parse_hair_colour(f"{a} {b}")) == ("long", "bright")


def test_unclear_answers_are_none():
    assert parse_colour("Red or blue, I can't decide.") is None
    assert parse_colour("I have no idea.") is None
    assert parse_hair_length("Whatever.") is None
