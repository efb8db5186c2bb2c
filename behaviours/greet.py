"""Speech behaviours: say, show a picture, ask and understand the answer."""

from __future__ import annotations

from typing import Callable

import py_trees

from behaviours import keys

Access = py_trees.common.Access
Status = py_trees.common.Status


class Say(py_trees.behaviour.Behaviour):
    """Say a sentence (``text`` may be a callable of the blackboard client). SUCCESS at once."""

    def __init__(self, name: str, text, *, extra_keys: tuple[str, ...] = ()):
        super().__init__(name)
        self.text = text
        self.bb = self.attach_blackboard_client(name=name)
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)
        self.robot = None

    def setup(self, **kwargs) -> None:
        self.robot = kwargs["robot"]

    def update(self) -> Status:
        text = self.text(self.bb) if callable(self.text) else self.text
        self.robot.say(text)
        return Status.SUCCESS


class Show(py_trees.behaviour.Behaviour):
    """Show a picture on the robot's screen (``image`` a callable of the blackboard client);
    FAILURE when there is nothing to show."""

    def __init__(self, name: str, image: Callable, *, extra_keys: tuple[str, ...] = ()):
        super().__init__(name)
        self.image = image
        self.bb = self.attach_blackboard_client(name=name)
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)
        self.robot = None

    def setup(self, **kwargs) -> None:
        self.robot = kwargs["robot"]

    def update(self) -> Status:
        img = self.image(self.bb)
        if img is None:
            self.feedback_message = "no picture to show"
            return Status.FAILURE
        self.robot.show(img)
        return Status.SUCCESS


class Ask(py_trees.behaviour.Behaviour):
    """Ask a question and understand the answer.

    Says ``question``, listens up to ``listen_budget`` s (simulated) for a reply, parses it with
    ``parse`` (text -> value or None). A reply that is not understood makes it ask again, at most
    ``retries`` times; then FAILURE ("not understood"). No reply at all within the budget is
    FAILURE ("no answer"). On success ``on_answer(bb, value, text)`` records the answer.

    Blackboard:
        EVENTS [w], plus ``write_keys`` [w] and ``extra_keys`` [r] for the callbacks.
    """

    def __init__(self, name: str, question, parse: Callable[[str], object], on_answer: Callable,
                 *, retries: int = 2, listen_budget: float = 8.0, write_keys: tuple[str, ...] = (),
                 extra_keys: tuple[str, ...] = ()):
        super().__init__(name)
        self.question = question
        self.parse = parse
        self.on_answer = on_answer
        self.retries = retries
        self.listen_budget = listen_budget
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.EVENTS, access=Access.WRITE)
        for k in write_keys:
            self.bb.register_key(key=k, access=Access.WRITE)
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)
        self.robot = None
        self.heard: list[str] = []

    def setup(self, **kwargs) -> None:
        self.robot = kwargs["robot"]

    def initialise(self) -> None:
        self._asked = 0
        self.heard = []
        self._ask()

    def _ask(self) -> None:
        q = self.question(self.bb) if callable(self.question) else self.question
        if self._asked > 0:
            q = "Sorry, I did not understand. " + q
        while self.robot.listen() is not None:  # drop anything heard before the question
            pass
        self.robot.say(q)
        self._asked += 1
        self._t_ask = self.robot.now()

    def update(self) -> Status:
        u = self.robot.listen()
        if u is None:
            if self.robot.now() - self._t_ask > self.listen_budget:
                self.feedback_message = "no answer"
                return Status.FAILURE
            return Status.RUNNING
        self.heard.append(u.text)
        value = self.parse(u.text)
        if value is None:
            if self._asked > self.retries:
                self.feedback_message = f"not understood: {u.text!r}"
                return Status.FAILURE
            self._ask()
            return Status.RUNNING
        self.on_answer(self.bb, value, u.text)
        self.feedback_message = f"understood {value!r}"
        return Status.SUCCESS
