"""SimBudget: a budget in simulated time around a behaviour, and every approach and look of the
mission tree under one (shown in the tree with its budget)."""

from __future__ import annotations

import py_trees
import pytest

from behaviours.converse import REPOSITION_BUDGET, Reposition
from behaviours.budget import SimBudget
from behaviours.motion import APPROACH_BUDGET, LOOK_BUDGET, Approach, Look, approach
from mission.testing import FakeRobot, drive, fresh_blackboard, services_for
from mission.tree import create_root

S = py_trees.common.Status


class Counting(py_trees.behaviour.Behaviour):
    """RUNNING for ``n`` ticks, then SUCCESS; counts its terminations."""

    def __init__(self, n):
        super().__init__("counting")
        self.n, self.ticks, self.stops = n, 0, []

    def initialise(self):
        self.ticks = 0

    def update(self):
        self.ticks += 1
        self.feedback_message = f"tick {self.ticks}"
        return S.SUCCESS if self.ticks >= self.n else S.RUNNING

    def terminate(self, new_status):
        self.stops.append(new_status)


def connect(node, robot, services=None):
    for n in node.iterate():
        n.setup(robot=robot, services=services)


def test_an_approach_past_its_budget_fails_stops_the_base_and_says_why():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(1.0, 1.0, 0.0))
    b = approach("approach", lambda bb, s: (5.0, 3.0, 0.0), budget=3.0)
    connect(b, robot, services_for(robot))
    st = drive(bb, b, robot, 100)
    assert st[-1] == S.FAILURE and len(st) in (31, 32)  # 3 s of simulated time at 10 Hz
    assert b.feedback_message.startswith("budget of 3 s exceeded")
    assert robot.cmd == (0.0, 0.0) and b.decorated.status == S.INVALID  # the approach was stopped


def test_a_child_within_its_budget_passes_through_and_the_budget_restarts():
    bb = fresh_blackboard()
    robot = FakeRobot()
    child = Counting(20)
    b = SimBudget(child, 2.5)
    connect(b, robot)
    st = drive(bb, b, robot, 100)
    assert st[-1] == S.SUCCESS and len(st) == 20 and b.feedback_message == "tick 20"
    child.n = 40  # 4 s: over budget now, counted afresh from its start
    st = drive(bb, b, robot, 100)
    assert st[-1] == S.FAILURE and 25 <= len(st) <= 27
    assert b.feedback_message == f"budget of 2.5 s exceeded (tick {len(st)})"
    assert child.stops[-1] == S.INVALID


def test_the_budget_is_simulated_time_not_ticks():
    bb = fresh_blackboard()
    robot = FakeRobot()
    b = SimBudget(Counting(1000), 2.0)
    connect(b, robot)
    st = drive(bb, b, robot, 1000, dt=0.5)  # 2 Hz: four ticks make 2 s
    assert st[-1] == S.FAILURE and len(st) in (5, 6)


def test_bad_budget_is_refused():
    with pytest.raises(ValueError, match="budget"):
        SimBudget(Counting(1), 0.0)


def test_every_approach_and_look_of_the_mission_is_under_a_budget_shown_in_the_tree():
    root = create_root()
    waiting = [n for n in root.iterate() if isinstance(n, (Approach, Look))]
    assert len(waiting) >= 15
    for n in waiting:
        assert isinstance(n.parent, SimBudget), f"{n.name}: not under a SimBudget"
        # a reposition after a silence (behaviours.converse) is a shorter move with its own budget
        expected = (REPOSITION_BUDGET if isinstance(n, Reposition) else APPROACH_BUDGET if isinstance(n, Approach)
                    else LOOK_BUDGET)
        assert n.parent.budget == expected and n.parent.name == f"Within {expected:g} s"
    dot = py_trees.display.dot_tree(root).to_string()
    assert f"Within {APPROACH_BUDGET:g} s" in dot and f"Within {LOOK_BUDGET:g} s" in dot
