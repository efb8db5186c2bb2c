"""Where wall objects really stand: snapping a point near a wall onto the wall surface.

Simulator-side geometry (ground truth). A face, ring or poster is given by a point near a wall;
it snaps onto the nearest wall, looking into free space. Real SLAM maps have ragged, slightly
rotated walls, so the wall direction is a principal axis of the wall's boundary cells near the
contact point (refined along the same straight wall), not the axis of one cell edge. The object
then lies flat on the outermost wall surface across its width; near a corner or a wall end it
slides along the wall until it fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from navigation.grid import OccupancyGrid


@dataclass(frozen=True)
class WallMount:
    """Where a wall object snaps: the point on the wall surface and the unit normal into the room."""

    x: float
    y: float
    nx: float
    ny: float
    wall_distance: float  # distance from the object's `at` to the wall surface

    @property
    def yaw(self) -> float:
        """Heading of the normal (the direction the picture looks), wrapped to (-pi, pi]."""
        a = math.atan2(self.ny, self.nx)
        return math.pi if a == -math.pi else a  # a normal (-1, -0.0) looks along +pi, not -pi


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
               *, width: float = 0.30, window: float = 0.35, reach: float = 0.75, slide: float = 0.45,
               standoff: float = 0.003):
    """Snap a point near a wall onto the wall.

    Args:
        grid: the occupancy grid (walls are its occupied cells, extruded).
        at: world point (m) near a wall, in free space.
        field: a precomputed WallField of ``grid`` (optional).
        width: width (m) of the object along the wall; the mount clears every wall cell behind it.
        window: radius (m) around the contact point used to estimate the wall direction.
        reach: how far (m) along a straight wall the direction estimate is refined.
        slide: how far (m) the object may slide along the wall to lie flat on it (corners, ends).
        standoff: gap (m) left between the wall surface and the object plane.

    Returns:
        WallMount: the surface point where the object's centre sits (clear of every wall cell
        behind the object's width; slid along the wall, by at most ``slide``, where a corner or
        a wall end leaves no room in front of ``at``), the unit normal into the room, and the
        distance from ``at`` to the object plane along the normal. A point with no wall at all
        (or outside the grid) gets an infinite distance.
    """
    field = field or WallField.from_grid(grid)
    x0, y0 = float(at[0]), float(at[1])
    r0, c0 = grid.world_to_cell(x0, y0)
    if not grid.in_bounds(r0, c0) or not np.isfinite(field.dist[r0, c0]):
        return WallMount(x0, y0, 1.0, 0.0, math.inf)
    wr, wc = int(field.nearest[0, r0, c0]), int(field.nearest[1, r0, c0])
    wall_dist = _point_to_cell(grid, x0, y0, wr, wc)

    res = grid.resolution
    # n0: from the closest point of the contact cell's square to `at` (exactly the face normal in
    # front of a flat cell face; the diagonal off a cell corner)
    pr0, pc0 = grid.world_to_grid_continuous(x0, y0)
    closest = np.array(grid.grid_to_world_continuous(min(max(pr0, wr), wr + 1), min(max(pc0, wc), wc + 1)), float)
    to_at = np.array([x0, y0]) - closest
    if np.linalg.norm(to_at) < 1e-9:
        closest = np.array(grid.cell_to_world(wr, wc), float)
        to_at = np.array([x0, y0]) - closest
    if np.linalg.norm(to_at) < 1e-9:
        to_at = np.array([1.0, 0.0])
    n0 = to_at / np.linalg.norm(to_at)

    # wall direction: weighted principal axis of boundary cells near the contact cell whose own
    # free-side direction agrees with n0 (drops the other wall of a concave corner). At a convex
    # corner (the end of a wall, the corner of a box) the cells left form an L, not a line: then
    # the wall on either side of the corner is tried and the longer one is taken.
    fit = _WallFit(grid, field, wr, wc, window, reach)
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
    # width; the object sits in front of the outermost wall point. If one side of the object is
    # not on the wall (a corner's other wall comes up to `at`, or the wall ends under it), the
    # object slides the other way along the wall, by at most `slide`, to the nearest place where
    # it lies flat. On a bump narrower than the object (a round pillar) it touches the bump. If
    # it fits nowhere (a wall end thinner than the object), it sits on the nearest wall cell,
    # facing `at`.
    step = res / 4.0
    depth_max = wall_dist + max(0.3, 4 * res)
    us = np.arange(0.0, depth_max + step, step)
    half = int(round(width / 2 / (res / 2)))
    n_slide = int(round(slide / (res / 2)))
    ss = np.arange(-(half + n_slide), half + n_slide + 1) * (res / 2)
    for normal in candidates:
        tangent = np.array([-normal[1], normal[0]])
        surf, through = _column_surfaces(grid, np.array([x0, y0]), normal, tangent, ss, us)
        u_contact = float((np.array([x0, y0]) - closest) @ normal)  # depth of the contact point
        placed = _place_on_columns(surf, through, half, n_slide, flat_tol=max(3 * res, 0.1), u_contact=u_contact)
        if placed is not None:
            shift, u_out = placed
            # the columns are res/2 apart: a cell corner between two of them (a post or a
            # pillar seen corner-on) can stand out of the plane by up to a quarter cell, through
            # the picture. The object stands in front of the outermost corner too.
            u_out = min(u_out, _corner_depth(grid, np.array([x0, y0]) + tangent * (shift * res / 2), normal,
                                             tangent, width / 2, u_out) + 0.0)
            dist = max(u_out - standoff, 0.0)
            centre = np.array([x0, y0]) + tangent * (shift * res / 2) - normal * dist
            return WallMount(float(centre[0]), float(centre[1]), float(normal[0]) + 0.0, float(normal[1]) + 0.0, dist)
    centre = closest + n0 * standoff
    dist = max(float((np.array([x0, y0]) - centre) @ n0), 0.0)
    return WallMount(float(centre[0]), float(centre[1]), float(n0[0]) + 0.0, float(n0[1]) + 0.0, dist)


def _place_on_columns(surf: np.ndarray, through: np.ndarray, half: int, n_slide: int, *, flat_tol: float,
                      u_contact: float):
    """Choose where along the wall the object goes: (shift in columns, surface depth) or None.

    ``surf``/``through`` are per column (see _column_surfaces), ``2 * (half + n_slide) + 1`` of
    them centred on `at`; the object covers ``2 * half + 1`` columns. A window fits when no column
    is across a wall, both edge columns and 80 % of all (gaps in a SLAM wall) are within
    ``flat_tol`` of the outermost wall point; a slid window must also be on the wall of the
    contact point (its surface within ``flat_tol`` of depth ``u_contact``), not on the next
    obstacle along.
    """

    def window(shift):
        sl = slice(n_slide + shift, n_slide + shift + 2 * half + 1)
        return surf[sl], through[sl]

    def fits(shift):
        cols, thr = window(shift)
        fin = np.isfinite(cols)
        if thr.any() or not fin.any():
            return None
        u_out = float(cols[fin].min())
        flat = cols <= u_out + flat_tol
        return u_out if (flat[0] and flat[-1] and np.mean(flat) >= 0.8) else None

    u = fits(0)
    if u is not None:
        return 0, u
    cols, thr = window(0)
    good = np.isfinite(cols) & ~thr
    if good.any():
        u_out = float(cols[good].min())
        bad = thr | ~(cols <= u_out + flat_tol)
        if bad[0] and bad[-1]:  # both edges off the wall: a bump, or a niche too narrow
            return None if thr.any() else (0, u_out)
        # away from the edge that is off the wall; with both edges on it, a gap: either way
        directions = (1,) if bad[0] else (-1,) if bad[-1] else (-1, 1)
    else:
        directions = (-1, 1)
    for k in range(1, n_slide + 1):
        for d in directions:
            u = fits(d * k)
            if u is not None and abs(u - u_contact) <= flat_tol:
                return d * k, u
    return None


class _WallFit:
    """Principal-axis fits of the wall boundary cells around one contact cell.

    A first fit uses the cells within ``window`` of the contact cell, Gaussian-weighted towards
    it. On a rasterised wall a short window sees about one step of the staircase, which tilts
    the fit by several degrees at small angles; so a line-like first fit is refined on the cells
    within 1.5 cells of its line, up to ``reach`` along it (the same straight wall, not the next
    one round a corner), unweighted.
    """

    def __init__(self, grid: OccupancyGrid, field: WallField, wr: int, wc: int, window: float, reach: float):
        res = grid.resolution
        self.res = res
        k = int(math.ceil(max(window, reach) / res))
        rlo, rhi = max(wr - k, 0), min(wr + k + 1, grid.rows)
        clo, chi = max(wc - k, 0), min(wc + k + 1, grid.cols)
        rr, cc = np.nonzero(field.boundary[rlo:rhi, clo:chi])
        self.window = window
        self.reach = reach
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
        self.contact = np.array(grid.cell_to_world(wr, wc))
        self.pts = np.vstack([np.asarray(bx, float), np.asarray(by, float)])  # (2, n)
        self.d2 = ((self.pts - self.contact[:, None]) ** 2).sum(axis=0)

    def normal(self, ref: np.ndarray):
        """(unit normal on the side of ``ref``, cells used) if the cells facing ``ref`` are line-like, else (None, n)."""
        if not self.ok:
            return None, 0
        facing = ref @ self.dirs > math.cos(math.radians(50))
        keep = (self.d2 <= self.window ** 2) & facing
        n_keep = int(keep.sum())
        if n_keep < 3:
            return None, n_keep
        pts = self.pts[:, keep]
        w = np.exp(-self.d2[keep] / (2 * (self.window / 2.5) ** 2))
        mean = np.average(pts, axis=1, weights=w)
        n = _minor_axis(pts - mean[:, None], w)
        if n is None:  # not line-like
            return None, n_keep
        if float(n @ ref) < 0:
            n = -n
        for _ in range(2):  # refine along the same straight wall
            t = np.array([-n[1], n[0]])
            rel = self.pts - mean[:, None]
            band = ((n @ self.dirs > math.cos(math.radians(35))) & (np.abs(n @ rel) <= 1.5 * self.res)
                    & (np.abs(t @ (self.pts - self.contact[:, None])) <= self.reach))
            if band.sum() < 5:
                break
            m2 = self.pts[:, band].mean(axis=1)
            n2 = _minor_axis(self.pts[:, band] - m2[:, None], None)
            if n2 is None or abs(float(n2 @ n)) < math.cos(math.radians(15)):
                break
            n, mean = (n2 if n2 @ n > 0 else -n2), m2
        return n / np.linalg.norm(n), n_keep


def _minor_axis(centred: np.ndarray, weights) -> np.ndarray | None:
    """Unit minor principal axis of 2-D points (2, n), or None when they are not line-like (the
    major variance at most 4x the minor)."""
    cov = np.cov(centred, aweights=weights)
    evals, evecs = np.linalg.eigh(cov)
    if not evals[1] > 4.0 * max(evals[0], 1e-12):
        return None
    return evecs[:, 0]


def _corner_depth(grid: OccupancyGrid, at: np.ndarray, normal: np.ndarray, tangent: np.ndarray, half: float,
                  u_out: float) -> float:
    """Depth behind ``at`` (along -normal) of the outermost corner of an occupied cell whose
    corner lies within ``half`` m of ``at`` along ``tangent``, where it stands more than 1 mm out
    of the plane at depth ``u_out`` (else ``u_out``: on a flat or staircased wall the columns'
    surface is exact to a millimetre, and nothing moves)."""
    res = grid.resolution
    k = int(math.ceil((half + abs(u_out) + res) / res)) + 1
    r0, c0 = grid.world_to_cell(float(at[0]), float(at[1]))
    rlo, rhi = max(r0 - k, 0), min(r0 + k + 1, grid.rows)
    clo, chi = max(c0 - k, 0), min(c0 + k + 1, grid.cols)
    rr, cc = np.nonzero(grid.occupied[rlo:rhi, clo:chi])
    if len(rr) == 0:
        return u_out
    rr, cc = rr + rlo, cc + clo
    # the four corners of each cell, in grid coordinates (row, col) then in the world
    cr = np.concatenate([rr, rr, rr + 1, rr + 1]).astype(float)
    ccol = np.concatenate([cc, cc + 1, cc, cc + 1]).astype(float)
    wx, wy = grid.grid_to_world_continuous(cr, ccol)
    d = np.stack([np.asarray(wx) - at[0], np.asarray(wy) - at[1]], axis=1)
    u = -(d @ normal)
    s = d @ tangent
    sel = (np.abs(s) < half - 1e-4) & (u > -1e-9) & (u < u_out + res)  # a wall the object slid up to touches its edge
    if not sel.any():
        return u_out
    u_min = float(u[sel].min())
    return u_min if u_min < u_out - 1e-3 else u_out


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
