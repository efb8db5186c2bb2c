"""Wall geometry on the static map: the wall near a point and its normal, the pose out along a
normal, and the robot's free space between the walls. Faces, rings, wells and the mission's goals
use it; it knows nothing of what hangs on the walls.

- ``wall_normal``: the wall near a map point and its unit normal toward a given side (the robot):
  the nearest wall cell by breadth-first search (``nearest_wall_cell``), ``cv2.HoughLinesP`` on
  the wall boundary cells around it, the nearest line, refined by a total-least-squares fit of the
  boundary cells along it; a small occupied blob (a pillar) gets a radial normal instead.
- ``approach_pose``: the pose a distance out along a normal, facing back at the point.
- ``FreeSpace``: clearance to every non-free cell (one distance transform per map), the connected
  regions with the robot's clearance, and the distance to the wall along a ray.

Frames: map cells ``(row, col)`` of ``navigation.grid.OccupancyGrid``; positions in the map frame
(m), angles in radians.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from robot_api.platform import ROBOT_RADIUS


# ================================================================================ parameters
@dataclass(frozen=True)
class WallParams:
    """Parameters of ``wall_normal`` (distances in metres, converted to cells of the map).

    Attributes:
        search_radius: how far from the point (a face, a ring) the breadth-first search looks for a wall cell
            (the original used 5 px at 0.05 m/px).
        window: half-size of the square window around the wall cell for the Hough transform (the
            original used an ~11x11 px window; a larger one is steadier on ragged SLAM walls).
        hough_threshold, min_line_length, max_line_gap: ``cv2.HoughLinesP`` (votes, cells, cells).
        inlier_distance: boundary cells within this distance (cells) of the chosen line refine it.
        refine_sigma: the refinement weighs those cells by a Gaussian of their distance (m) from
            the wall cell: the wall direction where the face hangs, not at the window's edge.
        pillar_size: an occupied blob (8-connected) no larger than this (m, bounding box) is a
            pillar: its normal is taken radially, from the blob's centroid through ``(x, y)``
            (the nearest line of a round post is a chord at any angle).
    """

    search_radius: float = 0.3
    window: float = 0.35
    hough_threshold: int = 4
    min_line_length: int = 4
    max_line_gap: int = 2
    inlier_distance: float = 1.5
    refine_sigma: float = 0.2
    pillar_size: float = 0.5


@dataclass(frozen=True)
class WallEstimate:
    """A wall near a point: the wall cell's centre (m, map frame), the unit normal toward the
    robot, the unit direction along the wall, and how it was found (``hough`` or ``pca``)."""

    point: tuple[float, float]
    normal: tuple[float, float]
    direction: tuple[float, float]
    method: str
    inliers: int


# ================================================================================ the wall near a point
def nearest_wall_cell(occupied: np.ndarray, start: tuple[int, int], *, max_cells: float) -> tuple[int, int] | None:
    """Breadth-first search (8-connected, through non-occupied cells) from ``start`` for the
    nearest occupied cell within ``max_cells`` (Euclidean, in cells).

    The search expands ring by ring; among the occupied cells met in the first ring that holds
    any (and the next, whose cells may be nearer in Euclidean distance), the nearest is returned.
    Returns ``(row, col)``, or None where no occupied cell lies within reach.
    """
    rows, cols = occupied.shape
    r0, c0 = start
    if not (0 <= r0 < rows and 0 <= c0 < cols):
        return None
    if occupied[r0, c0]:
        return (r0, c0)
    seen = {(r0, c0)}
    frontier = deque([(r0, c0, 0)])
    found: list[tuple[int, int]] = []
    found_depth = None
    lim2 = max_cells * max_cells
    while frontier:
        r, c, d = frontier.popleft()
        if found_depth is not None and d > found_depth + 1:
            break
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if (rr, cc) in seen or not (0 <= rr < rows and 0 <= cc < cols):
                    continue
                if (rr - r0) ** 2 + (cc - c0) ** 2 > lim2:
                    continue
                seen.add((rr, cc))
                if occupied[rr, cc]:
                    found.append((rr, cc))
                    if found_depth is None:
                        found_depth = d + 1
                else:
                    frontier.append((rr, cc, d + 1))
    if not found:
        return None
    return min(found, key=lambda p: (p[0] - r0) ** 2 + (p[1] - c0) ** 2)


def _window(mask: np.ndarray, r0: int, r1: int, c0: int, c1: int, *, fill: bool) -> np.ndarray:
    """mask[r0:r1, c0:c1], with cells outside the array set to ``fill``."""
    out = np.full((r1 - r0, c1 - c0), fill, dtype=bool)
    rr0, rr1, cc0, cc1 = max(r0, 0), min(r1, mask.shape[0]), max(c0, 0), min(c1, mask.shape[1])
    if rr1 > rr0 and cc1 > cc0:
        out[rr0 - r0:rr1 - r0, cc0 - c0:cc1 - c0] = mask[rr0:rr1, cc0:cc1]
    return out


def _tls_direction(xy: np.ndarray, weights: np.ndarray) -> np.ndarray | None:
    """The principal direction of weighted points (total least squares line), or None."""
    if len(xy) < 3:
        return None
    wsum = weights.sum()
    centred = xy - (weights[:, None] * xy).sum(axis=0) / wsum
    w, v = np.linalg.eigh((weights[:, None] * centred).T @ centred)
    if w[1] <= 1e-12 or w[1] < 2.0 * w[0]:  # no dominant direction (a blob, a corner)
        return None
    return v[:, 1]


def wall_normal(grid, x: float, y: float, toward: tuple[float, float], *,
                params: WallParams | None = None) -> WallEstimate | None:
    """The wall near map point ``(x, y)`` and its normal pointing toward ``toward`` (the robot).

    Args:
        grid: the static map (``navigation.grid.OccupancyGrid``; only its ``occupied`` mask and
            world/cell conversions are used).
        x, y: the face (or ring) position in the map frame (m).
        toward: a map point on the side the normal must point to (the robot's position).
        params: search and Hough parameters.

    Returns:
        a ``WallEstimate`` or None where no wall cell lies within ``search_radius`` or no line
        direction can be found.
    """
    p = params or WallParams()
    res = grid.resolution
    occ = grid.occupied
    start = grid.world_to_cell(x, y)
    cell = nearest_wall_cell(occ, start, max_cells=p.search_radius / res)
    if cell is None:
        return None
    wr, wc = cell
    half = max(2, int(round(p.window / res)))
    r0, r1 = max(0, wr - half), min(grid.rows, wr + half + 1)
    c0, c1 = max(0, wc - half), min(grid.cols, wc + half + 1)
    # the wall surface seen from the room: occupied cells with a free 4-neighbour (cells facing
    # unknown space, such as the inside of a pillar or the back of a wall, are not surface)
    f = _window(grid.free, r0 - 1, r1 + 1, c0 - 1, c1 + 1, fill=False)
    near_free = f[:-2, 1:-1] | f[2:, 1:-1] | f[1:-1, :-2] | f[1:-1, 2:]
    edge = occ[r0:r1, c0:c1] & near_free
    er, ec = np.nonzero(edge)
    if len(er) < 3:
        return None
    pr, pc = wr - r0, wc - c0  # the wall cell in window coordinates
    px, py = grid.cell_to_world(wr, wc)
    side = np.array([toward[0] - px, toward[1] - py])

    # a pillar (a small occupied blob inside the window): its surface normal is radial
    blob = _small_blob(occ, wr, wc, max(2, int(round(p.pillar_size / res))))
    if blob is not None:
        xs, ys = grid.cell_to_world(blob[0], blob[1])
        v = np.array([x - np.mean(xs), y - np.mean(ys)])  # radial, through the face point
        if np.hypot(*v) > 0:
            normal = v / np.hypot(*v)
            return WallEstimate((float(px), float(py)), (float(normal[0]), float(normal[1])),
                                (float(normal[1]), float(-normal[0])), "pillar", len(blob[0]))

    method, inl = "pca", np.ones(len(er), dtype=bool)
    lines = cv2.HoughLinesP(edge.astype(np.uint8) * 255, 1.0, math.pi / 180.0, p.hough_threshold,
                            minLineLength=p.min_line_length, maxLineGap=p.max_line_gap)
    if lines is not None:
        segs = lines[:, 0, :].astype(float)  # x1, y1, x2, y2 = col, row
        d = _point_segment_distance(np.array([pc, pr], dtype=float), segs)
        best = segs[int(np.argmin(d))]
        a, b = best[:2], best[2:]
        t = b - a
        n = np.array([-t[1], t[0]]) / max(np.hypot(*t), 1e-9)
        dist = np.abs((np.stack([ec, er], axis=1) - a) @ n)
        inl = dist <= p.inlier_distance
        method = "hough"
    if inl.sum() < 3:
        inl = np.ones(len(er), dtype=bool)
        method = "pca"
    wx, wy = grid.cell_to_world(er[inl] + r0, ec[inl] + c0)
    xy = np.stack([np.atleast_1d(wx), np.atleast_1d(wy)], axis=1)
    weights = np.exp(-0.5 * ((xy[:, 0] - px) ** 2 + (xy[:, 1] - py) ** 2) / p.refine_sigma ** 2)
    direction = _tls_direction(xy, weights)
    if direction is None:
        return None
    normal = np.array([-direction[1], direction[0]])
    if normal @ side < 0:
        normal = -normal
    if direction[0] * normal[1] - direction[1] * normal[0] < 0:  # direction = normal rotated -90 degrees
        direction = -direction
    return WallEstimate((float(px), float(py)), (float(normal[0]), float(normal[1])),
                        (float(direction[0]), float(direction[1])), method, int(inl.sum()))


def _small_blob(occ: np.ndarray, wr: int, wc: int, max_cells: int):
    """The cells (rows, cols) of the 8-connected occupied blob holding (wr, wc) if its bounding
    box is at most ``max_cells`` on each side, else None (found by a bounded flood fill)."""
    rows, cols = occ.shape
    seen = {(wr, wc)}
    stack = [(wr, wc)]
    r_lo = r_hi = wr
    c_lo = c_hi = wc
    while stack:
        r, c = stack.pop()
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (rr, cc) in seen or not (0 <= rr < rows and 0 <= cc < cols) or not occ[rr, cc]:
                    continue
                seen.add((rr, cc))
                r_lo, r_hi, c_lo, c_hi = min(r_lo, rr), max(r_hi, rr), min(c_lo, cc), max(c_hi, cc)
                if r_hi - r_lo + 1 > max_cells or c_hi - c_lo + 1 > max_cells:
                    return None
                stack.append((rr, cc))
    cells = np.array(sorted(seen))
    return cells[:, 0], cells[:, 1]


def _point_segment_distance(p: np.ndarray, segs: np.ndarray) -> np.ndarray:
    a, b = segs[:, :2], segs[:, 2:]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0.0, 1.0)
    q = a + t[:, None] * ab
    return np.hypot(*(p - q).T)


def approach_pose(position: tuple[float, float], normal: tuple[float, float], *, distance: float) -> tuple[float, float, float]:
    """The pose ``distance`` (m) out from ``position`` along the unit ``normal``, facing back at it."""
    nx, ny = normal
    return (position[0] + distance * nx, position[1] + distance * ny, math.atan2(-ny, -nx))


# ================================================================================ free space
class FreeSpace:
    """Clearance and connectivity of the robot's free space in a static map.

    Args:
        grid: the static map (``navigation.grid.OccupancyGrid``: ``free``, ``resolution``,
            ``world_to_cell``, ``world_to_grid_continuous``, ``cell_to_world``, ``in_bounds``).
        robot_radius: the base's radius (m).
        margin: clearance wanted beyond the radius (m).

    Every cell that is not free (occupied or unknown) is an obstacle. ``clearance(x, y)`` is the
    distance (m) from a map point to the nearest obstacle cell's square; ``component(x, y)`` the
    label of the connected region of cells whose centres have ``robot_radius + margin`` of
    clearance (0 outside it).
    """

    def __init__(self, grid, *, robot_radius: float = ROBOT_RADIUS, margin: float = 0.05):
        self.grid = grid
        self.robot_radius = float(robot_radius)
        self.margin = float(margin)
        blocked = ~np.asarray(grid.free, dtype=bool)
        if blocked.any():
            d, idx = ndimage.distance_transform_edt(~blocked, return_indices=True)
        else:
            d = np.full(blocked.shape, np.inf)
            idx = np.zeros((2,) + blocked.shape, dtype=int)
        self.blocked = blocked
        self.nearest = idx
        # surface distance of each cell centre: centre-to-centre minus half a cell (exact for the
        # cell faces of axis-aligned walls, within res * 0.21 for diagonal ones)
        self.dist = np.where(blocked, 0.0, d * grid.resolution - grid.resolution / 2.0)
        self.space = self.dist >= self.required
        self.labels, self.n_components = ndimage.label(self.space)

    @property
    def required(self) -> float:
        """The clearance (m) the robot needs: radius + margin."""
        return self.robot_radius + self.margin

    def clearance(self, x: float, y: float) -> float:
        """Distance (m) from map point ``(x, y)`` to the nearest obstacle cell (0 inside one or
        outside the grid)."""
        g = self.grid
        r, c = g.world_to_cell(x, y)
        if not g.in_bounds(r, c) or self.blocked[r, c]:
            return 0.0
        if not np.isfinite(self.dist[r, c]):
            return math.inf
        wr, wc = int(self.nearest[0, r, c]), int(self.nearest[1, r, c])
        pr, pc = g.world_to_grid_continuous(x, y)
        dr = max(wr - pr, 0.0, pr - (wr + 1))
        dc = max(wc - pc, 0.0, pc - (wc + 1))
        best = math.hypot(dr, dc) * g.resolution
        # the EDT's nearest cell is nearest to the cell centre; check the neighbours' nearest too
        for rr, cc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if g.in_bounds(rr, cc) and not self.blocked[rr, cc]:
                wr, wc = int(self.nearest[0, rr, cc]), int(self.nearest[1, rr, cc])
                dr = max(wr - pr, 0.0, pr - (wr + 1))
                dc = max(wc - pc, 0.0, pc - (wc + 1))
                best = min(best, math.hypot(dr, dc) * g.resolution)
        return best

    def component(self, x: float, y: float) -> int:
        """The robot-space component label at ``(x, y)`` (0: not in the robot's space)."""
        r, c = self.grid.world_to_cell(x, y)
        if not self.grid.in_bounds(r, c):
            return 0
        return int(self.labels[r, c])

    def component_near(self, x: float, y: float, *, radius: float = 0.4) -> int:
        """The component at ``(x, y)``, or where the point itself lacks the clearance (a robot
        close to a wall), the most common label within ``radius`` (m); 0 if none."""
        lab = self.component(x, y)
        if lab:
            return lab
        g = self.grid
        r, c = g.world_to_cell(x, y)
        k = max(1, int(math.ceil(radius / g.resolution)))
        r0, r1 = max(0, r - k), min(g.rows, r + k + 1)
        c0, c1 = max(0, c - k), min(g.cols, c + k + 1)
        if r1 <= r0 or c1 <= c0:
            return 0
        win = self.labels[r0:r1, c0:c1]
        vals = win[win > 0]
        if vals.size == 0:
            return 0
        return int(np.bincount(vals).argmax())

    def surface_distance(self, x: float, y: float, direction: tuple[float, float], *, max_distance: float = 0.5,
                         step: float | None = None) -> float | None:
        """Distance (m) from ``(x, y)`` along unit ``direction`` to the first obstacle cell, or
        None within ``max_distance``. Marches in steps of a quarter cell, then bisects."""
        g = self.grid
        step = step or g.resolution / 4.0
        dx, dy = direction

        def hit(t: float) -> bool:
            r, c = g.world_to_cell(x + t * dx, y + t * dy)
            return (not g.in_bounds(r, c)) or bool(self.blocked[r, c])

        if hit(0.0):
            return 0.0
        t = 0.0
        while t < max_distance:
            t1 = t + step
            if hit(t1):
                lo, hi = t, t1
                for _ in range(8):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if hit(mid) else (mid, hi)
                return 0.5 * (lo + hi)
            t = t1
        return None
