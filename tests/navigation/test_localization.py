"""The particle filter: likelihood field, motion model, resampling on synthetic inputs with known
answers; convergence and tracking in the simulator against ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.grid import OccupancyGrid
from navigation.localization import LikelihoodField, ParticleFilter, ParticleFilterParams
from simworlds import box_world
from robot_api.geometry import wrap_angle


def room(cols=60, rows=40, res=0.05):
    data = np.zeros((rows, cols), dtype=np.int8)
    data[:2, :] = data[-2:, :] = data[:, :2] = data[:, -2:] = 100
    data[10:20, 30:32] = 100  # a pillar breaks the symmetry
    return OccupancyGrid(data, res, (0.0, 0.0, 0.0))


def cast(grid, pose, angles, max_range=8.0, step=0.002):
    """Independent ray cast on the grid (all beams marched together), for synthetic scans."""
    d = np.arange(0.0, max_range, step)
    a = pose[2] + np.asarray(angles)[:, None]
    r, c = grid.world_to_cell(pose[0] + d * np.cos(a), pose[1] + d * np.sin(a))
    inside = grid.in_bounds(r, c)
    blocked = ~inside
    blocked[inside] = grid.data[r[inside], c[inside]] != 0
    first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(d) - 1)
    return d[first]


def test_likelihood_field_peaks_on_wall_surfaces():
    g = room()
    f = LikelihoodField(g, sigma_hit=0.05, z_hit=0.95, z_rand=0.05, max_dist=2.0, range_max=8.0)
    k = f.upsample
    # along a row through free space: the sub-cell just inside the west wall's surface (x = 0.1) is a hit
    row = (40 - 20) * k
    xs = (np.arange(f.p.shape[1]) + 0.5) * f.resolution
    d = f.distance[row]
    assert d[np.argmin(np.abs(xs - (0.1 - f.resolution / 2)))] == 0.0  # last wall sub-cell
    assert d[np.argmin(np.abs(xs - (0.1 + f.resolution / 2)))] == pytest.approx(f.resolution / 2)  # first free
    assert d[np.argmin(np.abs(xs - 0.6))] == pytest.approx(0.5, abs=f.resolution)
    assert f.p[row].max() == pytest.approx(0.95 + 0.05 / 8.0)
    assert f.p[row, np.argmin(np.abs(xs - 0.6))] == pytest.approx(0.05 / 8.0, rel=1e-3)


def test_motion_model_without_noise_moves_particles_exactly():
    g = room()
    p = ParticleFilterParams(alpha1=0, alpha2=0, alpha3=0, alpha4=0)
    pf = ParticleFilter(g, np.random.default_rng(0), p)
    pf.initialise((1.0, 1.0, 0.3), sigma_xy=0.01, sigma_yaw=0.01, n=100)
    before = pf.particles.copy()
    pf.predict((0.0, 0.0, 0.0))
    pf.predict((0.5, 0.2, 0.4))  # odom: forward-left and a turn
    dx = pf.particles[:, :2] - before[:, :2]
    # each particle moved by the odometry step rotated into its own heading
    rot1 = math.atan2(0.2, 0.5)
    expect = np.column_stack([np.hypot(0.5, 0.2) * np.cos(before[:, 2] + rot1), np.hypot(0.5, 0.2) * np.sin(before[:, 2] + rot1)])
    assert np.allclose(dx, expect, atol=1e-12)
    assert np.allclose(np.remainder(pf.particles[:, 2] - before[:, 2] - 0.4 + np.pi, 2 * np.pi) - np.pi, 0, atol=1e-12)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_creeping_in_short_steps_moves_the_particles_the_same_way(direction):
    # 50 steps of 8 mm (below the 1 cm where the step's own direction is ignored), forwards or
    # backwards along the heading: the particles follow the sign of the motion
    g = room()
    p = ParticleFilterParams(alpha1=0, alpha2=0, alpha3=0, alpha4=0)
    pf = ParticleFilter(g, np.random.default_rng(0), p)
    yaw = 0.7
    pf.initialise((1.5, 1.0, yaw), sigma_xy=0.0, sigma_yaw=0.0, n=10)
    pf.predict((0.0, 0.0, 0.0))
    for k in range(1, 51):
        pf.predict((direction * 0.008 * k, 0.0, 0.0))  # odometry frame: along its x axis
    moved = pf.particles[:, :2] - np.array([1.5, 1.0])
    assert np.allclose(moved, direction * 0.4 * np.array([math.cos(yaw), math.sin(yaw)]), atol=1e-9)


def test_motion_noise_grows_with_motion():
    g = room()
    pf = ParticleFilter(g, np.random.default_rng(1))
    pf.initialise((1.5, 1.0, 0.0), sigma_xy=1e-6, sigma_yaw=1e-6, n=2000)
    pf.predict((0, 0, 0))
    pf.predict((0.5, 0, 0))
    s1 = pf.particles[:, 0].std()
    pf.predict((1.0, 0, 0))
    s2 = pf.particles[:, 0].std()
    assert 0 < s1 < s2
    assert s1 == pytest.approx(math.sqrt(pf.params.alpha3) * 0.5, rel=0.15)


def test_converges_on_synthetic_scans_from_a_wrong_guess():
    g = room()
    angles = -math.pi + 2 * math.pi * np.arange(90) / 90
    rng = np.random.default_rng(2)
    pf = ParticleFilter(g, rng)
    truth = np.array([1.2, 0.7, 0.4])
    pf.initialise((truth[0] + 0.3, truth[1] - 0.2, truth[2] + math.radians(15)))
    odom = np.zeros(3)
    pf.predict(odom)
    for _ in range(30):  # turn in place, 0.2 rad a step, with exact odometry
        truth[2] += 0.2
        odom[2] += 0.2
        pf.predict(odom.copy())
        noisy = cast(g, truth, angles) + rng.normal(0, 0.01, len(angles))
        pf.update(noisy, angles, range_max=8.0)
    x, y, yaw = pf.estimate()
    assert math.hypot(x - truth[0], y - truth[1]) < 0.02
    assert abs(wrap_angle(yaw - truth[2])) < math.radians(1.5)
    assert pf.converged(xy=0.05, yaw=math.radians(3))
    assert pf.params.min_particles <= len(pf.particles) < pf.params.max_particles  # KLD shrank the set


def test_update_is_skipped_without_motion_unless_forced():
    g = room()
    pf = ParticleFilter(g, np.random.default_rng(3))
    pf.initialise((1.0, 1.0, 0.0))
    angles = np.linspace(-math.pi, math.pi, 60, endpoint=False)
    r = cast(g, (1.0, 1.0, 0.0), angles)
    pf.predict((0, 0, 0))
    assert pf.update(r, angles, range_max=8.0)  # the first update always runs
    assert not pf.update(r, angles, range_max=8.0)  # no motion since
    assert pf.update(r, angles, range_max=8.0, force=True)
    pf.predict((0.1, 0, 0))
    assert pf.update(r, angles, range_max=8.0)
    assert not pf.update(np.full(60, np.inf), angles, range_max=8.0, force=True)  # nothing to score


# ------------------------------------------------------------------------------ in the simulator


def run_spin(world, guess, seed):
    from sim.simulator import Simulation

    with Simulation(world, seed=seed, noise="default") as sim:
        r = sim.robot
        pf = ParticleFilter(world.grid, np.random.default_rng(seed))
        pf.initialise(guess)
        r.cmd_vel(0.0, 0.8)
        while sim.time < 2 * math.pi / 0.8 + 0.5:
            sim.step(0.1)
            pf.predict(r.read_odometry()[-1].pose)
            for s in r.read_scans():
                pf.update_scan(s)
        r.cmd_vel(0.0, 0.0)
        sim.step(0.5)
        pf.predict(r.read_odometry()[-1].pose)
        for _ in range(3):  # settle at standstill
            sim.step(0.1)
            s = r.read_scans()[-1]
            pf.update_scan(s, force=True)
        est, true = pf.estimate(), sim.truth.robot_pose()
    return math.hypot(est[0] - true[0], est[1] - true[1]), abs(math.degrees(wrap_angle(est[2] - true[2])))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_localization_spin_recovers_a_guess_half_a_metre_and_twenty_degrees_off(tmp_path, seed):
    from sim.generator import generate_world
    from sim.world_file import load_world

    world = load_world(generate_world(seed, tmp_path))
    x, y, yaw = world.start
    ang = 2.0 * seed  # the offset's direction varies with the seed
    guess = (x + 0.5 * math.cos(ang), y + 0.5 * math.sin(ang), yaw + math.radians(20))
    err_xy, err_yaw = run_spin(world, guess, seed)
    assert err_xy <= 0.05
    assert err_yaw <= 3.0


def test_tracks_within_ten_centimetres_while_driving(tmp_path):
    """30 m of driving in circles with the default odometry drift (the 50 m figure is in the bench)."""
    from sim._bullet import pb
    from sim.simulator import Simulation

    world = box_world(tmp_path)
    with Simulation(world, seed=5, noise="default") as sim:
        r = sim.robot
        pb.resetBasePositionAndOrientation(r._body, (1.2, 0.8, r._z0), pb.getQuaternionFromEuler((0, 0, 0)),
                                           physicsClientId=sim.client)
        pf = ParticleFilter(world.grid, np.random.default_rng(5))
        pf.initialise((1.25, 0.75, 0.05), sigma_xy=0.1, sigma_yaw=0.1)
        worst = 0.0
        odo_worst = 0.0
        r.cmd_vel(0.5, 0.5 / 0.7)  # a circle of radius 0.7 m around (1.2, 1.5)
        first = None
        while sim.truth.distance < 30.0:
            sim.step(0.1)
            o = r.read_odometry()[-1]
            pf.predict(o.pose)
            for s in r.read_scans():
                pf.update_scan(s)
            if sim.time > 3.0:  # after the first few updates
                est, true = pf.estimate(), sim.truth.robot_pose()
                worst = max(worst, math.hypot(est[0] - true[0], est[1] - true[1]))
                if first is None:
                    first = (true, o.pose)
        assert sim.truth.contacts == 0
        # odometry alone has drifted much further than the filter's worst error
        true = sim.truth.robot_pose()
        (t0, o0) = first
        c, s_ = math.cos(t0[2] - o0[2]), math.sin(t0[2] - o0[2])
        ox = t0[0] + c * (o.pose[0] - o0[0]) - s_ * (o.pose[1] - o0[1])
        oy = t0[1] + s_ * (o.pose[0] - o0[0]) + c * (o.pose[1] - o0[1])
        odo_err = math.hypot(ox - true[0], oy - true[1])
    assert worst <= 0.10
    assert odo_err > 2 * worst
