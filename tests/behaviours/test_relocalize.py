"""Lost localization in the simulator, on the default world: the robot side (the mission tree with
no detectors) is kidnapped by the test harness, which teleports the base with pybullet; it must
notice within a few seconds, spin again and re-converge to the true pose. Nominal driving must
never set it off."""

from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np
import py_trees
import pytest

from behaviours import keys
from behaviours.localize import LocalizeParams
from behaviours.services import RobotServices, ServiceParams
from robot_api.geometry import wrap_angle


@contextmanager
def mission_tree(noise: str = "default", seed: int = 0):
    """The default world's mission tree on a simulated robot (no detectors, camera off): yields
    (sim, tick, bb, services), where ``tick()`` ticks the tree and steps the simulator 0.1 s."""
    from mission.tree import create_root, init_blackboard
    from sim.assets import default_world_path
    from sim.simulator import Simulation
    from sim.world_file import load_world

    world = load_world(default_world_path())
    with Simulation(world, seed=seed, noise=noise) as sim:
        services = RobotServices(sim.robot, rng=np.random.default_rng(seed), params=ServiceParams(camera_rate=0.0))
        init_blackboard()
        tree = py_trees.trees.BehaviourTree(create_root(time_budget=world.time_budget))
        tree.setup(timeout=15.0, robot=sim.robot, services=services)
        bb = py_trees.blackboard.Client(name="test-relocalize")
        for k in keys.ALL:
            bb.register_key(key=k, access=py_trees.common.Access.READ)

        def tick():
            tree.tick()
            sim.step(0.1)

        yield sim, tick, bb, services


def localize(sim, tick, bb, limit=40.0):
    while not bb.get(keys.LOCALIZED):
        assert sim.time < limit, "not localized"
        tick()


def teleport(sim, dxy: float, dyaw: float):
    """Kidnap: put the base ``dxy`` m away (the first direction with 0.35 m of clearance) and turned
    by ``dyaw``, at rest; odometry sees nothing of it."""
    from scipy import ndimage

    from sim._bullet import pb

    g = sim.world.grid
    clear = ndimage.distance_transform_edt(g.free) * g.resolution
    x, y, yaw = sim.truth.robot_pose()
    for a in np.linspace(0.0, 2 * math.pi, 72, endpoint=False):
        nx, ny = x + dxy * math.cos(a), y + dxy * math.sin(a)
        r, c = g.world_to_cell(nx, ny)
        if g.in_bounds(r, c) and clear[r, c] > 0.35:
            break
    else:  # pragma: no cover - the default world always has room
        pytest.fail("no free place to teleport to")
    body = sim.robot._body
    pb.resetBasePositionAndOrientation(body, (nx, ny, sim.robot._z0), pb.getQuaternionFromEuler((0, 0, yaw + dyaw)),
                                       physicsClientId=sim.client)
    pb.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=sim.client)
    return (nx, ny, yaw + dyaw)


def pose_error(sim, bb):
    est, true = bb.get(keys.POSE), sim.truth.robot_pose()
    return math.hypot(est[0] - true[0], est[1] - true[1]), abs(math.degrees(wrap_angle(est[2] - true[2])))


def relocalizations(bb):
    return [r for r in bb.get(keys.RECOVERIES) if r[1] == "relocalize"]


def test_a_kidnapped_robot_notices_within_a_second_and_re_converges_to_the_true_pose():
    with mission_tree() as (sim, tick, bb, _):
        localize(sim, tick, bb)
        t_loc = sim.time
        while sim.time < t_loc + 3.0:  # wandering off
            tick()
        assert bb.get(keys.LOCALIZED) and not relocalizations(bb)
        teleport(sim, 1.0, math.radians(60))
        t_kid = sim.time
        while bb.get(keys.LOCALIZED):
            assert sim.time < t_kid + 2.0, "kidnapping not noticed within 2 s"
            tick()
        noticed = sim.time - t_kid
        [(t, _, trigger)] = relocalizations(bb)
        assert "agreement fell" in trigger and "through mapped walls" in trigger
        while not bb.get(keys.LOCALIZED):  # the localize job spins again
            assert sim.time < t_kid + 45.0, "not re-localized within one attempt"
            assert sim.robot._cmd[0] == 0.0  # turning in place, not driving on a wrong pose
            tick()
        err_xy, err_yaw = pose_error(sim, bb)
        assert err_xy < 0.04 and err_yaw < 2.0
        for _ in range(20):  # and it goes on tracking, within the spread that counts as converged
            tick()
        err_xy, err_yaw = pose_error(sim, bb)
        assert err_xy < LocalizeParams().converged_xy and err_yaw < 3.0
        assert len(relocalizations(bb)) == 1 and bb.get(keys.OUTCOME) is None
    assert noticed <= 1.0


@pytest.mark.parametrize("noise", ["default", "harsh"])
def test_thirty_seconds_of_nominal_driving_never_set_off_a_relocalization(noise):
    with mission_tree(noise=noise, seed=3) as (sim, tick, bb, services):
        localize(sim, tick, bb)
        t_loc, d0 = sim.time, sim.truth.distance
        worst = 1.0
        while sim.time < t_loc + 30.0:
            tick()
            assert bb.get(keys.LOCALIZED), f"relocalized while driving: {relocalizations(bb)}"
            worst = min(worst, services.lost.last.agree_fraction)
        assert sim.truth.distance - d0 > 2.0  # it drove (between looks around at its exploration points)
        assert not relocalizations(bb)
    # with margin: whole missions measured 0.84 (default noise) and 0.81 (harsh) at worst, threshold 0.5
    assert worst > 0.7
