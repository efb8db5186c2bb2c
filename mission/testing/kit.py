"""``Kit``: one test's fake robot, services, fresh blackboard and writes, and the ways to tick a
behaviour or a (substituted) mission tree with them. The pytest plugin's ``kit`` fixture is one."""

from __future__ import annotations

import py_trees

from mission.substitute import substitute
from mission.testing.blackboard import BlackboardWrites, fresh_blackboard
from mission.testing.fakes import FakeRobot, FakeTracker, services_for
from mission.testing.ticking import Ticks, tick_until


class Kit:
    """``Kit(robot=None, tracker=None)``: a ``FakeRobot`` (a default one when none is given), its
    services (``services_for``) with ``tracker``, a fresh blackboard (``bb``: a client that may
    write every mission key) and its writes (``writes``)."""

    def __init__(self, robot: FakeRobot | None = None, *, tracker: FakeTracker | None = None, localizer=None):
        self.bb = fresh_blackboard()
        self.writes = BlackboardWrites()
        self.robot = robot or FakeRobot()
        self.tracker = tracker or FakeTracker(clock=self.robot.now)
        if self.tracker.clock is None:
            self.tracker.clock = self.robot.now
        self.services = services_for(self.robot, tracker=self.tracker, localizer=localizer)

    def setup(self, node: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
        """Connect ``node`` and every node under it to the fake robot and services; returns it."""
        for n in node.iterate():
            n.setup(robot=self.robot, services=self.services)
        return node

    def tree(self, root: py_trees.behaviour.Behaviour | None = None, *, rules=None,
             time_budget: float = 900.0) -> py_trees.trees.BehaviourTree:
        """A set-up tree of ``root`` (None: the whole mission, ``mission.tree.create_root``), its
        nodes substituted by ``rules`` first (a ``Rules``, a rules document, or a file path)."""
        if root is None:
            from mission.tree import create_root

            root = create_root(time_budget=time_budget)
        if rules is not None:
            if isinstance(rules, str) or hasattr(rules, "read_text"):
                from mission.substitute import load_rules

                rules = load_rules(rules)
            root = substitute(root, rules)
        tree = py_trees.trees.BehaviourTree(root)
        tree.setup(timeout=15, robot=self.robot, services=self.services)
        return tree

    def tick_until(self, node, until=None, max_ticks: int = 1000, dt: float = 0.1, **kw) -> Ticks:
        """``mission.testing.tick_until`` with this kit's robot as the clock and its writes
        recorded; a lone behaviour (not a tree) gets the robot's pose on the blackboard each tick."""
        kw.setdefault("pose_to_blackboard", not isinstance(node, py_trees.trees.BehaviourTree))
        return tick_until(node, until, max_ticks, dt, robot=self.robot, writes=self.writes, **kw)

    def close(self) -> None:
        self.writes.close()
