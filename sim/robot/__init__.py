"""The simulated robot: a differential-drive base with odometry, an RGB-D camera, a laser scanner,
a side arm with a hook and a coin dispenser, and speech.

``SimRobot`` satisfies ``robot_api.protocol.Robot`` (structurally; it does not import behaviours).
Everything it hands out is sensor data; the true pose stays behind the underscore and in
``SimTruth``.

By concern:

* ``sim/robot/robot.py``: ``SimRobot``, the body, the drive, contacts, the physics hooks that
  ``Simulation.step`` calls, and the fault injector's hooks (``_teleport``, ``_slip_ring_off``);
* ``sim/robot/sensors.py``: odometry, laser and camera (``SensorsMixin``, a part of ``SimRobot``);
* ``sim/robot/speech.py``: say, show, listen (``SpeechMixin``, a part of ``SimRobot``);
* ``sim/robot/arm.py``: ``SimArm``, the arm, with the hook taking rings off pegs and hanging them back;
* ``sim/robot/context.py``: ``RobotContext``, what the robot gets of the simulation (the physics
  client, world, configuration, scene, physics step, clock, random streams, coin dispenser, fault
  injector), built by ``Simulation``; the robot does not see the ``Simulation`` itself.

The fault injector (``sim/faults/``) works through the robot's underscored attributes and hooks;
they are inside the ``sim`` package and not on the robot's public view.
"""

from sim.robot.arm import SimArm
from sim.robot.context import RobotContext, RobotStreams
from sim.robot.robot import SimRobot

__all__ = ["RobotContext", "RobotStreams", "SimArm", "SimRobot"]
