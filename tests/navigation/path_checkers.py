"""Independent path checkers for the planner tests (no planner code used)."""

from __future__ import annotations

import math

import numpy as np

from navigation.costmap import INSCRIBED


def cells_along(grid, p, q, step_px=0.05):
    """Cells (row, col) of points sampled every ``step_px`` pixels on the segment p-q (world)."""
    n = max(1, int(math.ceil(math.hypot(q[0] - p[0], q[1] - p[1]) / grid.resolution / step_px)))
    t = np.linspace(0.0, 1.0, n + 1)
    xs = p[0] + t * (q[0] - p[0])
    ys = p[1] + t * (q[1] - p[1])
    return grid.world_to_cell(xs, ys)


def assert_path_clear(costmap, poses):
    """Every pose and every sampled point between successive poses is below INSCRIBED."""
    grid = costmap.grid
    for a, b in zip(poses[:-1], poses[1:]):
        r, c = cells_along(grid, a, b)
        assert grid.in_bounds(r, c).all()
        bad = costmap.cost[r, c] >= INSCRIBED
        assert not bad.any(), f"segment {a} -> {b} crosses a lethal or inscribed cell"


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def primitive_of(a, b, *, step_m, headings, tol=1e-6):
    """Name of the primitive ('F', 'L', 'R') taking pose a to pose b, or None."""
    dth = 2 * math.pi / headings
    radius = step_m / dth
    chord = 2 * radius * math.sin(dth / 2)
    dx, dy = b[0] - a[0], b[1] - a[1]
    # displacement in a's frame
    fx = math.cos(a[2]) * dx + math.sin(a[2]) * dy
    fy = -math.sin(a[2]) * dx + math.cos(a[2]) * dy
    dyaw = wrap(b[2] - a[2])
    expected = {
        "F": (step_m, 0.0, 0.0),
        "L": (chord * math.cos(dth / 2), chord * math.sin(dth / 2), dth),
        "R": (chord * math.cos(dth / 2), -chord * math.sin(dth / 2), -dth),
    }
    for name, (ex, ey, eyaw) in expected.items():
        if abs(fx - ex) < tol and abs(fy - ey) < tol and abs(wrap(dyaw - eyaw)) < tol:
            return name
    return None
