"""People who answer: each person replies from their world entry, in varied sentences, only when
the robot stands within about 1 m in front of their face, facing them.

Simulator side (ground truth). The robot hears only the replies, as text.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from sim.world import Person, World
from robot_api.geometry import wrap_angle

HEAR_DISTANCE = 1.0  # m from the face
HEAR_CONE = math.radians(50)  # robot within this angle of the face normal
FACING_CONE = math.radians(40)  # robot heading within this angle of the direction to the face

LENGTH_PHRASES = {
    "long": ("Long hair, of course.", "I like it when her hair flows down to her waist.",
             "The longer the better.", "Hair well past her shoulders, please."),
    "short": ("Short hair.", "I prefer a short haircut.", "Cropped, like a pixie cut.",
              "Nothing below the ears."),
}
HAIR_COLOUR_PHRASES = {
    "dark": ("Dark hair.", "Black or brown, I'd say.", "Raven hair, like the night.", "I like brunettes."),
    "bright": ("Bright hair.", "Blonde, definitely.", "Fair hair, like sunshine.", "Light hair, golden like wheat."),
}
COLOUR_PHRASES = {
    "red": ("Red.", "My favourite colour is red.", "Anything scarlet.", "Crimson, like a rose."),
    "green": ("Green.", "I love green.", "Emerald, like the forest.", "The colour of fresh grass."),
    "blue": ("Blue.", "It's blue.", "Azure, like the sky.", "The colour of the sea on a clear day."),
    "yellow": ("Yellow.", "I adore yellow.", "Golden, like sunflowers.", "Lemon, bright and sunny."),
    "black": ("Black.", "Black, always black.", "Ebony.", "The colour of a night without stars."),
    "white": ("White.", "Pure white.", "Snow white.", "Ivory, like fresh snow."),
}
YES_MARRY = ("Yes!", "Yes, I will marry him.", "Of course I will!", "I know it's sudden, but yes.",
             "I'd be delighted.")
NO_MARRY = ("No.", "No, I don't know him well enough.", "Never!", "I'm afraid not.", "Certainly not.")
YES_APPROVE = ("Yes, she is lovely.", "Oh, I like her very much.", "Absolutely, she's the one.",
               "I know already: yes!")
NO_APPROVE = ("No, not her.", "I don't like her.", "Nope, find me someone else.", "Not my type, no.")
GREETINGS = ("Hello, robot.", "Hi there.", "Good day to you.")
NOT_UNDERSTOOD = ("Sorry, I don't know what you mean.", "Pardon?", "I beg your pardon, could you repeat that?")
NO_RING = ("Without a ring? Come back when you have one.", "Where is the ring?", "You have no ring!")
WRONG_RING = "That ring is not the colour I love."
NO_PICTURE = ("Show me her picture first.", "Who? Let me see her face.", "I need to see her picture.")
UNKNOWN_NAME = ("Who is that?", "I don't know anyone by that name.")
#: Replies to a check of what was heard ("Did I hear you right: ...?") that restates the truth.
CHECK_YES = ("Yes, that's right.", "Exactly.", "Yes.", "That's right.")


def _tokens(text: str) -> list[str]:
    return re.findall(r"[a-z']+", text.lower())


@dataclass(frozen=True)
class Spoken:
    """What a person actually said, as the simulator recorded it (ground truth, ``SimTruth.said``).

    Attributes:
        stamp: simulated time (s) the reply was said (when the robot could first hear it).
        speaker: the person's name.
        text: the words said (a paraphrase fault's wording included; before any mishearing).
        heard: what the robot heard (the transcript's text: a mishear fault may garble it).
        meaning: what the reply answers, a tuple of ``(topic, value)`` pairs (``Dialogue.answer``),
            or None (greetings, requests, "pardon?", a paraphrase fault's hedge).
        about: for Gargamel's reply to "do you like <name>?": the woman asked about; else None.
        question: the robot's sentence the reply answers, and ``asked_at`` when it was said.
        shown_at: when a picture was last shown to the speaker (while the robot stood in front of
            them) within ``SHOWN_WINDOW`` s before the question, or None.
        ring: the colour of the ring on the robot's hook when the reply was said, or None.
    """

    stamp: float
    speaker: str
    text: str
    heard: str
    meaning: tuple | None
    about: str | None
    question: str
    asked_at: float
    shown_at: float | None
    ring: str | None


#: A picture shown within this many seconds before a question counts as shown for it (s).
SHOWN_WINDOW = 60.0


@dataclass(frozen=True)
class Heard:
    speaker: str
    text: str
    stamp: float


class Dialogue:
    """Decides who hears the robot and what they answer.

    Args:
        world: the world (people, their wall mounts, preferences and answers).
        rng: random generator for phrasings and reply delays.
        reply_delay: (min, max) seconds between the end of the robot's sentence and the reply.
    """

    def __init__(self, world: World, rng: np.random.Generator, reply_delay=(0.6, 1.6)):
        self.world = world
        self.rng = rng
        self.reply_delay = reply_delay
        self.mounts = {p.name: world.wall_mount(p.at) for p in world.people}
        self.women = {p.name for p in world.women}

    def listener(self, pose: tuple[float, float, float]) -> Person | None:
        """The person whose face the robot stands in front of (within 1 m, facing it), if any."""
        best, best_d = None, math.inf
        x, y, yaw = pose
        for p in self.world.people:
            m = self.mounts[p.name]
            dx, dy = x - m.x, y - m.y
            d = math.hypot(dx, dy)
            if d > HEAR_DISTANCE or d < 1e-6:
                continue
            if (dx * m.nx + dy * m.ny) / d < math.cos(HEAR_CONE):
                continue
            to_face = math.atan2(-dy, -dx)
            if abs(wrap_angle(to_face - yaw)) > FACING_CONE:
                continue
            if d < best_d:
                best, best_d = p, d
        return best

    def _pick(self, options) -> str:
        return options[int(self.rng.integers(len(options)))]

    def reply(self, person: Person, text: str, *, shown_recently: bool, ring_colour: str | None) -> str:
        """What ``person`` answers to the robot's sentence ``text``."""
        return self.answer(person, text, shown_recently=shown_recently, ring_colour=ring_colour)[0]

    def answer(self, person: Person, text: str, *, shown_recently: bool,
               ring_colour: str | None) -> tuple[str, tuple | None]:
        """What ``person`` answers, and what the answer means: a tuple of ``(topic, value)`` pairs
        (topics ``hair_length``, ``hair_colour``, ``favourite_colour``, ``marry``, ``approve``), or
        None for anything that is not an answer (greetings, requests, "pardon?")."""
        toks = set(_tokens(text))
        if person.role == "woman":
            if "marry" in toks:
                if ring_colour is None:
                    return self._pick(NO_RING), None
                if ring_colour != person.favourite_colour:
                    return WRONG_RING, None
                return self._pick(YES_MARRY if person.will_marry else NO_MARRY), (("marry", bool(person.will_marry)),)
            if toks & {"colour", "color"} and toks & {"favourite", "favorite"}:
                return (self._checked(toks, COLOUR_PHRASES, person.favourite_colour),
                        (("favourite_colour", person.favourite_colour),))
        else:
            name = self._asked_about(toks)
            if name is not None:
                if not shown_recently:
                    return self._pick(NO_PICTURE), None
                if person.approves is not None:
                    ok = name in person.approves
                else:
                    ok = self.world.person(name).hair == person.prefers
                return self._pick(YES_APPROVE if ok else NO_APPROVE), (("approve", bool(ok)),)
            if toks & {"hair", "woman", "women", "wife", "prefer", "like"}:
                length, colour = person.prefers
                ask_len = bool(toks & {"long", "short", "length"})
                ask_col = bool(toks & {"dark", "bright", "blonde", "blond"}) or ("colour" in toks or "color" in toks)
                if ask_len and not ask_col:
                    return self._checked(toks, LENGTH_PHRASES, length), (("hair_length", length),)
                if ask_col and not ask_len:
                    return self._checked(toks, HAIR_COLOUR_PHRASES, colour), (("hair_colour", colour),)
                return (f"{self._pick(LENGTH_PHRASES[length])} {self._pick(HAIR_COLOUR_PHRASES[colour])}",
                        (("hair_length", length), ("hair_colour", colour)))
        if toks & {"hello", "hi", "greetings", "hey"}:
            return self._pick(GREETINGS), None
        return self._pick(NOT_UNDERSTOOD), None

    def about(self, person: Person, text: str) -> str | None:
        """The woman Gargamel is asked about in ``text`` ("This is anna. Do you like her?"), or None
        when ``text`` is no such question or ``person`` is not Gargamel."""
        return None if person.role == "woman" else self._asked_about(set(_tokens(text)))

    def _asked_about(self, toks: set[str]) -> str | None:
        names = toks & self.women
        if names and toks & {"like", "approve", "want", "her", "she"}:
            return sorted(names)[0]
        return None

    def _checked(self, toks: set[str], phrases: dict[str, tuple[str, ...]], truth: str) -> str:
        """The answer ``truth`` in one of its ``phrases``; to a check of what was heard ("Did I hear
        you right: ...?", the tokens "hear" and "right") that restates a label, a yes ("Exactly.")
        or the answer again when the label is the truth, a no and the answer when it is not."""
        said = toks & set(phrases)
        if not ({"hear", "right"} <= toks and len(said) == 1):
            return self._pick(phrases[truth])
        if said == {truth}:
            return self._pick(CHECK_YES + phrases[truth])
        return f"No. {self._pick(phrases[truth])}"

    def delay(self) -> float:
        lo, hi = self.reply_delay
        return float(self.rng.uniform(lo, hi))


def speaking_time(text: str) -> float:
    """How long saying ``text`` takes (s): about 14 characters per second."""
    return 0.3 + len(text) / 14.0
