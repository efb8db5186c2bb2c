"""The test kit: unit-test a behaviour, or a whole mission tree, in isolation, without the simulator.

- fakes of the ``robot_api`` protocols with scripted sensors (``FakeRobot``, ``FakeArm``,
  ``Person``, ``FakeLocalizer``, ``FakeTracker``, ``Obj``, ``room_grid``, ``services_for``);
- a fresh blackboard (``fresh_blackboard``) and its writes by writer (``BlackboardWrites``);
- ``tick_until(node, status | predicate, max_ticks, dt)`` on a simulated clock, with the statuses
  tick by tick (``Ticks``, ``assert_statuses``);
- node substitution (``substitute``, ``parse_rules``, ``load_rules``: ``mission.substitute``);
- a pytest plugin (``mission.testing.plugin``, registered as the ``mission_testing`` entry point)
  with these as fixtures: ``blackboard``, ``bb_writes``, ``fake_robot``, ``kit``.

Importing it imports neither pybullet nor the simulator (``sim``). README: Testing a behaviour.
"""

from mission.substitute import (NODE_TYPES, Mock, MockSpec, Rules, SubstitutionError, load_rules, parse_rules,
                                register_node_type, substitute)
from mission.testing.blackboard import BlackboardWrites, Write, fresh_blackboard
from mission.testing.fakes import (FakeArm, FakeLocalizer, FakeRobot, FakeTracker, Obj, Person, anywhere, room_grid,
                                   services_for)
from mission.testing.kit import Kit
from mission.testing.ticking import (SimClock, Ticks, TickTimeout, assert_statuses, drive, find, letters, tick,
                                     tick_until)

__all__ = ["NODE_TYPES", "BlackboardWrites", "FakeArm", "FakeLocalizer", "FakeRobot", "FakeTracker", "Kit", "Mock",
           "MockSpec", "Obj", "Person", "Rules", "SimClock", "SubstitutionError", "TickTimeout", "Ticks", "Write",
           "anywhere", "assert_statuses", "drive", "find", "fresh_blackboard", "letters", "load_rules",
           "parse_rules", "register_node_type", "room_grid", "services_for", "substitute", "tick", "tick_until"]
