"""Lost localization on synthetic scans with known answers: the scan-to-map agreement statistic
(matching, an unmapped box, kidnapped), the detector's consecutive-scan rule, and the particle
filter's recovery (augmented MCL with global particles) re-converging after a kidnap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.grid import OCCUPIED, OccupancyGrid
from navigation.localization import ParticleFilter
from navigation.lost import LostDetector, LostParams, ScanMatch, scan_match
from robot_api.geometry import wrap_angle

ANGLES = -math.pi + 2 * math.pi * np.arange(360) / 360


def room(cols=80, rows=50, res=0.05):
    """A 4 m x 2.5 m room with an L-shaped pillar that breaks its symmetry."""
    data = np.zeros((rows, cols), dtype=np.int8)
    data[:2, :] = data[-2:, :] = data[:, :2] = data[:, -2:] = OCCUPIED
    data[12:30, 50:53] = OCCUPIED
    data[27:30, 53:62] = OCCUPIED
    return OccupancyGrid(data, res, (0.0, 0.0, 0.0))


def cast(grid, pose, angles, *, box=None, max_range=8.0, step=0.002):
    """Independent ray cast (all beams marched together); ``box`` (x0, y0, x1, y1) is an unmapped obstacle."""
    d = np.arange(0.0, max_range, step)
    a = pose[2] + np.asarray(angles)[:, None]
    x, y = pose[0] + d * np.cos(a), pose[1] + d * np.sin(a)
    r, c = grid.world_to_cell(x, y)
    inside = grid.in_bounds(r, c)
    blocked = ~inside
    blocked[inside] = grid.data[r[inside], c[inside]] == OCCUPIED
    if box is not None:
        blocked |= (x >= box[0]) & (x <= box[2]) & (y >= box[1]) & (y <= box[3])
    return np.where(blocked.any(axis=1), d[blocked.argmax(axis=1)], np.inf)


def score(pf, grid, pose, ranges):
    return scan_match(pf.field, grid.occupied, pose, ranges, ANGLES, range_min=0.12, range_max=8.0, max_beams=360)


TRUTH = (1.0, 0.8, 0.3)


def test_readings_below_range_min_are_left_out_as_the_clamped_ones_were():
    """A -inf reading (REP 117: closer than range_min) counts as no beam at all, for the lost
    detector's scan match and the particle filter's update alike, exactly as the reading clamped
    to range_min did."""
    g = room()
    ranges = cast(g, TRUTH, ANGLES) + np.random.default_rng(1).normal(0.0, 0.01, 360)
    close = np.zeros(360, dtype=bool)
    close[::7] = True
    scans = {how: np.where(close, v, ranges) for how, v in (("-inf", -np.inf), ("clamped", 0.12))}
    pf = ParticleFilter(g, np.random.default_rng(0))
    matches = {how: score(pf, g, TRUTH, r) for how, r in scans.items()}
    assert matches["-inf"] == matches["clamped"] and matches["-inf"].beams == 360 - close.sum()
    states = {}
    for how, r in scans.items():
        f = ParticleFilter(g, np.random.default_rng(5))
        f.initialise(TRUTH, sigma_xy=0.1, sigma_yaw=0.1)
        assert f.update(r, ANGLES, range_max=8.0, range_min=0.12, force=True)
        states[how] = (f.particles.copy(), f.weights.copy())
    assert np.array_equal(states["-inf"][0], states["clamped"][0])
    assert np.array_equal(states["-inf"][1], states["clamped"][1])


def test_a_scan_from_the_true_pose_agrees_with_the_map():
    g = room()
    pf = ParticleFilter(g, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    m = score(pf, g, TRUTH, cast(g, TRUTH, ANGLES) + rng.normal(0.0, 0.01, 360))
    assert m.beams == 360
    assert m.agree_fraction == 1.0 and m.through == 0
    # a small pose error (2 cm, 1 degree) changes little
    m = score(pf, g, (1.02, 0.79, 0.3 + math.radians(1)), cast(g, TRUTH, ANGLES))
    assert m.agree_fraction > 0.95 and m.through == 0


def test_an_unmapped_box_lowers_the_agreement_by_what_it_hides_and_no_beam_goes_through_a_wall():
    g = room()
    pf = ParticleFilter(g, np.random.default_rng(0))
    box = (1.6, 0.5, 1.9, 1.1)  # 0.3 m x 0.6 m, 0.6 m in front of the robot
    r = cast(g, TRUTH, ANGLES, box=box)
    hidden = np.count_nonzero(r < cast(g, TRUTH, ANGLES) - 0.05)
    m = score(pf, g, TRUTH, r)
    assert 30 < hidden < 100
    assert m.agree == pytest.approx(360 - hidden, abs=3)
    assert m.through == 0


@pytest.mark.parametrize("offset", [(1.0, 0.0, 60.0), (0.0, 0.8, -60.0), (-0.5, 0.5, 90.0)])
def test_a_kidnapped_robot_s_scan_disagrees(offset):
    g = room()
    pf = ParticleFilter(g, np.random.default_rng(0))
    true = (TRUTH[0] + offset[0], TRUTH[1] + offset[1], TRUTH[2] + math.radians(offset[2]))
    m = score(pf, g, TRUTH, cast(g, true, ANGLES))  # scored from where the robot believes it is
    assert m.agree_fraction < 0.3
    assert m.through_fraction > 0.1


def test_the_detector_fires_after_consecutive_low_scans_only():
    g = room()
    pf = ParticleFilter(g, np.random.default_rng(0))
    det = LostDetector(pf.field, g.occupied, LostParams(min_agree=0.5, scans=3))
    good, bad, empty = ScanMatch(100, 90, 0), ScanMatch(100, 20, 30), ScanMatch(0, 0, 0)
    assert [det.update(m) for m in (good, bad, bad, good, bad, empty, bad)] == [False] * 7  # a good scan resets
    assert det.update(bad)  # the third bad one in a row (an empty scan is no evidence)
    text = det.trigger()
    assert "from 90%" in text and "to 20%" in text and "50%" in text and "3 scans" in text and "30% through" in text
    det.reset()
    assert not det.update(bad)
    with pytest.raises(ValueError, match="min_agree"):
        LostParams(min_agree=1.5)


def test_start_recovery_spreads_the_particles_and_turns_the_recovery_on():
    g = room()
    pf = ParticleFilter(g, np.random.default_rng(0))
    pf.initialise(TRUTH, sigma_xy=0.01, sigma_yaw=0.01)
    pf._w_slow, pf._w_fast = 0.5, 0.4
    pf.recovery = False
    pf.start_recovery((2.0, 1.2, 0.0), sigma_xy=0.05, sigma_yaw=0.5, global_fraction=0.5, n=4000)
    assert pf.recovery and len(pf.particles) == 4000
    near = np.hypot(pf.particles[:, 0] - 2.0, pf.particles[:, 1] - 1.2) < 0.3
    # the Gaussian half, and of the uniform half the 3 % of the free space within 0.3 m
    assert near.mean() == pytest.approx(0.5 + 0.5 * math.pi * 0.3 ** 2 / (g.free.sum() * 0.05 ** 2), abs=0.02)
    far = pf.particles[~near]
    assert np.ptp(far[:, 0]) > 3.5 and np.ptp(far[:, 1]) > 2.0 and np.ptp(far[:, 2]) > 6.0  # all over the room
    assert pf._in_free(pf.particles).all()
    assert (pf._w_slow, pf._w_fast) == (0.5, 0.4)  # the long-term likelihood is kept


def turn_in_place(pf, g, truth, odom, rng, steps, step=0.2):
    for _ in range(steps):
        truth[2] += step
        odom[2] += step
        pf.predict(odom.copy())
        pf.update(cast(g, truth, ANGLES[::4]) + rng.normal(0, 0.01, 90), ANGLES[::4], range_max=8.0)


def test_the_filter_re_converges_after_a_kidnap_of_a_metre_and_sixty_degrees():
    g = room()
    rng = np.random.default_rng(2)
    pf = ParticleFilter(g, rng)
    truth = np.array(TRUTH)
    pf.initialise(tuple(truth), sigma_xy=0.1, sigma_yaw=0.1)
    odom = np.zeros(3)
    pf.predict(odom)
    turn_in_place(pf, g, truth, odom, rng, 10)
    assert math.hypot(*(np.array(pf.estimate()[:2]) - truth[:2])) < 0.03
    pf.recovery = False  # localized: no random particles
    truth += (1.0, 0.0, math.radians(60))  # kidnapped: odometry saw nothing
    before = pf.estimate()
    pf.start_recovery(before)
    turn_in_place(pf, g, truth, odom, rng, 40)
    x, y, yaw = pf.estimate()
    assert math.hypot(x - truth[0], y - truth[1]) < 0.03
    assert abs(wrap_angle(yaw - truth[2])) < math.radians(2)
    assert pf.converged(xy=0.05, yaw=math.radians(3))
