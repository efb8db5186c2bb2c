"""The test kit's pytest plugin (entry point ``mission_testing`` in ``pytest11``): fixtures

- ``blackboard``: a fresh blackboard (``fresh_blackboard()``), cleared again after the test;
- ``bb_writes``: the blackboard's writes by writer (``BlackboardWrites``) during the test;
- ``fake_robot``: a ``FakeRobot`` in the default 6 m x 4 m room;
- ``kit``: a ``Kit`` (robot, services, blackboard, writes, ``tick_until``, ``tree(rules=...)``).
"""

from __future__ import annotations

import pytest


@pytest.fixture
def blackboard():
    """A fresh blackboard (the mission's defaults on it); the client may write every mission key."""
    import py_trees

    from mission.testing.blackboard import fresh_blackboard

    yield fresh_blackboard()
    py_trees.blackboard.Blackboard.disable_activity_stream()
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture
def bb_writes(blackboard):
    """The blackboard's writes during the test, by writer (``BlackboardWrites``)."""
    from mission.testing.blackboard import BlackboardWrites

    w = BlackboardWrites()
    yield w
    w.close()


@pytest.fixture
def fake_robot():
    """A ``FakeRobot`` at (1, 1, 0) in the 6 m x 4 m room."""
    from mission.testing.fakes import FakeRobot

    return FakeRobot()


@pytest.fixture
def kit():
    """A ``Kit``: a fake robot, its services, a fresh blackboard and its writes; ``kit.setup(node)``,
    ``kit.tick_until(node, ...)``, ``kit.tree(rules=...)``."""
    import py_trees

    from mission.testing.kit import Kit

    k = Kit()
    yield k
    k.close()
    py_trees.blackboard.Blackboard.clear()


def pytest_report_header(config):
    return "mission.testing: the test kit's fixtures (blackboard, bb_writes, fake_robot, kit)"
