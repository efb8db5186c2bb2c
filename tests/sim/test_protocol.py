"""The simulator satisfies the Robot protocol; ground truth is not on the robot's view."""

from __future__ import annotations

import inspect

from robot_api.protocol import Arm, Robot
from sim.simulator import Simulation
from simworlds import box_world


def test_sim_robot_satisfies_the_protocol_and_hides_truth(tmp_path):
    world = box_world(tmp_path)
    with Simulation(world, seed=0) as sim:
        robot = sim.robot
        assert isinstance(robot, Robot)
        assert isinstance(robot.arm, Arm)
        # every protocol member exists with a compatible signature
        for name, member in inspect.getmembers(Robot, inspect.isfunction):
            if name.startswith("_"):
                continue
            ours = getattr(robot, name)
            assert list(inspect.signature(member).parameters)[1:] == list(inspect.signature(ours).parameters)
        public = {n for n in dir(robot) if not n.startswith("_")}
        assert not {n for n in public if "true" in n or "truth" in n}
        assert public <= {"arm", "renders"} | {n for n in dir(Robot) if not n.startswith("_")}
        assert robot.initial_pose_guess() == world.initial_guess
        assert robot.static_map() is world.grid
        names = [g.name for g in robot.gallery()]
        assert names == [p.name for p in world.people]
        g = robot.gallery()[1]
        assert g.face.shape == (25, 25) and g.hair_length == "long" and g.role == "woman"
        assert robot.camera_info().width == 320 and robot.camera_info().height == 240
