"""Wall geometry on the static map: the nearest wall cell, wall normals on synthetic and real maps
(straight, rotated, pillars, a SLAM map against the simulator's own wall mounts), approach poses."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from navigation.grid import OccupancyGrid
from perception.walls import approach_pose, nearest_wall_cell, wall_normal

MAPS = Path(__file__).resolve().parents[2].parent / "shared" / "maps"


def angle_deg(a, b):
    return math.degrees(math.acos(np.clip(np.dot(a, b) / (np.hypot(*a) * np.hypot(*b)), -1.0, 1.0)))


def grid_with(draw, size=60, res=0.05):
    img = np.zeros((size, size), np.uint8)
    draw(img)
    data = np.where(img > 0, 100, 0).astype(np.int8)
    return OccupancyGrid(data, res, (0.0, 0.0, 0.0))


def test_bfs_finds_the_nearest_wall_cell_within_reach():
    occ = np.zeros((20, 20), bool)
    occ[:, 15:] = True
    assert nearest_wall_cell(occ, (10, 11), max_cells=5) == (10, 15)
    assert nearest_wall_cell(occ, (10, 5), max_cells=5) is None
    assert nearest_wall_cell(occ, (10, 16), max_cells=5) == (10, 16)


def test_straight_wall_normal_points_to_the_robot():
    g = grid_with(lambda im: im.__setitem__((slice(None), slice(40, 43)), 1))  # wall at x = 2.0 m
    for side, want in (((0.5, 1.5), (-1.0, 0.0)),):
        est = wall_normal(g, 1.98, 1.5, side)
        assert est is not None and angle_deg(est.normal, want) < 1.0
    approach = approach_pose((1.98, 1.5), est.normal, distance=0.5)
    assert approach == pytest.approx((1.48, 1.5, 0.0), abs=1e-9)


@pytest.mark.parametrize("deg", [12.0, 33.0, 57.0, 78.0])
def test_rotated_wall_normal(deg):
    a = math.radians(deg)
    res, size = 0.05, 80
    c = size / 2
    d = np.array([math.cos(a), math.sin(a)])  # wall direction in the world (x right, y up)
    p0, p1 = (c - 40 * d[0], c + 40 * d[1]), (c + 40 * d[0], c - 40 * d[1])  # image (col, row): rows flip y
    g = grid_with(lambda im: cv2.line(im, (int(round(p0[0])), int(round(p0[1]))), (int(round(p1[0])), int(round(p1[1]))), 1, 2),
                  size=size, res=res)
    centre = np.array(g.cell_to_world(size // 2, size // 2))
    n_true = np.array([-d[1], d[0]])
    robot = centre + 1.0 * n_true
    est = wall_normal(g, *(centre + 0.03 * n_true), robot)
    assert est is not None
    assert angle_deg(est.normal, n_true) < 3.0


def test_pillar_normal_is_radial():
    g = grid_with(lambda im: cv2.circle(im, (30, 30), 3, 1, -1))
    cx, cy = g.cell_to_world(30, 30)
    for ang in (0.3, 2.0, -2.5):
        n = np.array([math.cos(ang), math.sin(ang)])
        x, y = cx + 0.2 * n[0], cy + 0.2 * n[1]
        est = wall_normal(g, x, y, (cx + 1.5 * n[0], cy + 1.5 * n[1]))
        assert est.method == "pillar" and angle_deg(est.normal, n) < 10.0


@pytest.mark.skipif(not (MAPS / "turtlebot3_world.yaml").exists(), reason="shared maps not present")
def test_real_slam_map_walls_get_correct_normals():
    from sim.placement import WallField, wall_mount  # ground truth: where the simulator hangs faces

    g = OccupancyGrid.from_map_server(MAPS / "turtlebot3_world.yaml")
    field = WallField.from_grid(g)
    rng = np.random.default_rng(0)
    free = np.argwhere(g.free & (field.dist > 1.5) & (field.dist < 4))
    errs = []
    for k in rng.choice(len(free), 150, replace=False):
        m = wall_mount(g, g.cell_to_world(*free[k]), field)
        x, y = m.x + rng.normal(0, 0.02), m.y + rng.normal(0, 0.02)  # a noisy face position
        est = wall_normal(g, x, y, (m.x + 1.0 * m.nx, m.y + 1.0 * m.ny))
        errs.append(180.0 if est is None else angle_deg(est.normal, (m.nx, m.ny)))
    errs = np.array(errs)
    assert np.median(errs) <= 5.0  # issue 3's acceptance figure
    assert np.percentile(errs, 75) <= 15.0  # the tail is round pillars (see the report)
