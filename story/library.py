"""The node library's base classes: story nodes whose blackboard keys are declared ports.

A story node reads and writes the story's keys (``behaviours.keys``) through ports
(``py_trees.ports``): each key it reads is an input port, each key it writes an output port,
named after the key (``/story/woman`` -> ``woman``, ``/explore/index`` -> ``explore_index``),
typed, described (from ``KEY_INFO``), and bound by default to that key (as BT.CPP's
``InputPort("woman", "{woman}")``); a file can bind a port to another key
(``<ChooseWoman woman="{candidate}"/>``). What the node's functions get as ``bb`` is a view of its
ports under the keys' names (``bb.get(keys.WOMAN)``): a key it did not declare is an error, so a
declaration is what the node reads.

- ``StoryCondition``: SUCCESS when ``test(bb)`` holds, else FAILURE (``READS``).
- ``StoryAction``: ``act(bb, robot)`` changes the story; SUCCESS, or FAILURE when it returns
  False (``READS``, ``WRITES``).
- ``story_action(tag, act, ...)``: a ``StoryAction`` type from a function (a job's step).
- ``Expanded``: a node type whose subtree is still built in Python (``build(name)``), a leaf
  in the file, replaced by what it builds once the file is parsed.
- ``StoryAttempts``: a job's action (its steps still built in Python, ``parts()``) under
  ``behaviours.nodes.Attempts``; ``JOB`` is the key of its attempt records, whatever the node is
  called in the file.
"""

from __future__ import annotations

from typing import Any

import py_trees
from py_trees.ports import PortInformation, PortsMixin

from behaviours import keys
from behaviours.connect import Connected
from behaviours.nodes import Attempts

Status = py_trees.common.Status

#: key -> (type, description) of each blackboard key a port may be bound to
KEY_INFO: dict[str, tuple[Any, str]] = {
    keys.POSE: (object, "(x, y, yaw) estimate in the map frame, or None"),
    keys.LOCALIZED: (bool, "the particle filter converged"),
    keys.FACES: (list, "confirmed faces (TrackedObject)"),
    keys.RINGS: (list, "confirmed rings (TrackedObject)"),
    keys.CYLINDERS: (list, "confirmed wells (TrackedObject)"),
    keys.COINS: (list, "coins seen on the floor (TrackedObject)"),
    keys.SIGHTINGS: (list, "unconfirmed tracks"),
    keys.CHECKED: (set, "track ids already looked at closely"),
    keys.LOOK_TARGET: (object, "the sighting being looked at closely, or None"),
    keys.RELOOK_TARGET: (object, "the attempt record of the set-aside target looked at again, or None"),
    keys.EXPLORED: (bool, "every exploration point visited"),
    keys.EXPLORE_INDEX: (int, "next exploration point"),
    keys.EXPLORE_PASS: (int, "1: the first tour, 2: the second"),
    keys.EXPLORE_TOUR: (object, "the exploration tour, or None (to be computed)"),
    keys.GARGAMEL: (object, "Gargamel's name (gallery role), or None"),
    keys.PREFS: (object, "(hair length, hair colour) Gargamel likes, or None"),
    keys.WOMAN: (object, "name of the woman courted, or None"),
    keys.REJECTED: (dict, "name -> why she is out of the story"),
    keys.FAVOURITE: (dict, "name -> favourite colour"),
    keys.APPROVED: (object, "name Gargamel approved, or None"),
    keys.COIN: (object, "colour of the well the coin went into, or None"),
    keys.COINED: (list, "colours of the wells a coin lies in"),
    keys.TOSS: (object, "the last toss, or None"),
    keys.TOSSED: (list, "colours of the wells a coin went over"),
    keys.RING: (object, "colour of the ring on the hook, or None"),
    keys.RING_HOME: (object, "where the ring on the hook hung, or None"),
    keys.DROPPED: (list, "(x, y) of rings taken off the wall or put down"),
    keys.OUTCOME: (object, "None, or (success|failure, reason)"),
    keys.ATTEMPTS: (dict, "job|target -> attempt record"),
    keys.RECOVERIES: (tuple, "(time, kind, trigger) of each recovery"),
    keys.DEADLINE: (object, "simulated time the budget runs out, or None"),
    keys.ANSWER: (object, "her answer to the proposal, or None"),
}


def port_name(key: str) -> str:
    """A key's port: its last part (``/story/woman`` -> ``woman``); ``/explore/...`` keeps the
    ``explore_`` (``explore_index``)."""
    area, last = key.strip("/").split("/", 1)
    return f"explore_{last}" if area == "explore" else last


def _port(key: str) -> PortInformation:
    t, what = KEY_INFO[key]
    return PortInformation(t, required=False, description=what)


class _View:
    """The node's ports under the keys' names: what its functions see as ``bb``."""

    def __init__(self, node):
        self._node = node

    def get(self, key: str):
        port = self._node.PORT_OF.get(key)
        if port is None:
            raise KeyError(f"{self._node.behaviour_class_name} {self._node.name!r} reads {key}, "
                           "which it does not declare (READS/WRITES)")
        return self._node.blackboard_client.get(port)

    def set(self, key: str, value) -> None:
        if key not in self._node.WRITES:
            raise KeyError(f"{self._node.behaviour_class_name} {self._node.name!r} writes {key}, "
                           "which it does not declare (WRITES)")
        self._node.blackboard_client.set(self._node.PORT_OF[key], value)


class StoryNode(PortsMixin, register=False):
    """Ports from ``READS`` and ``WRITES`` (story keys); unbound ports bound to their keys."""

    KIND = "Action"
    STEP = False  # a step inside a job's action (it may assume what the job's condition holds)
    DESCRIPTION = ""
    READS: tuple[str, ...] = ()
    WRITES: tuple[str, ...] = ()
    #: input ports that are parameters, not story keys (unbound: their default)
    PARAMS: dict[str, PortInformation] = {}

    def __init_subclass__(cls, **kwargs):
        if "READS" in cls.__dict__ or "WRITES" in cls.__dict__:
            reads = tuple(k for k in cls.READS if k not in cls.WRITES)
            cls.INPUT_PORTS = {**cls.PARAMS, **{port_name(k): _port(k) for k in reads}}
            cls.OUTPUT_PORTS = {port_name(k): _port(k) for k in cls.WRITES}
            cls.PORT_OF = {k: port_name(k) for k in (*reads, *cls.WRITES)}
        super().__init_subclass__(**kwargs)

    def setup_ports(self, port_remappings: dict | None = None, subtree_namespace: str = "/", logger=None) -> None:
        bound = dict(port_remappings or {})
        for key, port in self.PORT_OF.items():
            bound.setdefault(port, key)
        super().setup_ports(port_remappings=bound, subtree_namespace=subtree_namespace, logger=logger)
        self.bb = _View(self)

    @classmethod
    def create(cls, *args, **kwargs):
        """An instance built in Python (not from a file): its ports bound to their keys."""
        node = cls(*args, **kwargs)
        node.setup_ports()
        return node


class StoryCondition(StoryNode, py_trees.behaviour.Behaviour, register=False):
    KIND = "Condition"

    def __init__(self, name: str | None = None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name or type(self).__name__, behaviour_class_name=behaviour_class_name)

    @staticmethod
    def test(bb) -> bool:
        raise NotImplementedError

    def update(self) -> Status:
        return Status.SUCCESS if self.test(self.bb) else Status.FAILURE


class StoryAction(StoryNode, Connected, py_trees.behaviour.Behaviour, register=False):
    def __init__(self, name: str | None = None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name or type(self).__name__, behaviour_class_name=behaviour_class_name)

    def act(self, bb, robot):
        raise NotImplementedError

    def update(self) -> Status:
        return Status.FAILURE if self.act(self.bb, self.robot) is False else Status.SUCCESS


class Expanded(PortsMixin, py_trees.behaviour.Behaviour, register=False):
    """A node type whose subtree is built in Python (``build(name)``): a leaf in the file, it
    stands in the parsed tree until ``story.treefile.load`` puts what it builds in its place (so
    the tree has the skill's own nodes: a ``Localize``, an ``Attempts`` and its steps)."""

    KIND = "Action"
    DESCRIPTION = ""
    DEFAULT_NAME = ""
    INPUT_PORTS: dict = {}
    OUTPUT_PORTS: dict = {}

    def __init__(self, name: str | None = None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name or self.DEFAULT_NAME or type(self).__name__, behaviour_class_name=behaviour_class_name)

    def setup_ports(self, port_remappings: dict | None = None, subtree_namespace: str = "/", logger=None) -> None:
        """Nothing: it has no ports and leaves the tree (no blackboard client left behind)."""

    def build(self, name: str) -> py_trees.behaviour.Behaviour:
        raise NotImplementedError

    def expand(self) -> py_trees.behaviour.Behaviour:
        return self.build(self.name)

    def update(self) -> Status:
        raise RuntimeError(f"{type(self).__name__} {self.name!r} stands for a subtree: expand() it (story.treefile.load)")


def story_action(tag: str, act, description: str, *, reads: tuple[str, ...], writes: tuple[str, ...]) -> type:
    """A ``StoryAction`` node type ``tag`` whose ``act(bb, robot)`` is ``act``: a step of a job
    (its subtree still built in Python: ``Tag.create(name)``), registered like any other."""
    return type(tag, (StoryAction,), {"DESCRIPTION": description, "READS": tuple(reads), "WRITES": tuple(writes),
                                      "STEP": True, "act": staticmethod(act), "__module__": act.__module__,
                                      "__doc__": act.__doc__})


class StoryAttempts(Expanded, register=False):
    """A job's action under ``behaviours.nodes.Attempts``: ``parts()`` gives its child and the
    Attempts' arguments (target, give_up, writes, subject, ...); ``JOB`` keys its attempt
    records, whatever the node is called in the file."""

    JOB: str

    def __init_subclass__(cls, **kwargs):
        if "JOB" in cls.__dict__:
            cls.DEFAULT_NAME = cls.JOB
        super().__init_subclass__(**kwargs)

    @staticmethod
    def parts() -> dict:
        raise NotImplementedError

    def build(self, name: str) -> py_trees.behaviour.Behaviour:
        return Attempts(name, job=self.JOB, **self.parts())
