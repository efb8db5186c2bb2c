"""Sensors against ground truth: depth back-projection, laser ranges, noise models, stamps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim._bullet import pb
from sim.config import NoiseConfig
from sim.simulator import Simulation
from simworlds import box_world

# the box world's inner wall surfaces and objects (see simworlds.box_world_doc)
WALL_X = (0.1, 3.9)
WALL_Y = (0.1, 2.9)
CYL = (2.5, 1.2, 0.12, 0.4)


def place(sim, x, y, yaw):
    r = sim.robot
    pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                       physicsClientId=sim.client)
    pb.resetBaseVelocity(r._body, (0, 0, 0), (0, 0, 0), physicsClientId=sim.client)


def one_frame_pair(sim):
    r = sim.robot
    r.set_camera_rate(5.0)
    sim.step(0.1)
    r.set_camera_rate(0.0)
    ims = r.read_images()
    rgb = [i for i in ims if i.data.ndim == 3]
    depth = [i for i in ims if i.data.ndim == 2]
    return rgb[0], depth[0]


def back_project(depth, info, pose):
    """Independent pinhole back-projection (optical x right, y down, z forward) to the map frame."""
    h, w = depth.shape
    v, u = np.mgrid[0:h, 0:w]
    z = depth.astype(np.float64)
    ok = np.isfinite(z)
    xo = (u - info.cx) * z / info.fx
    yo = (v - info.cy) * z / info.fy
    fwd, left, up = z, -xo, -yo
    mx, my, mz = info.mount_xyz
    bx, by, bz = fwd + mx, left + my, up + mz
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.stack([x + c * bx - s * by, y + s * bx + c * by, bz], axis=-1)
    return pts[ok]


def surface_distance(p, *, with_cylinder=False, face_plane_x=None):
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    d = np.stack([np.abs(x - WALL_X[0]), np.abs(x - WALL_X[1]), np.abs(y - WALL_Y[0]), np.abs(y - WALL_Y[1]),
                  np.abs(z)], axis=1)
    # wall tops at 0.5 m: wall planes count only below it
    d[z > 0.5 + 0.01, :4] = np.inf
    out = d.min(axis=1)
    if with_cylinder:
        cx, cy, r, hgt = CYL
        dc = np.abs(np.hypot(x - cx, y - cy) - r)
        dc[z > hgt + 0.01] = np.inf
        out = np.minimum(out, dc)
    if face_plane_x is not None:
        out = np.minimum(out, np.abs(x - face_plane_x))
    return out


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    return box_world(tmp_path_factory.mktemp("box"))


def test_depth_back_projects_onto_true_surfaces(world):
    with Simulation(world, seed=0, noise="none") as sim:
        place(sim, 1.5, 1.5, math.pi)  # facing the west wall: only walls and floor in view
        _, depth = one_frame_pair(sim)
        pts = back_project(depth.data, sim.robot.camera_info(), sim.truth.robot_pose())
        err = surface_distance(pts)
        assert len(pts) > 0.5 * depth.data.size  # the rest is sky above the 0.5 m walls
        assert np.median(err) <= 0.002
        assert np.percentile(err, 95) <= 0.006

        place(sim, 1.5, 1.25, 0.0)  # the green well 1 m ahead, gargamel's face on the east wall
        _, depth = one_frame_pair(sim)
        pts = back_project(depth.data, sim.robot.camera_info(), sim.truth.robot_pose())
        face_x = sim.truth.faces()[0]["position"][0]
        err = surface_distance(pts, with_cylinder=True, face_plane_x=face_x)
        on_cyl = np.abs(np.hypot(pts[:, 0] - CYL[0], pts[:, 1] - CYL[1]) - CYL[2]) < 0.02
        assert on_cyl.sum() > 500  # the well is really in view
        assert np.median(err) <= 0.002
        assert np.median(err[on_cyl]) <= 0.002


def test_depth_noise_follows_kinect_model(world):
    with Simulation(world, seed=1, noise="none") as clean, Simulation(world, seed=1, noise="default") as noisy:
        for s in (clean, noisy):
            place(s, 2.0, 1.5, math.pi)  # west wall 1.9 m ahead, floor in the lower half
        _, d0 = one_frame_pair(clean)
        _, d1 = one_frame_pair(noisy)
    z0, z1 = d0.data.astype(float), d1.data.astype(float)
    ok = np.isfinite(z0) & np.isfinite(z1)
    resid = (z1 - z0)[ok]
    model = (0.0012 + 0.0019 * (z0[ok] - 0.4) ** 2)
    ratio = np.std(resid / model)
    assert abs(np.mean(resid / model)) < 0.05
    assert 0.9 < ratio < 1.1


def test_rgb_noise_is_rounded_gaussian(world):
    with Simulation(world, seed=1, noise="none") as clean, Simulation(world, seed=1, noise="default") as noisy:
        for s in (clean, noisy):
            place(s, 2.0, 1.5, math.pi)
        c0, _ = one_frame_pair(clean)
        c1, _ = one_frame_pair(noisy)
    a, b = c0.data.astype(int), c1.data.astype(int)
    ok = (a > 10) & (a < 245)  # away from the clipping
    resid = (b - a)[ok]
    sigma = noisy.config.noise.rgb_sigma
    assert abs(resid.mean()) < 0.02
    assert np.std(resid) == pytest.approx(math.sqrt(sigma ** 2 + 1 / 12), rel=0.02)  # N(0, sigma), rounded
    # the integer offsets' frequencies are those of a rounded normal
    from scipy.stats import norm

    for k in (0, 1, 2, 4):
        p = norm.cdf((k + 0.5) / sigma) - norm.cdf((k - 0.5) / sigma)
        assert np.mean(resid == k) == pytest.approx(p, abs=0.004)


def _scan_at(sim, x, y, yaw):
    """One fresh scan with the robot placed at (x, y, yaw), and its true pose."""
    place(sim, x, y, yaw)
    sim.robot.read_scans()
    sim.step(0.1)
    return sim.robot.read_scans()[-1], sim.truth.robot_pose()


def _wall_ranges(scan, pose):
    """Each beam's distance to the room's walls (independent ray casts), and its direction."""
    x, y, yaw = pose
    ang = scan.angles + yaw
    dx, dy = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dx > 0, (WALL_X[1] - x) / dx, (WALL_X[0] - x) / dx)
        ty = np.where(dy > 0, (WALL_Y[1] - y) / dy, (WALL_Y[0] - y) / dy)
    return np.minimum(np.where(tx > 0, tx, np.inf), np.where(ty > 0, ty, np.inf)), dx, dy


def test_scan_matches_independent_ray_casts(world):
    with Simulation(world, seed=0, noise="none") as sim:
        scan, (x, y, yaw) = _scan_at(sim, 1.3, 1.0, 0.4)
    expect, dx, dy = _wall_ranges(scan, (x, y, yaw))
    # the well (a circle at the scan height)
    cx, cy, r, _ = CYL
    ox, oy = x - cx, y - cy
    b = ox * dx + oy * dy
    disc = b * b - (ox * ox + oy * oy - r * r)
    t_c = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    expect = np.minimum(expect, np.where(t_c > 0, t_c, np.inf))
    # beams grazing the well are ambiguous (its tube is a 24-sided polygon): closest approach ~ r
    closest = np.abs(ox * dy - oy * dx)
    grazing = (np.abs(closest - r) < 0.01) & (b < 0)
    assert len(scan.ranges) == 360 and scan.frame_id == "laser"
    err = np.abs(scan.ranges - expect)[~grazing]
    assert (disc[~grazing] > 0).sum() >= 5  # beams really hit the well
    assert np.median(err) < 0.001
    assert np.max(err) < 0.005


@pytest.mark.parametrize("model", ["plane", "bullet"])
def test_a_beam_blocked_closer_than_range_min_reads_minus_inf(world, model):
    """REP 117: a reading below range_min is -inf, nothing within range_max +inf. The beams start
    1 cm outside the body (0.19 m out), so with the default range_min (0.12 m) none reads below
    it: range_min 0.5 m here puts the west wall, 0.4 m ahead, inside it."""
    from sim.config import RobotConfig, ScanConfig, SimConfig

    cfg = SimConfig(robot=RobotConfig(scan=ScanConfig(range_min=0.5, model=model)))
    with Simulation(world, seed=0, noise="none", config=cfg) as sim:
        scan, pose = _scan_at(sim, 0.5, 1.5, math.pi)
    walls, _, _ = _wall_ranges(scan, pose)
    clear = np.abs(walls - 0.5) > 0.01  # not within a centimetre of range_min
    assert ((scan.ranges == -np.inf) == (walls < 0.5))[clear].all()
    assert (walls < 0.5).sum() >= 40 and scan.range_min == 0.5
    finite = np.isfinite(scan.ranges)
    assert (scan.ranges[finite] >= 0.5).all() and not np.isposinf(scan.ranges).any()  # a closed room


def test_scan_noise_and_rate(world):
    with Simulation(world, seed=4, noise="none") as a, Simulation(world, seed=4, noise="default") as b:
        for s in (a, b):
            s.step(1.0)
        sa, sb = a.robot.read_scans(), b.robot.read_scans()
    assert len(sa) == 11  # t = 0, 0.1, ..., 1.0 at 10 Hz
    resid = np.concatenate([(y.ranges - x.ranges) for x, y in zip(sa, sb)])
    assert 0.008 < np.std(resid) < 0.012  # default scan sigma 0.01 m
    assert [s.stamp for s in sa] == pytest.approx([0.1 * k for k in range(11)])


def test_rgb_and_depth_have_their_own_stamps_and_camera_is_off_by_default(world):
    with Simulation(world, seed=0, noise="default") as sim:
        r = sim.robot
        sim.step(1.0)
        assert r.read_images() == [] and r.renders == 0  # nothing rendered unless asked
        r.set_camera_rate(5.0)
        sim.step(1.0)
        ims = r.read_images()
    rgb = [i.stamp for i in ims if i.data.ndim == 3]
    depth = [i.stamp for i in ims if i.data.ndim == 2]
    assert len(rgb) == 5 and len(depth) == 5
    lag = sim.config.robot.camera.depth_lag
    assert np.allclose(np.array(depth) - np.array(rgb), lag, atol=1.0 / 240 + 1e-9)
    assert np.allclose(np.diff(rgb), 0.2, atol=1e-9)


def test_moving_robot_renders_each_frame_and_stationary_reuses(world):
    with Simulation(world, seed=0, noise="none") as sim:
        r = sim.robot
        r.set_camera_rate(5.0)
        sim.step(1.0)
        still = r.renders
        r.cmd_vel(0.3, 0.0)
        sim.step(1.0)
        moving = r.renders - still
    assert still <= 2  # RGB and depth of a still scene come from one render
    assert moving >= 9  # RGB and depth rendered at their own instants while moving


def test_odometry_without_noise_matches_true_motion(world):
    with Simulation(world, seed=0, noise="none") as sim:
        r = sim.robot
        r.cmd_vel(0.4, 0.5)
        sim.step(3.0)
        r.cmd_vel(0.0, 0.0)
        sim.step(1.0)
        odo = r.read_odometry()[-1]
        x, y, yaw = sim.truth.robot_pose()
    x0, y0, yaw0 = world.start
    c, s = math.cos(-yaw0), math.sin(-yaw0)
    rel = (c * (x - x0) - s * (y - y0), s * (x - x0) + c * (y - y0))
    assert odo.x == pytest.approx(rel[0], abs=0.002)
    assert odo.y == pytest.approx(rel[1], abs=0.002)
    assert odo.yaw == pytest.approx(yaw - yaw0, abs=0.002)
    assert math.hypot(*rel) > 0.8
    assert (odo.frame_id, odo.child_frame_id) == ("odom", "base_footprint")  # nav_msgs/Odometry's frames


def _drive_straight(world, seed, noise, seconds=4.0, v=0.5):
    with Simulation(world, seed=seed, noise=None, config=_config(noise)) as sim:
        r = sim.robot
        r.cmd_vel(v, 0.0)
        sim.step(seconds)
        r.cmd_vel(0.0, 0.0)
        sim.step(0.5)
        odo = r.read_odometry()[-1]
        x, y, _ = sim.truth.robot_pose()
    true_d = math.hypot(x - world.start[0], y - world.start[1])
    return true_d, math.hypot(odo.x, odo.y), odo.yaw


def _config(noise):
    from sim.config import SimConfig

    return SimConfig(noise=noise)


def test_odometry_drift_matches_configured_statistics(tmp_path):
    world = box_world(tmp_path, robot={"start": {"x": 0.5, "y": 1.5, "yaw": 0.0}})
    # scale error only: odometry distance / true distance - 1 ~ N(0, linear_scale_sigma)
    sigma = 0.05
    nz = NoiseConfig(linear_scale_sigma=sigma, angular_scale_sigma=0.0, linear_noise=0.0, angular_noise=0.0,
                     angular_per_metre=0.0, scan_sigma=0.0, depth_scale=0.0, rgb_sigma=0.0)
    ratios = []
    for seed in range(16):
        true_d, odo_d, _ = _drive_straight(world, seed, nz, seconds=2.5)
        ratios.append(odo_d / true_d - 1.0)
    ratios = np.array(ratios)
    assert true_d > 1.0
    # sample std of 16 normals: within [0.6, 1.45] sigma with > 99% probability
    assert 0.6 * sigma < ratios.std(ddof=1) < 1.45 * sigma
    assert abs(ratios.mean()) < 3 * sigma / 4.0

    # random walk only: heading error after d metres ~ N(0, angular_per_metre^2 d)
    apm = 0.05
    nz2 = NoiseConfig(linear_scale_sigma=0.0, angular_scale_sigma=0.0, linear_noise=0.0, angular_noise=0.0,
                      angular_per_metre=apm, scan_sigma=0.0, depth_scale=0.0, rgb_sigma=0.0)
    yaws, dists = [], []
    for seed in range(16):
        true_d, _, yaw = _drive_straight(world, 100 + seed, nz2, seconds=2.5)
        yaws.append(yaw)
        dists.append(true_d)
    expected = apm * math.sqrt(np.mean(dists))
    assert 0.6 * expected < np.std(yaws, ddof=1) < 1.45 * expected
