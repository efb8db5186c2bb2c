"""Exploration points from the static map, and a short tour through them.

Two methods:

- ``coverage`` (ours): every wall surface the robot can see must be seen by the camera from
  at most ``max_range`` (2.5 m) at a frontal-enough angle at least once. Candidate viewpoints are
  reachable free cells on a lattice; the visibility of wall-surface cells from each is computed by
  ray casting on the grid; a greedy set cover picks the viewpoints; each point gets the look
  headings that bring its walls into the camera's field of view; the points are ordered into a
  short tour (networkx's TSP approximation over costmap path lengths).
- ``original`` (the report's method, kept for comparison): Harris corners of the walls, Delaunay
  triangles over them, triangle centres in free space, clustered at 0.9 m, pushed off walls.

All positions in the map frame (m); headings in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from navigation.grid import OccupancyGrid
from robot_api.geometry import wrap_angle
from robot_api.platform import ROBOT_RADIUS


@dataclass(frozen=True)
class ExplorationParams:
    robot_radius: float = ROBOT_RADIUS
    clearance: float = 0.12  # extra free space around a viewpoint beyond the robot radius (m)
    spacing: float = 0.30  # candidate lattice step (m)
    max_range: float = 2.5  # walls count as seen from at most this far (m)
    min_range: float = 0.4  # ... and at least this far (the camera's near limit for faces)
    max_incidence: float = math.radians(65)  # angle between the view ray and the wall normal
    fov: float = math.radians(60)  # usable horizontal field of view for look headings
    ray_step: float = 1.0  # degrees between visibility rays
    target_coverage: float = 0.995
    merge_headings: float = math.radians(6)  # margin kept inside the field of view


@dataclass(frozen=True, eq=False)
class ExplorationPoint:
    x: float
    y: float
    headings: tuple[float, ...]  # where to look from here (rad), in order
    covers: int  # wall cells first seen from here


@dataclass(frozen=True, eq=False)
class Tour:
    points: tuple[ExplorationPoint, ...]
    wall_cells: int  # wall-surface cells that should be seen
    covered: int  # of those, seen from the points
    length: float  # m, path length from the start through the points (costmap paths)
    method: str = "coverage"
    extra: dict = field(default_factory=dict)

    @property
    def coverage(self) -> float:
        return self.covered / self.wall_cells if self.wall_cells else 1.0


def reachable_free(grid: OccupancyGrid, start: tuple[float, float] | None, *, radius: float) -> np.ndarray:
    """Cells where a disc of ``radius`` fits (no occupied or unknown cell within), connected to
    ``start`` (the component containing it, or the largest one when start is None or blocked)."""
    blocked = ~grid.free
    dist = ndimage.distance_transform_edt(~blocked) * grid.resolution
    ok = dist > radius
    lab, n = ndimage.label(ok)
    if n == 0:
        return ok
    keep = 0
    if start is not None:
        r, c = grid.world_to_cell(*start)
        if grid.in_bounds(r, c) and lab[r, c] > 0:
            keep = lab[r, c]
    if keep == 0:
        sizes = ndimage.sum(ok, lab, index=np.arange(1, n + 1))
        keep = int(np.argmax(sizes)) + 1
    return lab == keep


def wall_surface(grid: OccupancyGrid, reachable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wall-surface cells: occupied cells 4-adjacent to free space that the robot's free space
    can see (within the reachable region's dilation); with their outward normals (unit, world).

    Returns:
        (cells (N, 2) of row, col; normals (N, 2) of nx, ny).
    """
    occ = grid.occupied
    free = grid.free
    four = ndimage.generate_binary_structure(2, 1)
    near_free = ndimage.binary_dilation(free, structure=four) & occ
    # only walls facing the region the robot can reach (not the outer faces of outer walls)
    region = ndimage.binary_dilation(reachable, iterations=int(math.ceil(3.0 / grid.resolution)))
    cells = np.argwhere(near_free & region)
    sm = ndimage.gaussian_filter(occ.astype(float), 1.5)
    gr, gc = np.gradient(sm)
    lx, ly = -gc[cells[:, 0], cells[:, 1]], gr[cells[:, 0], cells[:, 1]]
    yaw = grid.origin[2]
    nx = math.cos(yaw) * lx - math.sin(yaw) * ly
    ny = math.sin(yaw) * lx + math.cos(yaw) * ly
    norm = np.hypot(nx, ny) + 1e-12
    return cells, np.column_stack([nx / norm, ny / norm])


def visibility(grid: OccupancyGrid, viewpoints: np.ndarray, cells: np.ndarray, normals: np.ndarray,
               params: ExplorationParams) -> list[np.ndarray]:
    """For each viewpoint (x, y), the indices of wall-surface cells it sees within range and
    incidence. Rays are cast on the grid at ``ray_step`` degrees, quarter-cell steps."""
    res = grid.resolution
    index = -np.ones(grid.shape, dtype=np.int64)
    index[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    angles = np.radians(np.arange(0.0, 360.0, params.ray_step))
    steps = np.arange(res / 4, params.max_range + res, res / 4)
    ca, sa = np.cos(angles), np.sin(angles)
    cx, cy = grid.cell_to_world(cells[:, 0], cells[:, 1])
    blocking = ~grid.free
    out = []
    for vx, vy in viewpoints:
        px = vx + ca[:, None] * steps[None, :]
        py = vy + sa[:, None] * steps[None, :]
        r, c = grid.world_to_cell(px, py)
        inside = grid.in_bounds(r, c)
        r = np.where(inside, r, 0)
        c = np.where(inside, c, 0)
        hit = blocking[r, c] | ~inside
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
        ok = first >= 0
        hr, hc = r[ok, first[ok]], c[ok, first[ok]]
        idx = index[hr, hc]
        idx = np.unique(idx[idx >= 0])
        if len(idx):
            dx, dy = cx[idx] - vx, cy[idx] - vy
            d = np.hypot(dx, dy)
            cosi = -(dx * normals[idx, 0] + dy * normals[idx, 1]) / np.maximum(d, 1e-9)
            keep = (d <= params.max_range) & (d >= params.min_range) & (cosi >= math.cos(params.max_incidence))
            idx = idx[keep]
        out.append(idx)
    return out


def _look_headings(vx: float, vy: float, targets_xy: np.ndarray, fov: float, merge: float) -> tuple[float, ...]:
    """Headings that bring every target into a ``fov`` wide view: greedy arc cover of bearings."""
    if len(targets_xy) == 0:
        return ()
    b = np.sort(np.mod(np.arctan2(targets_xy[:, 1] - vy, targets_xy[:, 0] - vx), 2 * np.pi))
    # start the sweep after the widest gap so no arc straddles it needlessly
    gaps = np.diff(np.concatenate([b, [b[0] + 2 * np.pi]]))
    start = (int(np.argmax(gaps)) + 1) % len(b)
    order = np.concatenate([b[start:], b[:start] + 2 * np.pi])
    heads = []
    i = 0
    while i < len(order):
        lo = order[i]
        j = i
        while j + 1 < len(order) and order[j + 1] - lo <= fov - merge:
            j += 1
        heads.append(wrap_angle((lo + order[j]) / 2.0))
        i = j + 1
    return tuple(heads)


def path_lengths(grid: OccupancyGrid, reachable: np.ndarray, sources: list[tuple[float, float]]) -> np.ndarray:
    """Geodesic distances (m) between the points through reachable cells (8-connected Dijkstra,
    scipy.sparse.csgraph), as a symmetric matrix."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    rows, cols = grid.shape
    ids = -np.ones(grid.shape, dtype=np.int64)
    rr, cc = np.nonzero(reachable)
    ids[rr, cc] = np.arange(len(rr))
    src, dst, w = [], [], []
    for dr, dc, cost in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2)), (1, -1, math.sqrt(2))):
        r2, c2 = rr + dr, cc + dc
        ok = (r2 >= 0) & (r2 < rows) & (c2 >= 0) & (c2 < cols)
        ok[ok] &= reachable[r2[ok], c2[ok]]
        if dr and dc:  # no corner cutting
            ok[ok] &= reachable[rr[ok] + dr, cc[ok]] & reachable[rr[ok], cc[ok] + dc]
        src.append(ids[rr[ok], cc[ok]])
        dst.append(ids[r2[ok], c2[ok]])
        w.append(np.full(ok.sum(), cost * grid.resolution))
    n = len(rr)
    m = csr_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(n, n))
    nodes = []
    for x, y in sources:
        r, c = grid.world_to_cell(x, y)
        if not (grid.in_bounds(r, c) and reachable[r, c]):
            # snap to the nearest reachable cell
            d = (rr - r) ** 2 + (cc - c) ** 2
            k = int(np.argmin(d))
            r, c = rr[k], cc[k]
        nodes.append(int(ids[r, c]))
    dist = dijkstra(m, directed=False, indices=nodes)
    return dist[:, nodes]


def order_tour(dist: np.ndarray) -> list[int]:
    """A short open tour starting at node 0 through all nodes (networkx Christofides-style TSP
    approximation on the metric closure, then cut into a path from node 0 and 2-opt improved)."""
    import networkx as nx

    n = len(dist)
    if n <= 2:
        return list(range(n))
    g = nx.Graph()
    for i in range(n):
        for j in range(i + 1, n):
            g.add_edge(i, j, weight=float(dist[i, j]))
    cycle = nx.approximation.traveling_salesman_problem(g, cycle=True, method=nx.approximation.christofides)
    cycle = cycle[:-1]
    k = cycle.index(0)
    cycle = cycle[k:] + cycle[:k]
    # open path from 0: drop the most expensive edge of the cycle when it's cheaper to
    best = cycle
    rev = [0] + cycle[1:][::-1]
    if _path_len(rev, dist) < _path_len(best, dist):
        best = rev
    return _two_opt(best, dist)


def _path_len(order, dist) -> float:
    return float(sum(dist[a, b] for a, b in zip(order, order[1:])))


def _two_opt(order: list[int], dist: np.ndarray, max_rounds: int = 50) -> list[int]:
    order = list(order)
    n = len(order)
    for _ in range(max_rounds):
        improved = False
        for i in range(1, n - 1):
            for j in range(i + 1, n):
                a, b = order[i - 1], order[i]
                c = order[j]
                d = order[j + 1] if j + 1 < n else None
                before = dist[a, b] + (dist[c, d] if d is not None else 0.0)
                after = dist[a, c] + (dist[b, d] if d is not None else 0.0)
                if after < before - 1e-9:
                    order[i:j + 1] = order[i:j + 1][::-1]
                    improved = True
        if not improved:
            break
    return order


def coverage_points(grid: OccupancyGrid, start: tuple[float, float], params: ExplorationParams | None = None) -> Tour:
    """Our exploration: greedy viewpoint set cover of the wall surfaces, then a short tour."""
    p = params or ExplorationParams()
    reach = reachable_free(grid, start, radius=p.robot_radius + p.clearance)
    cells, normals = wall_surface(grid, reach)
    # candidates on a lattice over the reachable cells
    k = max(1, int(round(p.spacing / grid.resolution)))
    rr, cc = np.nonzero(reach)
    sel = (rr % k == 0) & (cc % k == 0)
    cx, cy = grid.cell_to_world(rr[sel], cc[sel])
    cands = np.column_stack([cx, cy])
    if len(cands) == 0 or len(cells) == 0:
        return Tour((), len(cells), 0, 0.0)
    vis = visibility(grid, cands, cells, normals, p)
    seeable = np.zeros(len(cells), dtype=bool)
    for v in vis:
        seeable[v] = True
    target = int(seeable.sum())
    covered = np.zeros(len(cells), dtype=bool)
    chosen: list[tuple[int, np.ndarray]] = []
    while covered.sum() < p.target_coverage * target:
        gains = np.array([np.count_nonzero(~covered[v]) for v in vis])
        best = int(np.argmax(gains))
        if gains[best] == 0:
            break
        new = vis[best][~covered[vis[best]]]
        covered[new] = True
        chosen.append((best, new))
    wx, wy = grid.cell_to_world(cells[:, 0], cells[:, 1])
    pts = []
    for ci, new in chosen:
        vx, vy = cands[ci]
        heads = _look_headings(vx, vy, np.column_stack([wx[new], wy[new]]), p.fov, p.merge_headings)
        pts.append(ExplorationPoint(float(vx), float(vy), heads, int(len(new))))
    dist = path_lengths(grid, reach, [tuple(start)] + [(q.x, q.y) for q in pts])
    order = order_tour(dist)
    length = _path_len(order, dist)
    ordered = tuple(pts[i - 1] for i in order[1:])
    return Tour(ordered, len(cells), int(covered.sum()), length, "coverage",
                {"seeable": target, "candidates": len(cands)})


def original_points(grid: OccupancyGrid, start: tuple[float, float], params: ExplorationParams | None = None,
                    *, cluster: float = 0.9, headings: int = 8) -> Tour:
    """The report's method: Harris corners of the wall image, Delaunay triangulation of the corners,
    triangle centres that lie in reachable space, clustered at ``cluster`` m and pushed off walls;
    ordered by the same tour step so tour lengths compare fairly. Each point spins: ``headings``
    evenly spaced looks (8: every 45 degrees, so a 60 degree camera sees all around with 15
    degrees of overlap; at least ``ceil(360 / fov)`` are needed)."""
    import cv2
    from scipy.spatial import Delaunay

    p = params or ExplorationParams()
    reach = reachable_free(grid, start, radius=p.robot_radius + p.clearance)
    img = grid.occupied.astype(np.float32)
    harris = cv2.cornerHarris(img, blockSize=3, ksize=3, k=0.04)
    rr, cc = np.nonzero(harris > 0.01 * harris.max())
    cells, normals = wall_surface(grid, reach)
    if len(rr) < 3:
        return Tour((), len(cells), 0, 0.0, "original")
    xs, ys = grid.cell_to_world(rr, cc)
    corners = np.unique(np.column_stack([xs, ys]).round(3), axis=0)
    tri = Delaunay(corners)
    centres = corners[tri.simplices].mean(axis=1)
    r2, c2 = grid.world_to_cell(centres[:, 0], centres[:, 1])
    ok = grid.in_bounds(r2, c2)
    ok[ok] &= reach[r2[ok], c2[ok]]
    centres = centres[ok]
    # greedy clustering at `cluster` m
    pts = []
    used = np.zeros(len(centres), dtype=bool)
    for i in range(len(centres)):
        if used[i]:
            continue
        d = np.hypot(*(centres - centres[i]).T)
        grp = (~used) & (d < cluster)
        used |= grp
        m = centres[grp].mean(axis=0)
        r, c = grid.world_to_cell(*m)
        if not (grid.in_bounds(r, c) and reach[r, c]):  # pushed back onto reachable space
            rr2, cc2 = np.nonzero(reach)
            k = int(np.argmin((rr2 - r) ** 2 + (cc2 - c) ** 2))
            m = np.array(grid.cell_to_world(rr2[k], cc2[k]))
        pts.append(m)
    if not pts:
        return Tour((), len(cells), 0, 0.0, "original")
    pts = np.array(pts)
    vis = visibility(grid, pts, cells, normals, p)
    covered = np.zeros(len(cells), dtype=bool)
    for v in vis:
        covered[v] = True
    dist = path_lengths(grid, reach, [tuple(start)] + [tuple(q) for q in pts])
    order = order_tour(dist)
    heads = tuple(wrap_angle(k * 2 * math.pi / headings) for k in range(headings))
    ordered = tuple(ExplorationPoint(float(pts[i - 1][0]), float(pts[i - 1][1]), heads, 0) for i in order[1:])
    return Tour(ordered, len(cells), int(covered.sum()), _path_len(order, dist), "original")


def tour_coverage(grid: OccupancyGrid, poses: np.ndarray, params: ExplorationParams | None = None,
                  *, start: tuple[float, float] | None = None) -> float:
    """Fraction of the seeable wall-surface cells seen within range by a camera at the given poses
    (x, y, heading) with field of view ``params.fov``: an independent check of a tour."""
    p = params or ExplorationParams()
    st = start if start is not None else (float(poses[0][0]), float(poses[0][1]))
    reach = reachable_free(grid, st, radius=p.robot_radius + p.clearance)
    cells, normals = wall_surface(grid, reach)
    if len(cells) == 0:
        return 1.0
    rr, cc = np.nonzero(reach)
    k = max(1, int(round(p.spacing / grid.resolution)))
    sel = (rr % k == 0) & (cc % k == 0)
    cx, cy = grid.cell_to_world(rr[sel], cc[sel])
    seeable = np.zeros(len(cells), dtype=bool)
    for v in visibility(grid, np.column_stack([cx, cy]), cells, normals, p):
        seeable[v] = True
    wx, wy = grid.cell_to_world(cells[:, 0], cells[:, 1])
    seen = np.zeros(len(cells), dtype=bool)
    views = visibility(grid, np.asarray(poses)[:, :2], cells, normals, p)
    for (x, y, h), v in zip(poses, views):
        if len(v) == 0:
            continue
        bearing = np.arctan2(wy[v] - y, wx[v] - x)
        inside = np.abs(np.remainder(bearing - h + np.pi, 2 * np.pi) - np.pi) <= p.fov / 2
        seen[v[inside]] = True
    return float((seen & seeable).sum() / max(seeable.sum(), 1))
