"""The robot's speech, a part of ``SimRobot``: it says things, shows pictures, and hears the
replies of the person it stands in front of (``sim.people.Dialogue``), when they are due.

``SpeechMixin`` holds the speech state (set up by ``_init_speech``), the protocol methods
``say``, ``show`` and ``listen`` and ``_deliver_speech`` (after each physics step). It reads
what ``SimRobot`` sets up: ``_ctx``, ``_faults``, ``_true_pose`` and the arm's held ring. The
transcript, the pictures shown (and to whom) and what each person actually said are ground truth
(``SimTruth.transcript``, ``SimTruth.shown``, ``SimTruth.showings``, ``SimTruth.said``), for the
mission report's judging; recording them changes nothing the robot sees.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from robot_api.messages import Utterance

from sim.people import SHOWN_WINDOW, Dialogue, Spoken, speaking_time


class SpeechMixin:
    """Speech of ``SimRobot`` (see the module docstring)."""

    def _init_speech(self, world) -> None:
        ctx = self._ctx
        self._dialogue = Dialogue(world, ctx.streams.speech, ctx.config.speech_reply_delay)
        self._speaking_until = 0.0
        self._pending: list[tuple[float, str, str, dict]] = []  # (due, speaker, heard, what was said)
        self._heard: deque[Utterance] = deque()
        self._transcript: list[tuple[float, str, str]] = []
        self._shown: list[tuple[float, np.ndarray]] = []
        self._shown_to: list[tuple[float, str | None]] = []  # (time, the person in front of the robot, or None)
        self._said: list[Spoken] = []

    # =============================================================== protocol
    def say(self, text: str) -> None:
        text = str(text)
        now = self.now()
        self._transcript.append((now, "robot", text))
        start = max(now, self._speaking_until)
        self._speaking_until = start + speaking_time(text)
        person = self._dialogue.listener(self._true_pose())
        if person is None:
            return
        shown = any(now - t <= SHOWN_WINDOW for t, _ in self._shown)
        reply, meaning = self._dialogue.answer(person, text, shown_recently=shown, ring_colour=self.arm._held_colour())
        due = self._speaking_until + self._dialogue.delay()
        said, said_meaning = reply, meaning
        if self._faults is not None:
            reply, said, said_meaning = self._faults.reply_said(now, person.name, reply, meaning)
            if reply is None:
                return
        shown_at = max((t for t, who in self._shown_to if who == person.name and now - t <= SHOWN_WINDOW), default=None)
        record = {"text": said, "meaning": said_meaning, "about": self._dialogue.about(person, text), "question": text,
                  "asked_at": now, "shown_at": shown_at}
        self._pending.append((due, person.name, reply, record))
        self._pending.sort(key=lambda p: p[0])

    def show(self, image: np.ndarray) -> None:
        self._shown.append((self.now(), np.array(image, copy=True)))
        to = self._dialogue.listener(self._true_pose())
        self._shown_to.append((self.now(), to.name if to is not None else None))
        self._transcript.append((self.now(), "robot", "[shows a picture]"))

    def listen(self) -> Utterance | None:
        self._deliver_speech()
        return self._heard.popleft() if self._heard else None

    # =============================================================== internals
    def _deliver_speech(self) -> None:
        """Move the replies that are due to what the robot hears."""
        now = self.now()
        while self._pending and self._pending[0][0] <= now + 1e-9:
            t, who, text, record = self._pending.pop(0)
            self._heard.append(Utterance(t, text))
            self._transcript.append((t, who, text))
            self._said.append(Spoken(stamp=t, speaker=who, heard=text, ring=self.arm._held_colour(), **record))
