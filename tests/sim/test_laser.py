"""The plane laser model (sim/laser.py) against pybullet's rayTestBatch, and on known geometry."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

from navigation.grid import OccupancyGrid
from sim._bullet import pb
from sim.laser import PlaneLaser, slice_boxes
from sim.simulator import Simulation
from sim.world_file import load_world

DEFAULT = Path(__file__).resolve().parents[2] / "sim" / "data" / "default" / "world.yaml"
MAPS = Path(__file__).resolve().parents[3] / "shared" / "maps"


def _beams(sim, x, y, yaw):
    r = sim.robot
    ang = r._scan_angles + yaw
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    r0 = r._scan_start_r
    return np.column_stack([x + r0 * d[:, 0], y + r0 * d[:, 1]]), d, sim.config.robot.scan.range_max - r0


def _put(sim, x, y, yaw):
    pb.resetBasePositionAndOrientation(sim.robot._body, (x, y, sim.robot._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                       physicsClientId=sim.client)


def _both(sim, laser, x, y, yaw):
    """Ranges (from the beams' starts, m; inf = no hit) of the plane model and of rayTestBatch."""
    _put(sim, x, y, yaw)
    starts, d, length = _beams(sim, x, y, yaw)
    laser.refresh()
    f = laser.fractions(starts, d, length)
    h = sim.config.robot.scan.height
    s3 = np.column_stack([starts, np.full(len(d), h)])
    e3 = np.column_stack([starts + length * d, np.full(len(d), h)])
    hits = pb.rayTestBatch(s3.tolist(), e3.tolist(), numThreads=0, physicsClientId=sim.client)
    fb = np.array([hh[2] if hh[0] >= 0 else 1.0 for hh in hits])
    return np.where(f >= 1, np.inf, f * length), np.where(fb >= 1, np.inf, fb * length)


def _differences(a, b, miss=10.0):
    """|a - b| over the beams that hit in either; a hit in one and not the other counts ``miss``."""
    fa, fb = np.isfinite(a), np.isfinite(b)
    d = np.full(len(a), miss)
    d[fa & fb] = np.abs(a[fa & fb] - b[fa & fb])
    return d[fa | fb]


def _poses(sim, n, seed):
    """Random poses where the robot could stand: free cells 0.25 m from walls and wells."""
    g = sim.world.grid
    ok = g.free & (distance_transform_edt(~g.occupied) * g.resolution >= 0.25)
    rr, cc = np.nonzero(ok)
    xs, ys = g.cell_to_world(rr, cc)
    keep = np.ones(len(rr), bool)
    for w in sim.scene.wells:
        keep &= np.hypot(xs - w.x, ys - w.y) >= w.radius + 0.25
    xs, ys = xs[keep], ys[keep]
    rng = np.random.default_rng(seed)
    k = rng.integers(len(xs), size=n)
    return [(float(xs[i] + rng.uniform(-0.02, 0.02)), float(ys[i] + rng.uniform(-0.02, 0.02)),
             float(rng.uniform(-math.pi, math.pi))) for i in k]


def _laser(sim):
    return PlaneLaser(sim.client, height=sim.config.robot.scan.height, grid=sim.world.grid,
                      wall_height=sim.world.wall_height, wall_bodies=sim.scene.walls)


def _fidelity(sim, n, seed):
    laser = _laser(sim)
    d = np.concatenate([_differences(*_both(sim, laser, *p)) for p in _poses(sim, n, seed)])
    print(f"  beams off by more than 5 mm: {np.mean(d > 0.005) * 100:.3f} %, max {d.max():.3f} m")
    return float(np.median(d)), float(np.percentile(d, 99)), len(d)


def test_matches_raytestbatch_on_the_default_world():
    with Simulation(load_world(DEFAULT), seed=0) as sim:
        med, p99, n = _fidelity(sim, 120, 1)
    print(f"default world: {n} beams, median {med * 1e3:.4f} mm, p99 {p99 * 1e3:.3f} mm")
    assert n > 30000
    assert med <= 0.001 and p99 <= 0.005


@pytest.mark.parametrize("name", ["turtlebot3_world", "willow_garage"])
def test_matches_raytestbatch_on_real_ros_maps(name):
    if not (MAPS / f"{name}.yaml").exists():
        pytest.skip("../shared/maps is not present")
    grid = OccupancyGrid.from_map_server(MAPS / f"{name}.yaml")
    base = load_world(DEFAULT)
    free = np.argwhere(grid.free)
    x, y = (float(v) for v in grid.cell_to_world(*free[len(free) // 2]))
    world = dataclasses.replace(base, grid=grid, people=(), rings=(), cylinders=(), posters=(), start=(x, y, 0.0),
                                initial_guess=(x, y, 0.0))
    with Simulation(world, seed=0) as sim:
        med, p99, n = _fidelity(sim, 40, 2)
    print(f"{name}: {n} beams, median {med * 1e3:.4f} mm, p99 {p99 * 1e3:.3f} mm")
    assert med <= 0.001 and p99 <= 0.005


def test_bodies_that_appear_move_or_go_are_seen():
    """A fault box standing in the plane, a ring hanging low enough, the robot's own tine lowered
    into the plane: the model sees them as rayTestBatch does; a tilted coin in the plane hands the
    scan to pybullet."""
    with Simulation(load_world(DEFAULT), seed=0) as sim:
        laser = _laser(sim)
        x, y, yaw = 0.6, -0.5, 0.0
        a0, _ = _both(sim, laser, x, y, yaw)
        box = sim.add_box((x + 1.2, y), 0.2, 0.3)  # straight ahead
        a, b = _both(sim, laser, x, y, yaw)
        ahead = len(a) // 2
        assert a[ahead] < a0[ahead] - 0.5 and abs(a[ahead] - b[ahead]) < 1e-6
        assert np.median(_differences(a, b)) < 1e-6
        pb.removeBody(box, physicsClientId=sim.client)
        sim.scene.boxes.remove(box)
        a, _ = _both(sim, laser, x, y, yaw)
        assert a[ahead] == pytest.approx(a0[ahead], abs=1e-9)

        ring = sim.scene.rings[0]
        pos, orn = pb.getBasePositionAndOrientation(ring.body, physicsClientId=sim.client)
        pb.removeConstraint(ring.peg, physicsClientId=sim.client)
        ring.peg = None
        edge_on = pb.getQuaternionFromEuler((0, 0, math.pi / 2))  # the ring's plane along the beam
        pb.resetBasePositionAndOrientation(ring.body, (x - 0.6, y, 0.22), edge_on, physicsClientId=sim.client)
        a, b = _both(sim, laser, x, y, yaw)
        back = 0
        assert np.isfinite(a[back]) and a[back] < 0.6 and abs(a[back] - b[back]) < 1e-3

        # the tine, extended and lowered to the scan height, on the robot's right: the beam that
        # starts in it is blocked at once (0 from its start); stowed, the beam goes on to the wall
        right = len(a) // 4  # -pi/2
        assert a[right] > 0.3
        for j, q in ((sim.robot._j_lift, 0.20 - sim.robot._z0), (sim.robot._j_ext, 0.2)):
            pb.resetJointState(sim.robot._body, j, q, physicsClientId=sim.client)
        a, _ = _both(sim, laser, x, y, yaw)
        assert a[right] == 0.0 and a[right - 6] > 0.3 and a[right + 6] > 0.3

        coin = sim.spawn_coin((x + 0.5, y + 0.5, 0.2), (0, 0, 0))
        pb.resetBasePositionAndOrientation(coin, (x + 0.5, y + 0.5, 0.2), pb.getQuaternionFromEuler((0.7, 0, 0)),
                                           physicsClientId=sim.client)
        starts, d, length = _beams(sim, x, y, yaw)
        laser.refresh()
        before = laser.fallbacks
        assert laser.fractions(starts, d, length) is None and laser.fallbacks == before + 1


def test_robot_scans_use_the_model_and_the_switch_brings_back_the_rays():
    from sim.config import SimConfig

    world = load_world(DEFAULT)

    scans = {}
    for model in ("plane", "bullet"):
        with Simulation(world, seed=3, config=SimConfig().with_scan_model(model)) as sim:
            assert (sim.robot._laser is None) == (model == "bullet")
            sim.robot.cmd_vel(0.3, 0.4)
            sim.step(1.0)
            scans[model] = np.array([s.ranges for s in sim.robot.read_scans()])
            if model == "plane":  # the base rocks a little as it drives: still a circle, no fallback
                assert sim.robot._laser.fallbacks == 0
    a, b = scans["plane"], scans["bullet"]
    assert a.shape == b.shape and a.shape[0] >= 10
    assert np.array_equal(np.isfinite(a), np.isfinite(b))
    fin = np.isfinite(a)
    assert np.median(np.abs(a[fin] - b[fin])) < 1e-5  # the same noise draws on (nearly) the same ranges
    with pytest.raises(ValueError, match="scan model"):
        Simulation(world, config=SimConfig().with_scan_model("sonar"))


def test_slice_boxes_known_sections():
    # an upright unit box: its square; a box tilted 45 degrees about x: a rectangle sqrt(2) wide
    c = np.array([[0.0, 0.0, 0.5], [3.0, 0.0, 0.5]])
    s, co = math.sin(math.pi / 4), math.cos(math.pi / 4)
    rots = np.array([np.eye(3), [[1, 0, 0], [0, co, -s], [0, s, co]]])
    halves = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]])
    a, b = slice_boxes(c, rots, halves, 0.5)
    assert sorted(map(tuple, np.round(a, 9))) == [(-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5)]
    assert np.ptp(b[:, 0]) == pytest.approx(1.0) and np.ptp(b[:, 1]) == pytest.approx(math.sqrt(2))
    assert slice_boxes(c, rots, halves, 1.5) == []  # above both
    # counter-clockwise
    x, y = a[:, 0], a[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(1.0)
