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
    import py_trees

    from mission.testing.blackboard import fresh_blackboard

    yield fresh_blackboard()
    py_trees.blackboard.Blackboard.disable_activity_stream()
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture
def bb_writes(blackboard):
    from mission.testing.blackboard import BlackboardWrites

    w = BlackboardWrites()
    yield w
    w.close()


@pytest.fixture
def fake_robot():
    from mission.testing.fakes import FakeRobot

    return FakeRobot()


@pytest.fixture
def kit():
    import py_trees

    from mission.testing.kit import Kit

    k = Kit()
    yield k
    k.close()
    py_trees.blackboard.Blackboard.clear()


def pytest_report_header(config):
    return "mission.testing: the test kit's fixtures (blackboard, bb_writes, fake_robot, kit)"
