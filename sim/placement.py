"""Where wall objects really stand: snapping a point near a wall onto the wall surface.

Simulator-side geometry (ground truth). A face, ring or poster is given by a point near a wall;
it snaps onto the nearest wall, looking into free space. Real SLAM maps have ragged, slightly
rotated walls, so the wall direction is a weighted principal axis of the wall's boundary cells
near the contact point, not the axis of one cell edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from navigation.grid import OccupancyGrid


@dataclass(frozen=True, eq=False)
class WallField:
    """Distance transform of the free space to the nearest occupied cell (with its indices)."""

    grid: OccupancyGrid
    dist: np.ndarray  # cells, centre to centre
    nearest: np.ndarray  # (2, rows, cols) row/col of the nearest occupied cell
    boundary: np.ndarray  # occupied cells with a non-occupied 4-neighbour

    @classmethod
    def from_grid(cls, grid: OccupancyGrid) -> "WallField":
        occ = grid.occupied
        if occ.any():
            dist, idx = ndimage.distance_transform_edt(~occ, return_indices=True)
        else:
            dist = np.full(occ.shape, np.inf)
            idx = np.zeros((2,) + occ.shape, dtype=int)
        eroded = ndimage.binary_erosion(occ, structure=ndimage.generate_binary_structure(2, 1), border_value=1)
        return cls(grid, dist, idx, occ & ~eroded)

    def clearance(self, x: float, y: float) -> float:
        """Distance (m) from a world point to the boundary of the nearest occupied cell."""
        g = self.grid
        r, c = g.world_to_cell(x, y)
        if not g.in_bounds(r, c):
            return 0.0
        if g.occupied[r, c]:
            return 0.0
        if not np.isfinite(self.dist[r, c]):
            return math.inf
        wr, wc = int(self.nearest[0, r, c]), int(self.nearest[1, r, c])
        return _point_to_cell(g, x, y, wr, wc)


def _point_to_cell(g: OccupancyGrid, x: float, y: float, r: int, c: int) -> float:
    """Distance from a world point to the square of cell (r, c)."""
    pr, pc = g.world_to_grid_continuous(x, y)
    dr = max(r - pr, 0.0, pr - (r + 1))
    dc = max(c - pc, 0.0, pc - (c + 1))
    return math.hypot(dr, dc) * g.resolution


def wall_mount(grid: OccupancyGrid, at: tuple[float, float], field: WallField | None = None,
               *, width: float = 0.30, window: float = 0.35, standoff: float = 0.003):
    """Snap a point near a wall onto the wall.

    Args:
        grid: the occupancy grid (walls are its occupied cells, extruded).
        at: world point (m) near a wall, in free space.
        field: a precomputed WallField of ``grid`` (optional).
        width: width (m) of the object along the wall; the mount clears every wall cell behind it.
        window: radius (m) around the contact point used to estimate the wall direction.
        standoff: gap (m) left between the wall surface and the object plane.

    Returns:
        WallMount: the surface point where the object's centre sits (already clear of every wall
        cell behind the object's width), the unit normal into the room, and the distance from
        ``at`` to the wall.
    """
    from sim.world import WallMount

    field = field or WallField.from_grid(grid)
    x0, y0 = float(at[0]), float(at[1])
    r0, c0 = grid.world_to_cell(x0, y0)
    if not grid.in_bounds(r0, c0) or not np.isfinite(field.dist[r0, c0]):
        return WallMount(x0, y0, 1.0, 0.0, math.inf)
    wr, wc = int(field.nearest[0, r0, c0]), int(field.nearest[1, r0, c0])
    wall_dist = _point_to_cell(grid, x0, y0, wr, wc)

    res = grid.resolution
    to_at = np.array([x0, y0]) - np.array(grid.cell_to_world(wr, wc))
    if np.linalg.norm(to_at) < 1e-9:
        to_at = np.array([1.0, 0.0])
    n0 = to_at / np.linalg.norm(to_at)

    # wall direction: weighted principal axis of boundary cells near the contact cell whose own
    # free-side direction agrees with n0 (drops the other wall of a concave corner). At a convex
    # corner (the end of a wall, the corner of a box) the cells left form an L, not a line: then
    # the wall on either side of the corner is tried and the longer one is taken.
    fit = _WallFit(grid, field, wr, wc, window)
    candidates = []
    primary, _ = fit.normal(n0)
    if primary is not None:
        candidates.append(primary)
    else:
        sides = []
        for ang in (math.radians(45.0), math.radians(-45.0)):
            ref = np.array([math.cos(ang) * n0[0] - math.sin(ang) * n0[1],
                            math.sin(ang) * n0[0] + math.cos(ang) * n0[1]])
            cand, count = fit.normal(ref)
            if cand is not None:
                sides.append((count, len(sides), cand))
        candidates += [c for _, _, c in sorted(sides, key=lambda t: (-t[0], t[1]))]
    candidates.append(n0)

    # surface: rays from the plane of `at` back along -normal, one per column across the object's
    # width; the object sits in front of the outermost wall point. If the window is not all wall
    # (a corner's other wall comes up to `at`, or the wall ends under part of the object), the
    # object slides along the wall, by a little more than its width at most, to the nearest place
    # where it lies flat. If it fits nowhere (a wall end thinner than the object), it sits on the
    # nearest wall cell, facing `at`.
    step = res / 4.0
    depth_max = wall_dist + max(0.3, 4 * res)
    us = np.arange(0.0, depth_max + step, step)
    half = int(round(width / 2 / (res / 2)))
    n_slide = int(round(1.25 * width / (res / 2)))
    ss = np.arange(-(half + n_slide), half + n_slide + 1) * (res / 2)
    flat_tol = max(3 * res, 0.1)
    for normal in candidates:
        tangent = np.array([-normal[1], normal[0]])
        surf, through = _column_surfaces(grid, np.array([x0, y0]), normal, tangent, ss, us)
        for shift in sorted(range(-n_slide, n_slide + 1), key=lambda v: (abs(v), v)):
            cols = surf[n_slide + shift:n_slide + shift + 2 * half + 1]
            if through[n_slide + shift:n_slide + shift + 2 * half + 1].any() or not np.isfinite(cols).any():
                continue
            u_out = float(cols[np.isfinite(cols)].min())
            flat = cols <= u_out + flat_tol
            if flat[0] and flat[-1] and np.mean(flat) >= 0.8:  # both edges on the wall, gaps allowed
                dist = max(u_out - standoff, 0.0)
                centre = np.array([x0, y0]) + tangent * (shift * res / 2) - normal * dist
                return WallMount(float(centre[0]), float(centre[1]), float(normal[0]) + 0.0, float(normal[1]) + 0.0, dist)
    dist = max(wall_dist - standoff, 0.0)
    centre = np.array([x0, y0]) - n0 * dist
    return WallMount(float(centre[0]), float(centre[1]), float(n0[0]) + 0.0, float(n0[1]) + 0.0, dist)


class _WallFit:
    """Principal-axis fits of the wall boundary cells around one contact cell."""

    def __init__(self, grid: OccupancyGrid, field: WallField, wr: int, wc: int, window: float):
        res = grid.resolution
        k = int(math.ceil(window / res))
        rlo, rhi = max(wr - k, 0), min(wr + k + 1, grid.rows)
        clo, chi = max(wc - k, 0), min(wc + k + 1, grid.cols)
        rr, cc = np.nonzero(field.boundary[rlo:rhi, clo:chi])
        self.window = window
        self.ok = len(rr) >= 3
        if not self.ok:
            return
        occw = ndimage.gaussian_filter(grid.occupied[rlo:rhi, clo:chi].astype(float), 1.0)
        gr, gc = np.gradient(occw)
        yaw = grid.origin[2]
        lx, ly = -gc[rr, cc], gr[rr, cc]  # away from walls, grid axes
        nx = math.cos(yaw) * lx - math.sin(yaw) * ly
        ny = math.sin(yaw) * lx + math.cos(yaw) * ly
        nn = np.hypot(nx, ny) + 1e-12
        self.dirs = np.vstack([nx / nn, ny / nn])
        bx, by = grid.cell_to_world(rr + rlo, cc + clo)
        wx, wy = grid.cell_to_world(wr, wc)
        self.bx, self.by = np.asarray(bx), np.asarray(by)
        self.d2 = (self.bx - wx) ** 2 + (self.by - wy) ** 2

    def normal(self, ref: np.ndarray):
        """(unit normal on the side of ``ref``, cells used) if the cells facing ``ref`` are line-like, else (None, n)."""
        if not self.ok:
            return None, 0
        keep = (self.d2 <= self.window ** 2) & (ref @ self.dirs > math.cos(math.radians(50)))
        n_keep = int(keep.sum())
        if n_keep < 3:
            return None, n_keep
        bx, by, d2 = self.bx[keep], self.by[keep], self.d2[keep]
        w = np.exp(-d2 / (2 * (self.window / 2.5) ** 2))
        mx, my = np.average(bx, weights=w), np.average(by, weights=w)
        cov = np.cov(np.vstack([bx - mx, by - my]), aweights=w)
        evals, evecs = np.linalg.eigh(cov)
        if not evals[1] > 4.0 * max(evals[0], 1e-12):  # not line-like
            return None, n_keep
        n = evecs[:, 0]
        if float(n @ ref) < 0:
            n = -n
        return n / np.linalg.norm(n), n_keep


def _column_surfaces(grid: OccupancyGrid, at: np.ndarray, normal: np.ndarray, tangent: np.ndarray,
                     ss: np.ndarray, us: np.ndarray):
    """Depth behind ``at`` (along -normal) of the outermost wall point in each column.

    Column j is the ray ``at + ss[j] * tangent - u * normal`` for u in ``us``. Returns
    (surface depth, inf where the column meets no wall; True where the column is already in a
    wall at u = 0, i.e. a wall across the object's plane). The depth is exact: where the ray
    enters the first occupied cell it samples, not the sample itself.
    """
    pts = at[None, None, :] + ss[:, None, None] * tangent - us[None, :, None] * normal
    pr, pc = grid.world_to_cell(pts[..., 0], pts[..., 1])
    inb = grid.in_bounds(pr, pc)
    occ = np.zeros(pr.shape, dtype=bool)
    occ[inb] = grid.occupied[pr[inb], pc[inb]]
    hit = occ.any(axis=1)
    first = np.argmax(occ, axis=1)
    through = hit & (first == 0)
    surf = np.full(len(ss), np.inf)
    cols = np.nonzero(hit & ~through)[0]
    if len(cols):
        j = first[cols]
        cr, cc = pr[cols, j], pc[cols, j]
        q = at[None, :] + ss[cols, None] * tangent
        g0r, g0c = grid.world_to_grid_continuous(q[:, 0], q[:, 1])
        g1r, g1c = grid.world_to_grid_continuous(q[:, 0] - normal[0], q[:, 1] - normal[1])
        u_in = np.full(len(cols), -np.inf)
        for p0, d, lo in ((g0r, g1r - g0r, cr), (g0c, g1c - g0c, cc)):
            with np.errstate(divide="ignore", invalid="ignore"):
                ta = np.where(d > 0, (lo - p0) / d, (lo + 1 - p0) / d)
            u_in = np.where(np.abs(d) > 1e-12, np.maximum(u_in, ta), u_in)
        surf[cols] = np.clip(u_in, us[j - 1], us[j])
    return surf, through
