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

    # wall direction: weighted principal axis of boundary cells near the contact cell
    res = grid.resolution
    k = int(math.ceil(window / res))
    rlo, rhi = max(wr - k, 0), min(wr + k + 1, grid.rows)
    clo, chi = max(wc - k, 0), min(wc + k + 1, grid.cols)
    rr, cc = np.nonzero(field.boundary[rlo:rhi, clo:chi])
    rr = rr + rlo
    cc = cc + clo
    to_at = np.array([x0, y0]) - np.array(grid.cell_to_world(wr, wc))
    if np.linalg.norm(to_at) < 1e-9:
        to_at = np.array([1.0, 0.0])
    n0 = to_at / np.linalg.norm(to_at)
    normal = n0
    if len(rr) >= 3:
        # keep boundary cells whose own free-side direction agrees with n0 (drops the other wall
        # of a corner), then take the weighted principal axis of what is left
        occw = ndimage.gaussian_filter(grid.occupied[rlo:rhi, clo:chi].astype(float), 1.0)
        gr, gc = np.gradient(occw)
        yaw = grid.origin[2]
        lx, ly = -gc[rr - rlo, cc - clo], gr[rr - rlo, cc - clo]  # away from walls, grid axes
        nx = math.cos(yaw) * lx - math.sin(yaw) * ly
        ny = math.sin(yaw) * lx + math.cos(yaw) * ly
        nn = np.hypot(nx, ny) + 1e-12
        bx, by = grid.cell_to_world(rr, cc)
        wx, wy = grid.cell_to_world(wr, wc)
        d2 = (bx - wx) ** 2 + (by - wy) ** 2
        keep = (d2 <= window ** 2) & ((nx * n0[0] + ny * n0[1]) / nn > math.cos(math.radians(50)))
        if keep.sum() >= 3:
            bx, by, d2 = bx[keep], by[keep], d2[keep]
            w = np.exp(-d2 / (2 * (window / 2.5) ** 2))
            mx, my = np.average(bx, weights=w), np.average(by, weights=w)
            cov = np.cov(np.vstack([bx - mx, by - my]), aweights=w)
            evals, evecs = np.linalg.eigh(cov)
            if evals[1] > 4.0 * max(evals[0], 1e-12):  # line-like: trust the principal axis
                n = evecs[:, 0]
                if float(n @ n0) < 0:
                    n = -n
                normal = n / np.linalg.norm(n)
    tangent = np.array([-normal[1], normal[0]])

    # surface: for each column along the object's width, the outermost occupied point
    base = np.array([x0, y0]) - normal * wall_dist
    step = res / 4.0
    ss = np.arange(-width / 2, width / 2 + 1e-9, res / 2)
    ts = np.arange(-3 * res, max(wall_dist, step), step)  # stop before `at`: never the far wall
    pts = base[None, None, :] + ss[:, None, None] * tangent + ts[None, :, None] * normal
    pr, pc = grid.world_to_cell(pts[..., 0], pts[..., 1])
    inb = grid.in_bounds(pr, pc)
    occ = np.zeros(pr.shape, dtype=bool)
    occ[inb] = grid.occupied[pr[inb], pc[inb]]
    offset = 0.0
    if occ.any():
        # outermost occupied sample per column, plus the rest of its cell (quarter-cell sampling)
        last = np.where(occ.any(axis=1), ts[np.argmax(np.where(occ, np.arange(len(ts)), -1), axis=1)], -np.inf)
        offset = float(np.max(last)) + step
    offset = min(offset, wall_dist)
    centre = base + normal * (offset + standoff)
    dist = float(np.dot(np.array([x0, y0]) - centre, normal))
    return WallMount(float(centre[0]), float(centre[1]), float(normal[0]), float(normal[1]), max(dist, 0.0))
