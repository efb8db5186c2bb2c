"""Inflated costmaps in the style of ROS costmap_2d's inflation layer.

A :class:`Costmap` holds one uint8 cost per cell of an :class:`~navigation.grid.OccupancyGrid`,
in the same ``(row, col)`` order (row 0 is the largest y):

* ``NO_INFORMATION`` (255) on unknown cells (-1) when ``track_unknown_space`` (the default),
* ``LETHAL`` (254) on occupied cells,
* ``INSCRIBED`` (253) where the distance to the nearest lethal cell is at most the inscribed
  radius (the robot's footprint would touch the obstacle),
* ``int((253 - 1) * exp(-cost_scaling_factor * (d - inscribed_radius)))`` out to
  ``inflation_radius``,
* 0 beyond.

Distances ``d`` are Euclidean, in metres, between cell centres (costmap_2d's cell distance),
computed with ``scipy.ndimage.distance_transform_edt``, to the nearest occupied (lethal) cell:
as costmap_2d's inflation layer, only lethal cells are inflated, never unknown ones. Unknown cells
are still not traversable (their cost is above ``INSCRIBED``): planners neither cross them nor
end on them (Nav2's ``allow_unknown: false``), and :meth:`Costmap.clearance_at` and
:meth:`Costmap.nearest_clear` refuse them. Where walls close the known space off from the
unknown (the bundled and generated worlds), every known cell is nearer a wall than any unknown
cell, so its cost and distance are what inflating unknown cells as obstacles gave; they differ
where unknown space is open to known space (a SLAM map's gaps, unexplored parts).

:class:`ObstacleLayer` is costmap_2d's obstacle layer: laser hits away from mapped walls are
marked, and every beam clears the cells it crossed (ray-trace clearing), so an obstacle that goes
away is unmarked again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import ndimage

from navigation.grid import OCCUPIED, UNKNOWN, OccupancyGrid
from robot_api.platform import ROBOT_RADIUS

NO_INFORMATION = 255
LETHAL = 254
INSCRIBED = 253
FREE_SPACE = 0


@dataclass(frozen=True, kw_only=True)
class InflationParams:
    """Parameters of the inflation layer.

    Args:
        robot_radius: inscribed radius of the robot footprint, metres (TurtleBot: 0.18 m).
        inflation_radius: distance from an obstacle beyond which the cost is 0, metres
            (costmap_2d's default 0.55 m).
        cost_scaling_factor: exponential decay rate of the cost outside the inscribed radius,
            per metre (costmap_2d's default 10.0).
        track_unknown_space: as costmap_2d's: unknown cells (-1) cost 255, never inflated, not
            traversable (True), or are free (False).
    """

    robot_radius: float = ROBOT_RADIUS
    inflation_radius: float = 0.55
    cost_scaling_factor: float = 10.0
    track_unknown_space: bool = True

    def __post_init__(self) -> None:
        if not self.robot_radius >= 0:
            raise ValueError(f"robot_radius: expected >= 0 m, got {self.robot_radius!r}")
        if not self.inflation_radius >= self.robot_radius:
            raise ValueError(f"inflation_radius: expected >= robot_radius ({self.robot_radius} m), got {self.inflation_radius!r}")
        if not self.cost_scaling_factor >= 0:
            raise ValueError(f"cost_scaling_factor: expected >= 0 per metre, got {self.cost_scaling_factor!r}")


@dataclass(frozen=True, eq=False)
class Costmap:
    """An inflated costmap over an occupancy grid.

    Args:
        grid: the occupancy grid (owns the world/cell conversions).
        cost: uint8 array (rows, cols), costmap_2d values (0 .. 255).
        distance: float array (rows, cols), metres from each cell centre to the nearest lethal
            cell centre (0 on lethal cells, ``inf`` when the map has no lethal cell); unknown
            cells have their distance too: judge clearance with :meth:`clearance_at`.
        params: the inflation parameters used.
    """

    grid: OccupancyGrid
    cost: np.ndarray
    distance: np.ndarray
    params: InflationParams

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    @property
    def resolution(self) -> float:
        return self.grid.resolution

    def traversable(self) -> np.ndarray:
        """Boolean mask of cells the robot centre may occupy (cost below INSCRIBED: not unknown)."""
        return self.cost < INSCRIBED

    def clearance_at(self, x: float, y: float) -> float:
        """Distance (m) from a world point's cell to the nearest lethal cell; 0 outside the grid
        and on unknown (``NO_INFORMATION``) cells, where the robot centre may not be."""
        r, c = self.grid.world_to_cell(x, y)
        if not self.grid.in_bounds(r, c) or self.cost[r, c] == NO_INFORMATION:
            return 0.0
        return float(self.distance[r, c])

    def nearest_clear(self, x: float, y: float, *, clearance: float, radius: float) -> tuple[float, float] | None:
        """The cell centre nearest ``(x, y)``, within ``radius`` m, at least ``clearance`` m from
        the nearest lethal cell and not unknown; ``(x, y)`` itself when its cell qualifies; None
        when none does."""
        g = self.grid
        r0, c0 = g.world_to_cell(x, y)
        if g.in_bounds(r0, c0) and self.distance[r0, c0] >= clearance and self.cost[r0, c0] != NO_INFORMATION:
            return (float(x), float(y))
        k = int(np.ceil(radius / g.resolution))
        rr, cc = np.mgrid[r0 - k:r0 + k + 1, c0 - k:c0 + k + 1]
        ok = g.in_bounds(rr, cc)
        rr, cc = rr[ok], cc[ok]
        good = (self.distance[rr, cc] >= clearance) & (self.cost[rr, cc] != NO_INFORMATION)
        if not good.any():
            return None
        wx, wy = g.cell_to_world(rr[good], cc[good])
        d = np.hypot(wx - x, wy - y)
        i = int(np.argmin(d))
        return (float(wx[i]), float(wy[i])) if d[i] <= radius else None

    def cost_at(self, x: float, y: float) -> int:
        """Cost at a world point ``(x, y)`` in the map frame; LETHAL outside the grid."""
        r, c = self.grid.world_to_cell(x, y)
        if not self.grid.in_bounds(r, c):
            return LETHAL
        return int(self.cost[r, c])


def lethal_mask(grid: OccupancyGrid) -> np.ndarray:
    """Boolean mask of the cells that count as obstacles for inflation: the occupied ones (never
    the unknown ones)."""
    return grid.data == OCCUPIED


def inflation_costs(distance: np.ndarray, *, params: InflationParams) -> np.ndarray:
    """costmap_2d's cost from distance-to-obstacle (metres) as uint8, vectorised.

    ``distance == 0`` is LETHAL, ``<= robot_radius`` INSCRIBED, then the exponential decay out to
    ``inflation_radius`` (truncated to an integer as costmap_2d does), 0 beyond.
    """
    d = np.asarray(distance, dtype=float)
    cost = np.zeros(d.shape, dtype=np.uint8)
    eps = 1e-9  # cell distances are k * resolution: keep 3 * 0.05 <= 0.15 true in floating point
    inscribed = d <= params.robot_radius + eps
    band = ~inscribed & (d <= params.inflation_radius + eps)
    decay = (INSCRIBED - 1) * np.exp(-params.cost_scaling_factor * (d[band] - params.robot_radius))
    cost[band] = np.floor(decay).astype(np.uint8)
    cost[inscribed] = INSCRIBED
    cost[d == 0] = LETHAL
    return cost


def inflate(grid: OccupancyGrid, *, params: InflationParams = InflationParams()) -> Costmap:
    """Inflate the obstacles of ``grid`` into a :class:`Costmap` (see the module docstring)."""
    lethal = lethal_mask(grid)
    if lethal.any():
        distance = ndimage.distance_transform_edt(~lethal, sampling=grid.resolution)
    else:
        distance = np.full(grid.shape, np.inf)
    cost = inflation_costs(distance, params=params)
    if params.track_unknown_space:
        cost[grid.data == UNKNOWN] = NO_INFORMATION
    cost.setflags(write=False)
    distance.setflags(write=False)
    return Costmap(grid=grid, cost=cost, distance=distance, params=params)


# ---------------------------------------------------------------------------- obstacle layer


@dataclass(frozen=True, kw_only=True)
class ObstacleLayerParams:
    """Parameters of the scan obstacle layer (costmap_2d's obstacle layer with ray-trace clearing).

    Args:
        min_hits: scans that must hit a cell (net of the scans that saw through it) before it is
            marked (a hysteresis: a marked cell is unmarked only when its count is back at 0).
        max_hits: the count saturates here, so an obstacle that goes away is cleared after at most
            this many scans through its cells.
        mark_range: beams longer than this (m) mark nothing (costmap_2d's ``obstacle_range``).
        clear_range: beams clear at most this far (m); max-range readings clear up to it
            (costmap_2d's ``raytrace_range``).
        min_wall_distance: hits closer than this (m) to a mapped wall are the wall itself and mark
            nothing.
        push: the hit point is pushed this far (m) along the beam, into the obstacle's cell.
    """

    min_hits: int = 3
    max_hits: int = 3
    mark_range: float = 3.0
    clear_range: float = 4.0
    min_wall_distance: float = 0.12
    push: float = 0.02

    def __post_init__(self) -> None:
        if not 1 <= self.min_hits <= self.max_hits:
            raise ValueError(f"min_hits, max_hits: expected 1 <= min_hits <= max_hits, got {self.min_hits!r}, {self.max_hits!r}")


@njit(cache=True)
def _obstacle_update(hits, marked, markable, stamp_hit, stamp_clear, scan_id, u0, v0, du, dv, clear_len,
                     hit_u, hit_v, do_mark, min_hits, max_hits):  # pragma: no cover - compiled
    """One scan into the obstacle layer (local grid pixel coordinates: ``u`` along the columns,
    ``v = rows - row``; lengths in pixels). Marks first, then clears every cell a beam fully
    crossed before ``clear_len`` unless some beam of this scan hit it. Returns True when a
    cell's marked state changed."""
    rows, cols = hits.shape
    changed = False
    m = du.shape[0]
    for k in range(m):
        if not do_mark[k]:
            continue
        c = int(math.floor(hit_u[k]))
        r = rows - 1 - int(math.floor(hit_v[k]))
        if r < 0 or r >= rows or c < 0 or c >= cols or not markable[r, c] or stamp_hit[r, c] == scan_id:
            continue
        stamp_hit[r, c] = scan_id
        if hits[r, c] < max_hits:
            hits[r, c] += 1
        if hits[r, c] >= min_hits and not marked[r, c]:
            marked[r, c] = True
            changed = True
    for k in range(m):
        L = clear_len[k]
        if L <= 0.0:
            continue
        cu = int(math.floor(u0))
        cv = int(math.floor(v0))
        su = 1 if du[k] > 0 else -1
        sv = 1 if dv[k] > 0 else -1
        t_du = math.inf
        t_mu = math.inf
        t_dv = math.inf
        t_mv = math.inf
        if du[k] != 0.0:
            t_du = abs(1.0 / du[k])
            t_mu = ((cu + 1 - u0) if du[k] > 0 else (u0 - cu)) * t_du
        if dv[k] != 0.0:
            t_dv = abs(1.0 / dv[k])
            t_mv = ((cv + 1 - v0) if dv[k] > 0 else (v0 - cv)) * t_dv
        while True:
            if min(t_mu, t_mv) > L:  # the beam ends (or stops clearing) inside this cell
                break
            r = rows - 1 - cv
            if r < 0 or r >= rows or cu < 0 or cu >= cols:
                break
            if stamp_hit[r, cu] != scan_id and stamp_clear[r, cu] != scan_id:
                stamp_clear[r, cu] = scan_id
                if hits[r, cu] > 0:
                    hits[r, cu] -= 1
                    if hits[r, cu] == 0 and marked[r, cu]:
                        marked[r, cu] = False
                        changed = True
            if t_mu < t_mv:
                cu += su
                t_mu += t_du
            else:
                cv += sv
                t_mv += t_dv
    return changed


class ObstacleLayer:
    """Unmapped obstacles seen by the laser, marked and cleared scan by scan.

    Like costmap_2d's obstacle layer: every beam clears the cells it crossed before its hit
    (max-range beams up to ``clear_range``) and marks the cell of its hit; a cell becomes an
    obstacle after ``min_hits`` scans hit it and stops being one once as many scans saw through it
    (``max_hits`` at most). Hits near mapped walls mark nothing. The layer holds only what scans
    see: other obstacles (detected wells) belong in a layer of their own.

    Args:
        grid: the static map (owns the world/cell conversions).
        params: the layer's parameters.
    """

    def __init__(self, grid: OccupancyGrid, params: ObstacleLayerParams = ObstacleLayerParams()):
        self.grid = grid
        self.params = params
        occ = grid.occupied
        dist = (ndimage.distance_transform_edt(~occ) * grid.resolution if occ.any()
                else np.full(occ.shape, np.inf))
        self.markable = np.ascontiguousarray(dist >= params.min_wall_distance)
        self.hits = np.zeros(grid.shape, dtype=np.int16)
        self.marked = np.zeros(grid.shape, dtype=np.bool_)
        self._stamp_hit = np.zeros(grid.shape, dtype=np.int64)
        self._stamp_clear = np.zeros(grid.shape, dtype=np.int64)
        self._scan_id = 0

    def clear(self) -> None:
        """Forget everything marked (costmap_2d's clear_costmap)."""
        self.hits[:] = 0
        self.marked[:] = False

    def update(self, origin_xy, angles, ranges, *, range_max: float, range_min: float = 0.0) -> bool:
        """Mark and clear with one scan.

        Args:
            origin_xy: the laser's position (x, y) in the map frame (m).
            angles: the beams' directions in the map frame (rad).
            ranges: measured ranges (m); ``+inf`` or >= ``range_max`` are max-range readings
                (they clear up to ``clear_range``); NaN (no reading) and readings at or below
                ``range_min`` (``-inf``: too close to measure, REP 117) mark and clear nothing.
            range_max, range_min: the laser's limits (m).

        Returns:
            True when a cell was marked or unmarked.
        """
        p = self.params
        g = self.grid
        a = np.asarray(angles, dtype=float)
        r = np.asarray(ranges, dtype=float)
        with np.errstate(invalid="ignore"):
            finite = np.isfinite(r) & (r < range_max) & (r > range_min)
            no_echo = np.isposinf(r) | (r >= range_max)  # max-range readings (NaN: no reading at all)
        clear_m = np.where(finite, np.minimum(r, p.clear_range), np.where(no_echo, p.clear_range, 0.0))
        do_mark = finite & (r < p.mark_range)
        ox, oy = float(origin_xy[0]), float(origin_xy[1])
        oyaw = g.origin[2]
        row0, col0 = g.world_to_grid_continuous(ox, oy)
        u0, v0 = float(col0), float(g.rows - row0)
        du, dv = np.cos(a - oyaw), np.sin(a - oyaw)
        reach = np.where(do_mark, r + p.push, 0.0) / g.resolution
        self._scan_id += 1
        return bool(_obstacle_update(self.hits, self.marked, self.markable, self._stamp_hit, self._stamp_clear,
                                     self._scan_id, u0, v0, np.ascontiguousarray(du), np.ascontiguousarray(dv),
                                     np.ascontiguousarray(clear_m / g.resolution),
                                     np.ascontiguousarray(u0 + reach * du), np.ascontiguousarray(v0 + reach * dv),
                                     np.ascontiguousarray(do_mark), p.min_hits, p.max_hits))
