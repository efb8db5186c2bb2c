"""Speech behaviours: say, show a picture, ask and understand the answer."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Callable

import py_trees

from behaviours import keys
from behaviours.connect import Connected
from behaviours.language import parse_yes_no
from behaviours.recovery import record

Access = py_trees.common.Access
Status = py_trees.common.Status


class Say(Connected, py_trees.behaviour.Behaviour):
    """Say a sentence (``text`` may be a callable of the blackboard client). SUCCESS at once."""

    def __init__(self, name: str, text, *, extra_keys: tuple[str, ...] = ()):
        super().__init__(name)
        self.text = text
        self.bb = self.attach_blackboard_client(name=name)
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)

    def update(self) -> Status:
        text = self.text(self.bb) if callable(self.text) else self.text
        self.robot.say(text)
        return Status.SUCCESS


class Show(Connected, py_trees.behaviour.Behaviour):
    """Show a picture on the robot's screen (``image`` a callable of the blackboard client);
    FAILURE when there is nothing to show."""

    def __init__(self, name: str, image: Callable, *, extra_keys: tuple[str, ...] = ()):
        super().__init__(name)
        self.image = image
        self.bb = self.attach_blackboard_client(name=name)
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)

    def update(self) -> Status:
        img = self.image(self.bb)
        if img is None:
            self.feedback_message = "no picture to show"
            return Status.FAILURE
        self.robot.show(img)
        return Status.SUCCESS


#: Prefixes of a re-asked question when the caller gives no rephrasings, by what went wrong; the
#: k-th re-ask uses the k-th variant (cycling).
REASK_PREFIXES: dict[str, tuple[str, ...]] = {
    "unclear": ("Sorry, I did not catch that. ", "Sorry, I did not understand. ", "Let me ask once more. "),
    "silence": ("Sorry, I did not hear you. ", "Sorry, I did not catch that. ", "Let me ask once more. "),
    "disagree": ("Sorry, I am not sure I understood. ", "Let me ask once more. ", "One more time, please. "),
}


@dataclass(frozen=True)
class HeardAt:
    """Where the robot stood when a person replied (she heard it there): its estimated pose (map
    frame, from ``keys.POSE``, never the true one) and the simulated time. ``keys.HEARD_FROM``
    holds, per person, these records oldest first (at most ``HEARD_KEPT``)."""

    pose: tuple[float, float, float]
    stamp: float


HEARD_KEPT = 8  # records kept per person in keys.HEARD_FROM


def heard_from(bb, who: str) -> tuple[HeardAt, ...]:
    """The places (oldest first) from which ``who`` was heard (the client reads ``HEARD_FROM``)."""
    return tuple((bb.get(keys.HEARD_FROM) or {}).get(who, ()))


#: What ``Ask.votes`` holds for a value nobody is checking.
_NOTHING = object()


class Ask(Connected, py_trees.behaviour.Behaviour):
    """Ask a question and understand the answer; ask again, rephrased, when it is not understood;
    with ``check``, hear the answer twice before acting on it.

    Says ``question``, listens up to ``listen_budget`` s (simulated time) after it has said it (its
    own voice takes ``len(text) / speech_rate`` s) for a reply and parses it with ``parse`` (text
    -> value, or None when the reply does not say). An unclear reply (None) or silence (no reply
    within the budget) makes it ask again, at most ``retries`` times; each re-ask is recorded as a
    ``re_ask`` recovery whose trigger is ``"unclear: '<reply>'"`` or ``"silence"``. A re-ask uses
    the next of ``rephrasings`` (texts or callables of the blackboard client, cycling) or, without
    them, the question behind a "Sorry, I did not catch that."-style prefix. Once the re-asks are
    spent FAILURE, with a feedback message that names what was tried: ``"no answer after 3 asks
    (silence, unclear 'hmm', silence)"``. On success ``on_answer(bb, value, text)`` records the
    answer.

    A misheard reply can parse to the wrong value ("Certainly not." heard as "Certainly"), and a
    wrong answer acted on costs far more than a question: the story courts the wrong woman, or
    gives one up who would have said yes. With ``check`` (``(bb, value) -> text``, the question
    that checks an understood value: "Did I hear you right: you like dark hair?") every value
    needs two understood replies that agree. After the first one the check is asked (not a
    re-ask: it is part of the question); its reply is parsed with ``parse``, and for a value that
    is not itself a yes or no, a plain yes ("Exactly.") agrees with the value checked and a plain
    no withdraws it. Replies that disagree ("dark", then "bright") or a withdrawn value make it
    ask the question again (a ``re_ask``, trigger ``"disagree: 'dark' then 'bright'"`` or
    ``"denied: 'dark'"``); the first value heard twice wins. When the re-asks are spent with one
    value heard once and nothing ever against it (the other replies lost or unclear), that value
    is taken: a person who went quiet is not a person who said something else.

    Args:
        name: the behaviour's name.
        question: the text, or a callable of the blackboard client.
        parse: text -> value or None.
        on_answer: ``(bb, value, text)`` called once on an understood answer.
        retries: re-asks after the first ask (a check is not one).
        listen_budget: seconds (simulated) to wait for a reply after each ask has been said.
        speech_rate: characters per second of the robot's own voice (the wait for a reply starts
            once the question is said); None: the wait starts when the question starts.
        rephrasings: the question asked differently, for the re-asks.
        check: ``(bb, value) -> text``: the question that checks an understood value; None: the
            first understood reply is taken.
        who: ``bb -> name`` of the person asked (its keys among ``extra_keys``); with it, the
            robot's estimated pose at every reply (understood ones, and unclear ones too: she
            replied, so she heard) is remembered for that person in ``HEARD_FROM`` (a
            ``HeardAt``): where she can hear.

    Silence while re-asks remain normally makes it ask again from where it stands. A
    ``behaviours.converse.Converse`` around it sets ``on_silence`` (``() -> bool``, asked at each
    silence while re-asks remain): True hands the conversation over (FAILURE, ``not_heard`` True,
    the state kept) so that the robot can move to where she hears; ``resume()`` then makes the next
    start go on with the same conversation, asking again (a ``re_ask``, trigger ``"silence"``: the
    re-asks stay bounded by ``retries``).

    Blackboard:
        ``write_keys`` [w] and ``extra_keys`` [r] for the callbacks; with ``who``: POSE [r],
        HEARD_FROM [w].
    """

    def __init__(self, name: str, question, parse: Callable[[str], object], on_answer: Callable,
                 *, retries: int = 2, listen_budget: float = 8.0, rephrasings: Sequence = (),
                 speech_rate: float | None = 14.0, check: Callable | None = None,
                 write_keys: tuple[str, ...] = (), extra_keys: tuple[str, ...] = (),
                 who: Callable | None = None):
        super().__init__(name)
        if retries < 0:
            raise ValueError(f"retries: expected >= 0, got {retries}")
        if not listen_budget > 0:
            raise ValueError(f"listen_budget: expected > 0 s, got {listen_budget}")
        self.question = question
        self.parse = parse
        self.on_answer = on_answer
        self.retries = int(retries)
        self.listen_budget = float(listen_budget)
        self.rephrasings = tuple(rephrasings)
        self.check = check
        if speech_rate is not None and not speech_rate > 0:
            raise ValueError(f"speech_rate: expected > 0 characters/s or None, got {speech_rate}")
        self.speech_rate = speech_rate
        self.bb = self.attach_blackboard_client(name=name)
        for k in write_keys:
            self.bb.register_key(key=k, access=Access.WRITE)
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)
        self.who = who
        if who is not None:
            self.bb.register_key(key=keys.POSE, access=Access.READ)
            self.bb.register_key(key=keys.HEARD_FROM, access=Access.WRITE)
        self.on_silence: Callable[[], bool] | None = None
        self.not_heard = False  # the last run handed over after silence (on_silence)
        self._resume = False
        self.heard: list[str] = []
        self.tried: list[str] = []  # what each ask that went wrong got: "silence", "unclear '<reply>'", ...
        self.votes: dict = {}  # value -> understood replies that said it (with ``check``)
        self._checking = _NOTHING  # the value the last ask checked
        self._contested = False  # two replies disagreed, or a check was denied
        self._understood_text = ""
        self._asked = 0
        self._reasked = 0
        self._t_ask = 0.0
        self._deadline = 0.0

    def resume(self) -> None:
        """The next start goes on with this conversation (after a hand-over on silence): it asks
        again, rephrased, its votes and re-asks kept."""
        self._resume = True

    def initialise(self) -> None:
        if self._resume and self.not_heard:
            self._resume = False
            self.not_heard = False
            self._reasked += 1
            record(self.bb, self.robot.now(), "re_ask", "silence")
            self._ask(self._text("silence"))
            self.feedback_message = "asked again (silence)"
            return
        self._resume = False
        self.not_heard = False
        self._asked = 0
        self._reasked = 0
        self.heard = []
        self.tried = []
        self.votes = {}
        self._checking = _NOTHING
        self._contested = False
        self._understood_text = ""
        self._ask(self._text(None))

    def _text(self, why: str | None) -> str:
        """The question for the next ask (``why`` went wrong with the last one, None: the first)."""
        def render(q):
            return q(self.bb) if callable(q) else q
        if why is None:
            return render(self.question)
        k = self._reasked - 1  # 0 for the first re-ask
        if self.rephrasings:
            return render(self.rephrasings[k % len(self.rephrasings)])
        prefixes = REASK_PREFIXES[why]
        return prefixes[k % len(prefixes)] + render(self.question)

    def _ask(self, q: str) -> None:
        while self.robot.listen() is not None:  # drop anything heard before the question
            pass
        self.robot.say(q)
        self._asked += 1
        self._t_ask = self.robot.now()
        self._deadline = self._t_ask + self.listen_budget + (len(q) / self.speech_rate if self.speech_rate else 0.0)

    def _retry_or_fail(self, why: str, trigger: str) -> Status:
        """After an ask that went wrong: ask again (recorded), or FAILURE once the re-asks are spent."""
        self.tried.append(trigger.replace(": ", " ", 1))
        self._checking = _NOTHING
        if self._reasked >= self.retries:
            n = self._asked
            heard = [v for v, k in self.votes.items() if k > 0]
            if self.check is not None and len(heard) == 1 and not self._contested:
                # asked as often as it may: one clear answer, and nothing ever against it (only
                # silence or unclear replies since): act on it rather than give the target up
                self.on_answer(self.bb, heard[0], self._understood_text)
                self.feedback_message = (f"understood {heard[0]!r} (heard once, unchecked: {', '.join(self.tried)})")
                return Status.SUCCESS
            self.feedback_message = f"no answer after {n} ask{'s' if n != 1 else ''} ({', '.join(self.tried)})"
            return Status.FAILURE
        if why == "silence" and self.on_silence is not None and self.on_silence():
            self.not_heard = True  # not heard where it stands: the robot moves, then resume()
            self.feedback_message = f"not heard (silence after {self._asked} ask{'s' if self._asked != 1 else ''})"
            return Status.FAILURE
        self._reasked += 1
        record(self.bb, self.robot.now(), "re_ask", trigger)
        self._ask(self._text(why))
        self.feedback_message = f"asked again ({trigger})"
        return Status.RUNNING

    def _understood(self, text: str):
        """The value a reply gives (``_NOTHING``: none), and the trigger of a re-ask it calls for."""
        value = self.parse(text)
        checked = self._checking
        if value is None and checked is not _NOTHING and not isinstance(checked, bool):
            yes = parse_yes_no(text)  # a yes or a no to "Did I hear you right: <value>?"
            if yes:
                value = checked
            elif yes is False:
                self.votes[checked] -= 1
                self._contested = True
                return _NOTHING, f"denied: {checked!r}"
        if value is None:
            return _NOTHING, f"unclear: {_short(text)!r}"
        return value, None

    def update(self) -> Status:
        u = self.robot.listen()
        if u is None:
            if self.robot.now() > self._deadline:
                return self._retry_or_fail("silence", "silence")
            return Status.RUNNING
        self.heard.append(u.text)
        value, trigger = self._understood(u.text)
        self._remember_place()  # any reply, understood or not: she heard the robot from here
        if value is _NOTHING:
            return self._retry_or_fail("disagree" if trigger.startswith("denied") else "unclear", trigger)
        self.votes[value] = self.votes.get(value, 0) + 1
        if self.check is not None and self.votes[value] < 2:
            others = [v for v, n in self.votes.items() if n > 0 and v != value]
            self._understood_text = u.text
            if others:
                self._contested = True
                return self._retry_or_fail("disagree", f"disagree: {others[-1]!r} then {value!r}")
            self._checking = value
            self._ask(self.check(self.bb, value))
            self.feedback_message = f"checking {value!r}"
            return Status.RUNNING
        self.on_answer(self.bb, value, u.text)
        self.feedback_message = f"understood {value!r}"
        return Status.SUCCESS


    def _remember_place(self) -> None:
        """A reply: she hears the robot where it stands (``HEARD_FROM``, with ``who``)."""
        if self.who is None:
            return
        who, pose = self.who(self.bb), self.bb.get(keys.POSE)
        if who is None or pose is None:
            return
        heard = dict(self.bb.get(keys.HEARD_FROM) or {})
        at = HeardAt(tuple(float(v) for v in pose), float(self.robot.now()))
        heard[who] = (tuple(heard.get(who, ())) + (at,))[-HEARD_KEPT:]
        self.bb.set(keys.HEARD_FROM, heard)


def _short(text: str, n: int = 40) -> str:
    """The reply as it goes into a trigger or a message: stripped, cut to ``n`` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[:n - 3] + "..."
