"""Exploration points: coverage of the wall surfaces from <= 2.5 m, reachability, tour order;
the original (Harris/Delaunay) method for comparison."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.exploration import (ExplorationParams, coverage_points, order_tour, original_points,
                                    reachable_free, tour_coverage, verify_coverage, _look_headings)
from navigation.grid import OccupancyGrid
from robot_api.geometry import wrap_angle


#: the tours of these tests are checked by their looks alone: no credit for frames while driving
STANDING = ExplorationParams(drive_credit=False)

def l_room():
    """An L-shaped room 6 m x 5 m with a dividing wall (0.05 m cells)."""
    d = np.full((100, 120), 100, dtype=np.int8)
    d[2:-2, 2:-2] = 0
    d[2:50, 70:] = 100  # cut out the north-east block: an L
    d[60:62, 2:50] = 100  # an internal wall from the west
    return OccupancyGrid(d, 0.05, (0.0, 0.0, 0.0))


def test_coverage_tour_sees_every_wall_from_within_range():
    g = l_room()
    start = (1.0, 1.0)
    tour = coverage_points(g, start, STANDING)
    assert tour.coverage >= ExplorationParams().target_coverage - 0.01
    assert 2 <= len(tour.points) <= 20
    reach = reachable_free(g, start, radius=0.18 + ExplorationParams().clearance)
    for p in tour.points:  # every point reachable with clearance
        r, c = g.world_to_cell(p.x, p.y)
        assert reach[r, c]
        assert 1 <= len(p.headings) <= 7
    poses = np.array([(p.x, p.y, h) for p in tour.points for h in p.headings])
    assert tour_coverage(g, poses, start=start) >= 0.97  # the camera FOV, the face model
    check = verify_coverage(g, poses, start=start)  # the independent check
    assert check["walls"]["coverage"] >= 0.95 and check["wells"]["coverage"] >= 0.95


def test_a_single_look_sees_only_its_field_of_view():
    g = l_room()
    one = np.array([[1.5, 1.5, -math.pi / 2]])  # facing the south wall 1.4 m away
    full = np.array([[1.5, 1.5, k * math.pi / 3] for k in range(6)])
    a, b = tour_coverage(g, one, start=(1.5, 1.5)), tour_coverage(g, full, start=(1.5, 1.5))
    assert 0 < a < b < 0.9  # one point in one room cannot see the whole L


def test_look_headings_cover_all_bearings_within_the_fov():
    pts = np.array([[math.cos(a), math.sin(a)] for a in np.radians([0, 10, 50, 100, 200, 350])])
    heads = _look_headings(0.0, 0.0, pts, math.radians(60), math.radians(6))
    for a in np.radians([0, 10, 50, 100, 200, 350]):
        assert min(abs(wrap_angle(a - h)) for h in heads) <= math.radians(30)
    assert len(heads) <= 4


def test_tour_order_is_short_on_a_line():
    xs = np.array([0.0, 5.0, 1.0, 4.0, 2.0, 3.0])
    dist = np.abs(xs[:, None] - xs[None, :])
    order = order_tour(dist)
    assert order[0] == 0
    assert sorted(order) == list(range(6))
    assert sum(dist[a, b] for a, b in zip(order, order[1:])) == pytest.approx(5.0)


def test_original_method_runs_and_ours_is_shorter_for_more_coverage():
    g = l_room()
    ours = coverage_points(g, (1.0, 1.0), STANDING)
    orig = original_points(g, (1.0, 1.0))
    assert len(orig.points) > 0
    ours_poses = np.array([(p.x, p.y, h) for p in ours.points for h in p.headings])
    orig_poses = np.array([(p.x, p.y, h) for p in orig.points for h in p.headings])
    # ours stops at its target share (of what the candidates can see); the original spins everywhere
    assert tour_coverage(g, ours_poses, start=(1.0, 1.0)) >= ExplorationParams().target_coverage - 0.01
    assert len(ours_poses) < len(orig_poses) and ours.length < orig.length


@pytest.mark.parametrize("seed", [1, 4])
def test_generated_worlds_are_covered(tmp_path, seed):
    from sim.generator import generate_world
    from sim.world_file import load_world

    w = load_world(generate_world(seed, tmp_path))
    tour = coverage_points(w.grid, w.start[:2], STANDING)
    poses = np.array([(p.x, p.y, h) for p in tour.points for h in p.headings])
    assert tour_coverage(w.grid, poses, start=w.start[:2]) >= 0.98


def test_original_method_looks_all_around_with_the_camera():
    """The original spun in place at each point: its looks must cover 360 degrees with the 60
    degree camera (4 headings left 4 x 30 degrees unseen)."""
    import math

    def widest_gap(headings):
        hs = sorted(h % (2 * math.pi) for h in headings)
        return max([b - a for a, b in zip(hs, hs[1:])] + [hs[0] + 2 * math.pi - hs[-1]])

    g = l_room()
    p = ExplorationParams()
    orig = original_points(g, (1.0, 1.0), p)
    assert orig.points
    for q in orig.points:
        assert len(q.headings) >= math.ceil(2 * math.pi / p.fov) and widest_gap(q.headings) < p.fov
    four = original_points(g, (1.0, 1.0), p, headings=4)
    assert all(widest_gap(q.headings) > p.fov for q in four.points)


def test_every_patch_of_wall_is_seen_in_part_a_post_s_far_side_included(tmp_path):
    """The share rule alone (97 % of each detector's targets) leaves out what is costliest to see:
    on the --hard seed 2 arena that was the side of a round pillar Gargamel's face was on, and the
    mission failed with "gargamel not found" and 540 s left. With the patch rule every 0.3 m patch
    of one wall side gets a third of its seeable cells seen, by the tour's own looks and by the
    independent check of them."""
    from dataclasses import replace

    from navigation.exploration import seen_mask, wall_patches
    from sim.generator import HardParams, generate_world
    from sim.world_file import load_world

    w = load_world(generate_world(2, tmp_path, hard=HardParams()))
    start = tuple(w.start[:2])
    face = next(p for p in w.people if p.role == "gargamel")  # the test may read the world: it checks a plan

    def blind(params):
        tour = coverage_points(w.grid, start, params)
        t = tour.extra["targets"]
        poses = np.array([(q.x, q.y, h) for q in tour.points for h in q.headings])
        seen = seen_mask(w.grid, t, poses, params)
        if params.drive_credit:
            seen |= seen_mask(w.grid, t, tour.extra["frames"], params, fov=params.drive_fov, driving=True)
        patch = wall_patches(w.grid, t, 0.3)
        faces = (t.kind == 0) & t.seeable & (patch >= 0)
        have = np.bincount(patch[faces], minlength=patch.max() + 1)
        got = np.bincount(patch[faces & seen], minlength=patch.max() + 1)
        near = np.hypot(t.xy[:, 0] - face.at[0], t.xy[:, 1] - face.at[1]) < 0.35
        return int(((have >= 2) & (got == 0)).sum()), int((faces & near & seen).sum()), tour, poses

    without, at_face0, _, _ = blind(replace(STANDING, patch_share=0.0))
    with_rule, at_face, tour, poses = blind(STANDING)
    assert without >= 1 and at_face0 <= 1  # the pillar's side: one of its 5 cells seen
    assert with_rule == 0 and at_face >= 5  # a post: every seeable cell of its sides
    check = verify_coverage(w.grid, poses, start=start)
    assert check["walls"]["coverage"] >= 0.97
