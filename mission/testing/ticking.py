"""Ticking a behaviour, or a tree, on a simulated clock, and what the ticks did.

``tick_until(node, until, max_ticks, dt)`` ticks until the node has the status ``until`` (or the
predicate ``until(node)`` holds), stepping the fake robot (``FakeRobot.step(dt)``), or a
``SimClock`` where there is no robot, ``dt`` simulated seconds after each tick that did not stop.
It returns a ``Ticks``: the node's status at every tick, the statuses of the nodes it was asked to
``watch``, and (with ``writes=``) the blackboard writes of each tick by writer. It never looks at
the wall clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable

import py_trees

from behaviours import keys
from mission.substitute import path_of

Status = py_trees.common.Status
LETTER = {Status.SUCCESS: "S", Status.FAILURE: "F", Status.RUNNING: "R", Status.INVALID: "-"}


class SimClock:
    """A clock for behaviours ticked without a robot: ``now()``, advanced by ``step(dt)``."""

    def __init__(self, t: float = 0.0):
        self.t = t

    def now(self) -> float:
        return self.t

    def step(self, dt: float = 0.1, n: int = 1) -> None:
        for _ in range(n):
            self.t = round(self.t + dt, 9)


class TickTimeout(AssertionError):
    """``tick_until`` ran out of ticks before its condition held."""


def letters(statuses: Iterable[Status]) -> str:
    """Statuses as one letter each: S(uccess), F(ailure), R(unning), - (invalid)."""
    return "".join(LETTER[s] for s in statuses)


@dataclass
class Ticks:
    """What ``tick_until`` saw: the node's status after each tick (``statuses``), the simulated
    time of each tick (``times``), the statuses of the watched nodes by name (``watched``)."""

    statuses: list[Status] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    watched: dict[str, list[Status]] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.statuses)

    @property
    def ticks(self) -> int:
        return len(self.statuses)

    @property
    def status(self) -> Status | None:
        """The status at the last tick."""
        return self.statuses[-1] if self.statuses else None

    @property
    def letters(self) -> str:
        return letters(self.statuses)

    def of(self, name: str) -> list[Status]:
        """The watched node ``name``'s status after each tick."""
        if name not in self.watched:
            raise KeyError(f"{name!r} was not watched (tick_until(..., watch=[{name!r}]))")
        return self.watched[name]


def _root(node):
    return node.root if isinstance(node, py_trees.trees.BehaviourTree) else node


def find(node, name: str) -> py_trees.behaviour.Behaviour:
    """The node called ``name`` in the tree under ``node``, or whose path ends with ``name``
    ("Ring/Pick the ring"); exactly one, else an AssertionError naming the paths found."""
    found = [n for n in _root(node).iterate() if n.name == name or path_of(n).endswith("/" + name)]
    if len(found) != 1:
        paths = "; ".join(path_of(n) for n in found[:4])
        raise AssertionError(f"{len(found)} nodes called {name!r} in the tree (expected one){': ' + paths if paths else ''}"
                             f"{' (name it by the end of its path, e.g. Parent/Name)' if found else ''}")
    return found[0]


def tick_until(node, until: Status | Callable | None = None, max_ticks: int = 1000, dt: float = 0.1, *,
               robot=None, clock=None, pose_to_blackboard: bool = False, watch: Iterable[str] = (),
               writes=None, before_tick: Callable[[int], None] | None = None,
               after_tick: Callable[[int], None] | None = None, check: bool = True) -> Ticks:
    """Tick ``node`` (a behaviour, or a ``py_trees.trees.BehaviourTree``) until ``until`` holds:
    a ``Status`` the node is to have, or a predicate ``until(node) -> bool``; None: until the
    node is no longer RUNNING. At most ``max_ticks`` ticks; ``check``: then ``TickTimeout``
    (else the ``Ticks`` as they are). After each tick that did not stop, the simulated clock steps
    ``dt``: ``robot.step(dt)`` (a ``FakeRobot``), else ``clock.step(dt)``.

    ``pose_to_blackboard``: before each tick the robot's pose goes on the blackboard
    (``keys.POSE``), as Sense would put it there (for a behaviour ticked without Sense).
    ``watch``: names (or path ends, see ``find``) of nodes in the tree whose status is recorded at each tick (``Ticks.of``).
    ``writes``: a ``BlackboardWrites`` that marks each tick (its writes are grouped by tick).
    ``before_tick(i)`` / ``after_tick(i)``: called around tick ``i`` (0-based).
    """
    root = _root(node)
    tick = node.tick if isinstance(node, py_trees.trees.BehaviourTree) else node.tick_once
    stepper = robot if robot is not None else clock
    if until is None:
        def done(n):
            return n.status != Status.RUNNING
    elif isinstance(until, Status):
        def done(n):
            return n.status == until
    else:
        done = until
    watched = {name: find(root, name) for name in watch}
    out = Ticks(watched={name: [] for name in watched})
    bb = None
    if pose_to_blackboard:
        bb = py_trees.blackboard.Client(name="tick_until")
        bb.register_key(key=keys.POSE, access=py_trees.common.Access.WRITE)
    for i in range(max_ticks):
        if bb is not None:
            bb.set(keys.POSE, tuple(robot.pose))
        if before_tick is not None:
            before_tick(i)
        if writes is not None:
            writes.mark(i)
        tick()
        out.statuses.append(root.status)
        out.times.append(stepper.now() if stepper is not None and hasattr(stepper, "now") else float(i) * dt)
        for name, n in watched.items():
            out.watched[name].append(n.status)
        if after_tick is not None:
            after_tick(i)
        if done(root):
            if writes is not None:
                writes.collect()
            return out
        if stepper is not None:
            stepper.step(dt)
    if writes is not None:
        writes.collect()
    if check:
        raise TickTimeout(f"{root.name!r}: the condition did not hold within {max_ticks} ticks "
                          f"(statuses, last 40: {out.letters[-40:]}; feedback: {root.feedback_message!r})")
    return out


def assert_statuses(got, expected: str | Iterable[Status], *, name: str = "node") -> None:
    """The statuses tick by tick are ``expected``: a string of letters (S, F, R, -) or a list of
    statuses. ``got``: a ``Ticks`` or a list of statuses."""
    seq = got.statuses if isinstance(got, Ticks) else list(got)
    want = expected if isinstance(expected, str) else letters(expected)
    have = letters(seq)
    if have != want:
        at = next((i for i, (a, b) in enumerate(zip(have, want)) if a != b), min(len(have), len(want)))
        raise AssertionError(f"{name}: statuses {have!r}, expected {want!r} (first difference at tick {at})")


# compatibility with the helpers tests/fakes.py had: a number of ticks, statuses back

def drive(bb, behaviour, robot, n, on_tick=None, *, done=None, dt=0.1):
    """Tick a behaviour with the fake robot's pose on the blackboard, stepping the robot after
    each tick, for at most ``n`` ticks; stops once ``done(status)`` holds (by default: the status
    is no longer RUNNING). ``on_tick(i)`` runs after each tick that did not stop. Returns the
    statuses."""
    done = done or (lambda st: st != Status.RUNNING)
    out = []
    for i in range(n):
        bb.set(keys.POSE, robot.pose)
        behaviour.tick_once()
        out.append(behaviour.status)
        if done(behaviour.status):
            break
        if on_tick:
            on_tick(i)
        robot.step(dt)
    return out


def tick(behaviour, robot, n=1, dt=0.1):
    """Tick a behaviour (or tree root) n times, stepping the fake robot after each tick; returns
    the statuses."""
    statuses = []
    for _ in range(n):
        behaviour.tick_once()
        statuses.append(behaviour.status)
        robot.step(dt)
    return statuses
