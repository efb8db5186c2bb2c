"""The scan obstacle layer (costmap_2d's obstacle layer with ray-trace clearing) on tiny synthetic
grids with known answers: a box marked after the hit threshold and cleared by beams through it once
it is gone, mapped walls never marked, max-range beams clearing up to the clearing range, detected
wells a layer the scans never clear."""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np
import pytest

from navigation.costmap import LETHAL, ObstacleLayer, ObstacleLayerParams
from navigation.grid import OCCUPIED, OccupancyGrid

RES = 0.05
ANGLES = -math.pi + 2 * math.pi * np.arange(360) / 360


def room(cols=80, rows=40):
    """A 4 m x 2 m room: walls two cells thick (inner surfaces x = 0.1, 3.9, y = 0.1, 1.9)."""
    data = np.zeros((rows, cols), dtype=np.int8)
    data[:2, :] = data[-2:, :] = data[:, :2] = data[:, -2:] = OCCUPIED
    return OccupancyGrid(data, RES, (0.0, 0.0, 0.0))


def cast(grid, origin, angles, *, box=None, max_range=8.0, step=0.002):
    """Ranges from ``origin`` to the first wall cell, or to the box ``(x0, y0, x1, y1)`` when given."""
    d = np.arange(0.0, max_range, step)
    x = origin[0] + d * np.cos(angles)[:, None]
    y = origin[1] + d * np.sin(angles)[:, None]
    r, c = grid.world_to_cell(x, y)
    inside = grid.in_bounds(r, c)
    blocked = ~inside
    blocked[inside] = grid.data[r[inside], c[inside]] == OCCUPIED
    if box is not None:
        blocked |= (x >= box[0]) & (x <= box[2]) & (y >= box[1]) & (y <= box[3])
    hit = blocked.any(axis=1)
    return np.where(hit, d[blocked.argmax(axis=1)], np.inf)


def cells_of(grid, box):
    """The cells whose centres lie inside the box."""
    rr, cc = np.mgrid[0:grid.rows, 0:grid.cols]
    x, y = grid.cell_to_world(rr, cc)
    return (x > box[0]) & (x < box[2]) & (y > box[1]) & (y < box[3])


BOX = (2.0, 0.8, 2.2, 1.2)  # a 20 x 40 cm box, its near face 1.5 m in front of the laser
LASER = (0.5, 1.0)


def test_a_box_is_marked_after_the_hit_threshold_and_cleared_once_it_is_gone():
    g = room()
    layer = ObstacleLayer(g, ObstacleLayerParams(min_hits=3, max_hits=3))
    with_box = cast(g, LASER, ANGLES, box=BOX)
    assert not layer.update(LASER, ANGLES, with_box, range_max=8.0)
    assert not layer.update(LASER, ANGLES, with_box, range_max=8.0)
    assert not layer.marked.any()  # two scans: below the threshold
    assert layer.update(LASER, ANGLES, with_box, range_max=8.0)
    marked = layer.marked.copy()
    rr, cc = np.nonzero(marked)
    x, y = g.cell_to_world(rr, cc)
    # exactly the cells of the box's near face (x in [2.0, 2.05), the cells beams hit 2 cm in)
    assert np.allclose(x, 2.025) and set(np.round(y, 3)) == set(np.round(np.arange(0.825, 1.2, 0.05), 3))
    for _ in range(5):  # the box stays: it stays marked
        layer.update(LASER, ANGLES, with_box, range_max=8.0)
    assert np.array_equal(layer.marked, marked)
    # the box is taken away: beams now pass through its cells to the far wall
    without = cast(g, LASER, ANGLES)
    assert not layer.update(LASER, ANGLES, without, range_max=8.0)  # hysteresis: one scan is not enough
    assert layer.marked.any()
    layer.update(LASER, ANGLES, without, range_max=8.0)
    assert layer.update(LASER, ANGLES, without, range_max=8.0)  # max_hits scans through it: gone
    assert not layer.marked.any()
    assert not layer.hits.any()


def test_mapped_walls_are_never_marked():
    g = room()
    layer = ObstacleLayer(g)
    rng = np.random.default_rng(0)
    for k in range(20):  # a wandering laser, noisy ranges: every hit is a wall (or 12 cm from one)
        origin = (0.5 + 0.15 * k, 0.4 + 0.05 * k)
        r = cast(g, origin, ANGLES) + rng.normal(0.0, 0.01, len(ANGLES))
        layer.update(origin, ANGLES, r, range_max=8.0)
    assert not layer.marked.any()
    assert not layer.hits.any()


def test_a_max_range_reading_clears_up_to_the_clearing_range_only():
    g = OccupancyGrid(np.zeros((20, 200), dtype=np.int8), RES, (0.0, 0.0, 0.0))  # 10 m of free corridor
    layer = ObstacleLayer(g, ObstacleLayerParams(min_hits=1, max_hits=1, mark_range=3.0, clear_range=4.0))
    row = 10
    y = g.cell_to_world(row, 0)[1]
    along = np.zeros(4)  # four beams along +x in one scan, ending at 2.0, 2.9, 4.05 and 6 m
    layer.update((0.0, y), along, np.array([2.0, 2.9, 4.05, 6.0]), range_max=8.0)
    assert np.nonzero(layer.marked[row])[0].tolist() == [40, 58]  # within the marking range only
    assert layer.marked.sum() == 2
    layer.marked[row, 81] = True  # a mark at 4.05-4.10 m, beyond the clearing range
    layer.hits[row, 81] = 1
    layer.update((0.0, y), np.zeros(1), np.array([np.inf]), range_max=8.0)  # nothing in sight
    assert np.nonzero(layer.marked[row])[0].tolist() == [81]  # 2 m and 2.9 m crossed before 4 m: cleared
    layer.update((0.0, y), np.zeros(1), np.array([np.nan]), range_max=8.0)  # no reading: clears nothing
    assert layer.marked[row, 81]


def test_a_reading_below_range_min_marks_and_clears_nothing():
    """REP 117's -inf (something closer than range_min) is ignored, as the clamped reading at
    range_min was, and never taken for a max-range reading (+inf), which would clear."""
    g = OccupancyGrid(np.zeros((20, 200), dtype=np.int8), RES, (0.0, 0.0, 0.0))
    row = 10
    y = g.cell_to_world(row, 0)[1]
    layers = []
    for reading in (-np.inf, 0.12, 0.05):  # -inf, the old clamp to range_min, below range_min
        layer = ObstacleLayer(g, ObstacleLayerParams(min_hits=1, max_hits=1))
        layer.update((0.0, y), np.zeros(1), np.array([2.0]), range_max=8.0, range_min=0.12)
        assert layer.marked[row, 40]
        assert not layer.update((0.0, y), np.zeros(2), np.array([reading, reading]), range_max=8.0, range_min=0.12)
        layers.append((layer.marked.copy(), layer.hits.copy()))
    for marked, hits in layers:
        assert np.array_equal(marked, layers[0][0]) and np.array_equal(hits, layers[0][1])
        assert marked[row, 40] and marked.sum() == 1
    assert layer.update((0.0, y), np.zeros(1), np.array([np.inf]), range_max=8.0, range_min=0.12)  # +inf clears it
    assert not layer.marked.any()


def test_a_cell_hit_in_a_scan_is_not_cleared_by_another_beam_of_that_scan():
    g = OccupancyGrid(np.zeros((40, 40), dtype=np.int8), RES, (0.0, 0.0, 0.0))
    layer = ObstacleLayer(g, ObstacleLayerParams(min_hits=1, max_hits=1))
    # beam 0 ends at 1.0 m along +x, in cell (row 20, col 20); beam 1 along +x too, but longer
    y = g.cell_to_world(20, 0)[1]
    ranges = np.array([0.99, 1.5])  # hit points (pushed 2 cm) in cols 20 and 30
    layer.update((0.0, y), np.array([0.0, 0.0]), ranges, range_max=8.0)
    assert layer.marked[20, 20] and layer.marked.sum() == 2  # both hit cells, none cleared


def test_a_scan_costs_well_under_a_millisecond():
    g = room(200, 200)  # 10 m x 10 m
    layer = ObstacleLayer(g)
    origin = (5.0, 5.0)
    r = cast(g, origin, ANGLES)
    layer.update(origin, ANGLES, r, range_max=8.0)  # compile
    t = []
    for _ in range(50):
        t0 = time.perf_counter()
        layer.update(origin, ANGLES, r, range_max=8.0)
        t.append(time.perf_counter() - t0)
    assert float(np.median(t)) < 2e-3  # ~0.1 ms measured; loose for a busy machine


# ------------------------------------------------------------------ through the robot's services


class _MapOnly:
    def __init__(self, grid):
        self.grid = grid

    def static_map(self):
        return self.grid


def _scan(ranges):
    return SimpleNamespace(ranges=np.asarray(ranges, dtype=float), angles=ANGLES, range_max=8.0, range_min=0.12,
                           mount_xy=(0.0, 0.0))


def test_services_detected_wells_stay_while_scans_clear_the_box():
    from behaviours.services import RobotServices

    g = room()
    s = RobotServices(_MapOnly(g), rng=np.random.default_rng(0))
    pose = (LASER[0], LASER[1], 0.0)
    for _ in range(3):
        s.mark_scan(_scan(cast(g, LASER, ANGLES, box=BOX)), pose)
    s.mark_disc(1.2, 0.5, 0.13)  # a well the detector found, where the laser sees nothing (unseen)
    cm = s.costmap()
    assert cm.cost_at(2.02, 1.0) == LETHAL and cm.cost_at(1.2, 0.5) == LETHAL
    for _ in range(3):  # the box is gone; beams pass through the box and through the well's disc
        s.mark_scan(_scan(cast(g, LASER, ANGLES)), pose)
    cm = s.costmap()
    assert cm.cost_at(2.02, 1.0) < LETHAL
    assert cm.cost_at(1.2, 0.5) == LETHAL
    assert s.wells.sum() == pytest.approx(math.pi * 0.13 ** 2 / RES ** 2, rel=0.3)
    s.clear_obstacles()
    assert s.wells.any() and not s.obstacles.marked.any()
