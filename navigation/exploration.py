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
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import ndimage

from navigation.grid import OccupancyGrid
from robot_api.geometry import wrap_angle
from robot_api.platform import ROBOT_RADIUS


@dataclass(frozen=True)
class ViewModel:
    """Where one detector finds its objects, for planning views (m, rad).

    Attributes:
        min_range, max_range: camera-to-target distance (m).
        max_incidence: largest angle between the view ray and the wall normal (walls only).
        moving: found in frames taken while driving (``ExplorationParams.drive_credit``).
    """

    min_range: float
    max_range: float
    max_incidence: float = math.pi / 2
    moving: bool = True

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_range < self.max_range:
            raise ValueError(f"ViewModel range {self.min_range}-{self.max_range}: expected 0 <= min < max")


#: Measured by rendering every face, ring and well of the default world from 0.6-3.4 m and 0-75
#: degrees off the wall normal and running each detector on one frame (README, Benchmarks):
#: faces 0.6-2.6 m up to 55 degrees (none at 65), rings 0.6-2.2 m up to 65 degrees (none at 2.6 m:
#: the ring detector cuts depth at 2.5 m; none at 75 degrees), wells 0.6-2.6 m from any side. The
#: planning models keep a margin inside those figures. Rings are not credited to frames taken
#: while driving: their band is a few pixels wide, and the turn a pair of a driving camera may have
#: (``services.max_pair_turn``, 3 px) spoils its depth; the default world's first tour found 2 of
#: its 5 rings with them credited, all 5 without.
FACE_VIEW = ViewModel(0.6, 2.5, math.radians(50))
RING_VIEW = ViewModel(0.6, 2.2, math.radians(60), moving=False)
WELL_VIEW = ViewModel(0.6, 2.4)


@dataclass(frozen=True)
class ExplorationParams:
    """Parameters of the coverage tour (m, rad, s).

    Attributes:
        robot_radius, clearance: a viewpoint needs ``robot_radius + clearance`` of free space.
        spacing: candidate lattice step.
        faces, rings: the wall surfaces must be seen within each model once (faces on walls, rings
            hanging by them); wells: the open floor (a lattice of ``floor_spacing``) must be seen
            within it (None: not planned for).
        floor_spacing: open-floor places (a well's) every this many m.
        min_wall_length: walls shorter than this (a SLAM map's specks) are not to be seen: a
            face picture is 0.3 m wide.
        max_range, min_range, max_incidence: caps on every model (the second pass: nearer, more
            head-on); ``min_range`` is also the near limit of ``tour_coverage``.
        fov: usable horizontal field of view of one look (the camera's is about 75 degrees).
        ray_step: degrees between visibility rays.
        target_coverage: share of the seeable targets the tour must see.
        merge_headings: margin kept inside the field of view.
        redundant_stops: drop stops whose targets the other stops' looks (and the credited frames
            while driving) already see.
        drive_credit: credit the frames the camera takes while driving between stops (only where
            the robot's camera streams while moving); frame_spacing (m between such frames) and
            drive_fov (their usable field of view); a target counts as seen by them once it is in
            ``drive_frames`` of them (one frame confirms nothing: the face tracker confirms on 4
            sightings; on the --hard seed 2 arena a pillar's side credited to single frames
            while driving was never confirmed).
        speed, stop_time, look_time, turn_rate: the time model of a tour: path length / speed,
            plus stop_time per stop, plus look_time per heading and the turns at turn_rate.
        time_reserve: what a tour leaves of the time left to the mission (``NextPoint``: a tour
            expected to take longer than the time left less this visits its least seeing points
            last).
        max_drop_trials: stops tried for dropping at most (an iteration budget: the tour stays
            the same on any machine; the rest is bounded by the map).
        patch_size, patch_share: besides ``target_coverage`` of each detector's targets, every
            patch of wall (``wall_patches``: ``patch_size`` squares of one wall's side, a picture's
            width) gets ``patch_share`` of its seeable cells seen. The share alone leaves out
            what is costliest to see, which is where hard placements are: the far side of a
            post, a nook (a face on a pillar's side was never in view, ``--hard`` seed 2).
        post_extent, post_share: a post's patches (an occupied component at most ``post_extent``
            wide) get ``post_share`` of their cells seen: on a round post each cell faces its own
            way, and a picture there faces where its cell does (a third of a pillar's quarter was
            seen from 67 degrees off the picture's normal on that arena).
    """

    robot_radius: float = ROBOT_RADIUS
    clearance: float = 0.12  # extra free space around a viewpoint beyond the robot radius (m)
    spacing: float = 0.30  # candidate lattice step (m)
    faces: ViewModel | None = FACE_VIEW
    rings: ViewModel | None = RING_VIEW
    wells: ViewModel | None = WELL_VIEW
    floor_spacing: float = 0.5  # m between open-floor targets (a well's place)
    min_wall_length: float = 0.3  # m: shorter occupied specks (SLAM noise) are no wall to see
    max_range: float = 3.0  # cap on every model's range (m)
    min_range: float = 0.4  # floor on every model's near limit (m)
    max_incidence: float = math.radians(90)  # cap on the models' incidence
    fov: float = math.radians(60)  # usable horizontal field of view for look headings
    ray_step: float = 1.0  # degrees between visibility rays
    target_coverage: float = 0.97  # of each detector's seeable targets
    merge_headings: float = math.radians(6)  # margin kept inside the field of view
    redundant_stops: bool = True
    overcover: float = 0.01  # the cover's share beyond the target before stops are dropped
    drive_credit: bool = True
    frame_spacing: float = 0.15  # m between credited frames while driving
    drive_fov: float = math.radians(50)
    drive_frames: int = 4  # frames while driving a target must be in to count as seen (a face track confirms on 4)
    # the time model, roughly as the default mission drives (its first four points)
    speed: float = 0.25  # m/s average along the tour's path
    stop_time: float = 6.0  # s per stop (slowing down, the final approach)
    look_time: float = 1.0  # s at each heading (the 0.8 s dwell, settling)
    turn_rate: float = 0.8  # rad/s turning between headings (ramps included)
    max_drop_trials: int = 2000
    time_reserve: float = 240.0  # s of the budget kept for the story after a tour (dialogues, coin, ring)
    patch_size: float = 0.3  # m: a picture's width; every such patch of wall is seen in part
    patch_share: float = 0.34  # of each patch's seeable cells (a third), per wall model
    post_extent: float = 0.7  # m: an occupied component at most this wide is a post ...
    post_share: float = 1.0  # ... and its patches get this share seen (a picture on a round post faces where its cell does)

    def models(self) -> list[tuple[str, str, "ViewModel"]]:
        """(name, surface, model) of each planned detector, the caps applied."""
        out = []
        for name, surface, m in (("faces", "wall", self.faces), ("rings", "wall", self.rings),
                                 ("wells", "floor", self.wells)):
            if m is not None:
                out.append((name, surface, ViewModel(max(m.min_range, self.min_range),
                                                     max(min(m.max_range, self.max_range), max(m.min_range, self.min_range) + 1e-3),
                                                     min(m.max_incidence, self.max_incidence), m.moving)))
        return out


@dataclass(frozen=True, eq=False)
class ExplorationPoint:
    x: float
    y: float
    headings: tuple[float, ...]  # where to look from here (rad), in order
    covers: int  # targets (wall cells per detector, floor places) first seen from here
    targets: np.ndarray | None = None  # their indices in the tour's ``Targets`` (None: not known)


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


def lattice_points(grid: OccupancyGrid, mask: np.ndarray, spacing: float) -> np.ndarray:
    """(N, 2) map-frame centres (m) of the cells of ``mask`` on a lattice of about ``spacing`` m
    (every k-th row and column of the grid): the candidate viewpoints."""
    k = max(1, int(round(spacing / grid.resolution)))
    rr, cc = np.nonzero(mask)
    sel = (rr % k == 0) & (cc % k == 0)
    cx, cy = grid.cell_to_world(rr[sel], cc[sel])
    return np.column_stack([cx, cy])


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


def wall_surface(grid: OccupancyGrid, reachable: np.ndarray, *, min_length: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Wall-surface cells: occupied cells 4-adjacent to free space that the robot's free space
    can see (within the reachable region's dilation); with their outward normals (unit, world).
    With ``min_length``, only cells of occupied components (8-connected) at least that long (the
    larger side of their bounding box): a SLAM map's specks carry no picture and no ring.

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
    if min_length > 0 and len(cells):
        lab, n = ndimage.label(occ, structure=np.ones((3, 3)))
        ext = np.array([max(a.stop - a.start, b.stop - b.start) for a, b in ndimage.find_objects(lab)]) * grid.resolution
        cells = cells[ext[lab[cells[:, 0], cells[:, 1]] - 1] >= min_length]
    sm = ndimage.gaussian_filter(occ.astype(float), 1.5)
    gr, gc = np.gradient(sm)
    lx, ly = -gc[cells[:, 0], cells[:, 1]], gr[cells[:, 0], cells[:, 1]]
    yaw = grid.origin[2]
    nx = math.cos(yaw) * lx - math.sin(yaw) * ly
    ny = math.sin(yaw) * lx + math.cos(yaw) * ly
    norm = np.hypot(nx, ny) + 1e-12
    return cells, np.column_stack([nx / norm, ny / norm])


def wall_model(params: ExplorationParams) -> ViewModel:
    """The wall model ``tour_coverage`` and the original method are judged by: the faces' (the
    strictest on incidence), caps applied; without faces, the caps alone."""
    for name, surface, m in params.models():
        if name == "faces":
            return m
    return ViewModel(params.min_range, params.max_range, params.max_incidence)


def visibility(grid: OccupancyGrid, viewpoints: np.ndarray, cells: np.ndarray, normals: np.ndarray,
               params: ExplorationParams, model: ViewModel | None = None) -> list[np.ndarray]:
    """For each viewpoint (x, y), the indices of wall-surface cells it sees within the range and
    incidence of ``model`` (default ``wall_model(params)``). Rays are cast on the grid at
    ``ray_step`` degrees, quarter-cell steps."""
    m = model or wall_model(params)
    res = grid.resolution
    index = -np.ones(grid.shape, dtype=np.int64)
    index[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    angles = np.radians(np.arange(0.0, 360.0, params.ray_step))
    steps = np.arange(res / 4, m.max_range + res, res / 4)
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
            keep = (d <= m.max_range) & (d >= m.min_range) & (cosi >= math.cos(m.max_incidence))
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


def order_tour(dist: np.ndarray, *, method: str = "auto") -> list[int]:
    """A short open tour starting at node 0 through all nodes (networkx Christofides-style TSP
    approximation on the metric closure, then cut into a path from node 0 and 2-opt improved)."""
    import networkx as nx

    n = len(dist)
    if n <= 2:
        return list(range(n))
    if n > 60 and method != "christofides":  # its matching grows fast: nearest neighbour, then 2-opt
        left = set(range(1, n))
        order = [0]
        while left:
            last = order[-1]
            nxt = min(left, key=lambda j: (dist[last, j], j))
            order.append(nxt)
            left.remove(nxt)
        return _two_opt(order, dist)
    g = nx.Graph()
    for i in range(n):
        for j in range(i + 1, n):
            g.add_edge(i, j, weight=float(dist[i, j]))
    cycle = nx.approximation.traveling_salesman_problem(g, cycle=True, method=nx.approximation.christofides)
    # (networkx's TSP walks the metric closure: a node may come twice where float sums tie)
    cycle = list(dict.fromkeys(cycle))
    cycle += [i for i in range(n) if i not in set(cycle)]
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
    """2-opt on an open path from ``order[0]``: for each edge, the best reversal after it (numpy
    over the candidates), until no reversal shortens the path."""
    order = list(order)
    n = len(order)
    if n < 3:
        return order
    for _ in range(max_rounds):
        improved = False
        for i in range(1, n - 1):
            o = np.asarray(order)
            a, b = o[i - 1], o[i]
            js = np.arange(i + 1, n)
            c = o[js]
            d = np.where(js + 1 < n, o[np.minimum(js + 1, n - 1)], -1)
            has_d = d >= 0
            dd = np.where(has_d, d, 0)
            before = dist[a, b] + np.where(has_d, dist[c, dd], 0.0)
            after = dist[a, c] + np.where(has_d, dist[b, dd], 0.0)
            gain = before - after
            k = int(np.argmax(gain))
            if gain[k] > 1e-9:
                j = int(js[k])
                order[i:j + 1] = order[i:j + 1][::-1]
                improved = True
        if not improved:
            break
    return order


@dataclass(frozen=True, eq=False)
class Targets:
    """What a tour must see: wall-surface cells once per wall model (faces, rings) and open-floor
    places (wells). Index ``i`` is target ``i`` in every array.

    Attributes:
        xy: (N, 2) positions (m, map frame); normals: (N, 2) outward wall normals (0 for floor).
        kind: (N,) index into ``names``; cell: (N,) the wall cell's index in ``cells`` (walls)
            or the floor place's index (floor).
        rmin, rmax, cos_inc: (N,) each target's model.
        cells: (M, 2) wall-surface cells (row, col); floor: (K, 2) floor place cells (row, col).
        seeable: (N,) bool, seen from some candidate viewpoint of the planner.
        moving: (N,) bool, its model finds it in frames taken while driving (None: every one).
    """

    names: tuple[str, ...]
    surfaces: tuple[str, ...]
    xy: np.ndarray
    normals: np.ndarray
    kind: np.ndarray
    cell: np.ndarray
    rmin: np.ndarray
    rmax: np.ndarray
    cos_inc: np.ndarray
    cells: np.ndarray
    floor: np.ndarray
    seeable: np.ndarray | None = None
    moving: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.xy)


def floor_places(grid: OccupancyGrid, reachable: np.ndarray, *, spacing: float, reach_out: float = 0.6,
                 min_wall: float = 0.2) -> np.ndarray:
    """Open-floor places where a well could stand: free cells on a ``spacing`` lattice at least
    ``min_wall`` from any non-free cell, within ``reach_out`` of where the robot can stand.
    Returns (K, 2) cells (row, col)."""
    dist = ndimage.distance_transform_edt(grid.free) * grid.resolution
    near = ndimage.distance_transform_edt(~reachable) * grid.resolution <= reach_out
    k = max(1, int(round(spacing / grid.resolution)))
    rr, cc = np.nonzero((dist >= min_wall) & near)
    sel = (rr % k == k // 2) & (cc % k == k // 2)
    return np.column_stack([rr[sel], cc[sel]])


def wall_patches(grid: OccupancyGrid, targets: Targets, size: float, *, post_extent: float | None = None):
    """Each target's patch of wall (-1 for floor places): its wall model, its occupied component
    (8-connected: a post is its own), the quarter its outward normal points to (the sides of a
    post or a pillar are apart) and its ``size`` square of the map. Ids 0..P-1, deterministic.
    With ``post_extent``: also, per target, whether its component is a post (at most that wide);
    returns (ids, post)."""
    out = -np.ones(len(targets), dtype=np.int64)
    post = np.zeros(len(targets), dtype=bool)
    wall = np.array([targets.surfaces[k] == "wall" for k in targets.kind], dtype=bool) if len(targets) else \
        np.zeros(0, dtype=bool)
    if not wall.any():
        return out if post_extent is None else (out, post)
    lab, _ = ndimage.label(grid.occupied, structure=np.ones((3, 3)))
    cells = targets.cells[targets.cell[wall]]
    comp = lab[cells[:, 0], cells[:, 1]]
    if post_extent is not None:
        ext = np.array([max(a.stop - a.start, b.stop - b.start) for a, b in ndimage.find_objects(lab)]) * grid.resolution
        post[wall] = ext[comp - 1] <= post_extent
    quarter = np.floor(np.mod(np.arctan2(targets.normals[wall, 1], targets.normals[wall, 0]) + math.pi / 4,
                              2 * math.pi) / (math.pi / 2)).astype(np.int64)
    bx = np.floor(targets.xy[wall, 0] / size).astype(np.int64)
    by = np.floor(targets.xy[wall, 1] / size).astype(np.int64)
    key = np.column_stack([targets.kind[wall], comp, quarter, bx, by])
    _, ids = np.unique(key, axis=0, return_inverse=True)
    out[wall] = ids.ravel()
    return out if post_extent is None else (out, post)


class _PatchNeed:
    """The patch rule of a cover (``ExplorationParams.patch_share``): how many seeable targets of
    each patch must be seen, and what a set of seen targets still lacks."""

    def __init__(self, patch: np.ndarray, seeable: np.ndarray, share: float, post: np.ndarray | None = None,
                 post_share: float | None = None):
        self.patch = patch
        self.ok = seeable & (patch >= 0)
        self.n = int(patch.max()) + 1 if len(patch) and patch.max() >= 0 else 0
        have = np.bincount(patch[self.ok], minlength=self.n)
        shares = np.full(self.n, share)
        if post is not None and post_share is not None and self.n:
            on_post = np.bincount(patch[self.ok & post], minlength=self.n) > 0
            shares[on_post] = max(share, post_share)
        self.need = np.where(have >= 2, np.ceil(shares * have - 1e-9), 0).astype(np.int64)

    def deficit(self, seen: np.ndarray) -> np.ndarray:
        got = np.bincount(self.patch[seen & self.ok], minlength=self.n)
        return np.maximum(self.need - got, 0)

    def short(self, seen: np.ndarray) -> bool:
        return self.n > 0 and bool(self.deficit(seen).any())

    def gain(self, new: np.ndarray, deficit: np.ndarray) -> int:
        """What newly seen targets ``new`` (ids) give towards ``deficit``."""
        pp = self.patch[new[self.ok[new]]]
        if len(pp) == 0:
            return 0
        u, c = np.unique(pp, return_counts=True)
        return int(np.minimum(deficit[u], c).sum())


def plan_targets(grid: OccupancyGrid, reachable: np.ndarray, params: ExplorationParams) -> Targets:
    """The targets of a tour on ``grid`` for the robot's reachable cells (see ``Targets``)."""
    cells, normals = wall_surface(grid, reachable, min_length=params.min_wall_length)
    floor = floor_places(grid, reachable, spacing=params.floor_spacing) if params.wells is not None \
        else np.zeros((0, 2), dtype=int)
    wx, wy = grid.cell_to_world(cells[:, 0], cells[:, 1]) if len(cells) else (np.zeros(0), np.zeros(0))
    fx, fy = grid.cell_to_world(floor[:, 0], floor[:, 1]) if len(floor) else (np.zeros(0), np.zeros(0))
    names, surfaces, parts = [], [], []
    for k, (name, surface, m) in enumerate(params.models()):
        names.append(name)
        surfaces.append(surface)
        if surface == "wall":
            n = len(cells)
            parts.append((np.column_stack([wx, wy]), normals, np.full(n, k), np.arange(n), m))
        else:
            n = len(floor)
            parts.append((np.column_stack([fx, fy]), np.zeros((n, 2)), np.full(n, k), np.arange(n), m))
    if not parts:
        z = np.zeros(0)
        return Targets((), (), np.zeros((0, 2)), np.zeros((0, 2)), z.astype(int), z.astype(int), z, z, z, cells, floor)
    xy = np.concatenate([q[0] for q in parts]).reshape(-1, 2)
    nm = np.concatenate([q[1] for q in parts]).reshape(-1, 2)
    kind = np.concatenate([q[2] for q in parts]).astype(int)
    cell = np.concatenate([q[3] for q in parts]).astype(int)
    rmin = np.concatenate([np.full(len(q[0]), q[4].min_range) for q in parts])
    rmax = np.concatenate([np.full(len(q[0]), q[4].max_range) for q in parts])
    cosi = np.concatenate([np.full(len(q[0]), math.cos(q[4].max_incidence)) for q in parts])
    moving = np.concatenate([np.full(len(q[0]), q[4].moving) for q in parts]).astype(bool)
    return Targets(tuple(names), tuple(surfaces), xy, nm, kind, cell, rmin, rmax, cosi, cells, floor, moving=moving)


class _Caster:
    """Ray casting of the targets from poses on one grid: what a camera at (x, y) sees of the
    targets (walls: the first blocking cell of a ray; floor places: cells a ray crosses before it),
    within each target's model."""

    def __init__(self, grid: OccupancyGrid, targets: Targets, params: ExplorationParams):
        self.grid, self.t, self.p = grid, targets, params
        self.blocking = ~grid.free
        self.reach = float(targets.rmax.max()) if len(targets) else 0.0
        self.step = grid.resolution / 2
        self.steps = np.arange(self.step, self.reach + grid.resolution, self.step)
        self.wall_index = -np.ones(grid.shape, dtype=np.int64)
        self.floor_index = -np.ones(grid.shape, dtype=np.int64)
        c = targets.cells
        if len(c):
            self.wall_index[c[:, 0], c[:, 1]] = np.arange(len(c))
        f = targets.floor
        for dr in (-1, 0, 1):  # a floor place is crossed where a ray crosses its 3x3 cells
            for dc in (-1, 0, 1):
                if len(f):
                    r = np.clip(f[:, 0] + dr, 0, grid.rows - 1)
                    cc = np.clip(f[:, 1] + dc, 0, grid.cols - 1)
                    self.floor_index[r, cc] = np.arange(len(f))
        # target ids by (kind, cell index)
        self.by_kind = {}
        for k in range(len(targets.names)):
            sel = np.nonzero(targets.kind == k)[0]
            self.by_kind[k] = sel  # ids in cell order (built in that order)
        # rays as integer cell offsets from a cell centre, one row per angle (multiples of the ray
        # step): a pose is cast from its cell's centre, on a grid padded with blocking cells
        self.st = math.radians(params.ray_step)
        self.n_angles = int(round(2 * math.pi / self.st))
        ang = np.arange(self.n_angles) * self.st
        r0, c0 = grid.world_to_grid_continuous(0.0, 0.0)
        rr, cc = grid.world_to_grid_continuous(np.cos(ang)[:, None] * self.steps[None, :],
                                               np.sin(ang)[:, None] * self.steps[None, :])
        self.dr = np.floor(0.5 + (rr - r0)).astype(np.int64)
        self.dc = np.floor(0.5 + (cc - c0)).astype(np.int64)
        self.pad = int(max(np.abs(self.dr).max(), np.abs(self.dc).max())) + 1 if self.dr.size else 1
        P = self.pad
        self.blocking_p = np.pad(self.blocking, P, constant_values=True).ravel()
        self.wall_p = np.pad(self.wall_index, P, constant_values=-1).ravel()
        self.floor_p = np.pad(self.floor_index, P, constant_values=-1).ravel()
        self.width_p = grid.cols + 2 * P
        self.flat = self.dr * self.width_p + self.dc  # flat offsets into the padded grid
        self.has_floor = bool(len(targets.floor))

    def see(self, x: float, y: float, heading: float | None = None, fov: float = 2 * math.pi,
            ray_step_deg: float | None = None) -> np.ndarray:
        """Target ids seen from (x, y) (cast from its cell's centre); with a heading, within ``fov``
        about it. ``ray_step_deg``: another angular step than the planner's (slower)."""
        g, t = self.grid, self.t
        if len(t) == 0:
            return np.zeros(0, dtype=np.int64)
        if ray_step_deg is not None and abs(math.radians(ray_step_deg) - self.st) > 1e-12:
            return self._see_general(x, y, heading, fov, math.radians(ray_step_deg))
        if heading is None or fov >= 2 * math.pi:
            rows = np.arange(self.n_angles)
        else:  # the same angles as the all-round cast: what a look sees is what the all-round view
            # saw in its field (the cover stays exact)
            lo = math.ceil((heading - fov / 2) / self.st - 1e-9)
            hi = math.floor((heading + fov / 2) / self.st + 1e-9)
            rows = np.mod(np.arange(lo, hi + 1), self.n_angles)
        r0, c0 = g.world_to_cell(x, y)
        if not g.in_bounds(r0, c0):
            return np.zeros(0, dtype=np.int64)
        idx = self.flat[rows] + ((r0 + self.pad) * self.width_p + c0 + self.pad)
        hit = self.blocking_p[idx]
        anyhit = hit.any(axis=1)
        first = np.where(anyhit, hit.argmax(axis=1), hit.shape[1])
        wall = self.wall_p[idx[anyhit, first[anyhit]]]
        wall = np.unique(wall[wall >= 0])
        if self.has_floor:
            before = np.arange(hit.shape[1])[None, :] < first[:, None]
            fl = self.floor_p[idx[before]]
            fl = np.unique(fl[fl >= 0])
        else:
            fl = np.zeros(0, dtype=np.int64)
        cx, cy = g.cell_to_world(r0, c0)
        return self._filter(float(cx), float(cy), wall, fl, heading, fov)

    def _see_general(self, x, y, heading, fov, st) -> np.ndarray:
        g = self.grid
        if heading is None or fov >= 2 * math.pi:
            angles = np.arange(0.0, 2 * math.pi, st)
        else:
            angles = np.arange(math.ceil((heading - fov / 2) / st - 1e-9), math.floor((heading + fov / 2) / st + 1e-9) + 1) * st
        ca, sa = np.cos(angles), np.sin(angles)
        px = x + ca[:, None] * self.steps[None, :]
        py = y + sa[:, None] * self.steps[None, :]
        r, c = g.world_to_cell(px, py)
        inside = (r >= 0) & (r < g.rows) & (c >= 0) & (c < g.cols)
        r = np.where(inside, r, 0)
        c = np.where(inside, c, 0)
        hit = self.blocking[r, c] | ~inside
        anyhit = hit.any(axis=1)
        first = np.where(anyhit, hit.argmax(axis=1), len(self.steps))
        okw = anyhit
        wall = self.wall_index[r[okw, first[okw]], c[okw, first[okw]]]
        wall = np.unique(wall[wall >= 0])
        before = np.arange(len(self.steps))[None, :] < first[:, None]
        fl = self.floor_index[r[before], c[before]]
        fl = np.unique(fl[fl >= 0])
        return self._filter(x, y, wall, fl, heading, fov)

    def _filter(self, x, y, wall, fl, heading, fov) -> np.ndarray:
        """Target ids of the wall cells and floor places hit, within each target's model."""
        t, out = self.t, []
        for k, surface in enumerate(t.surfaces):
            ids = self.by_kind[k][wall] if surface == "wall" else self.by_kind[k][fl]
            if len(ids):
                out.append(ids)
        if not out:
            return np.zeros(0, dtype=np.int64)
        ids = np.concatenate(out)
        dx, dy = t.xy[ids, 0] - x, t.xy[ids, 1] - y
        d = np.hypot(dx, dy)
        cosi = -(dx * t.normals[ids, 0] + dy * t.normals[ids, 1]) / np.maximum(d, 1e-9)
        wall_t = np.any(t.normals[ids] != 0, axis=1)
        keep = (d >= t.rmin[ids]) & (d <= t.rmax[ids]) & (~wall_t | (cosi >= t.cos_inc[ids]))
        if heading is not None and fov < 2 * math.pi:
            b = np.arctan2(dy, dx)
            keep &= np.abs(np.remainder(b - heading + np.pi, 2 * np.pi) - np.pi) <= fov / 2
        return ids[keep]


class _Graph:
    """The reachable cells as an 8-connected graph (no corner cutting): geodesic distances and
    paths (scipy.sparse.csgraph). On large maps (more than ``coarse_above`` reachable cells) the
    graph is built on 2x2 blocks (a block is in where any of its cells is): 4x fewer nodes, paths
    within a cell of the fine ones."""

    def __init__(self, grid: OccupancyGrid, reachable: np.ndarray, *, coarse_above: int = 40000):
        from scipy.sparse import csr_matrix

        self.grid = grid
        self.k = 2 if int(reachable.sum()) > coarse_above else 1
        k = self.k
        if k > 1:
            rows, cols = -(-grid.rows // k), -(-grid.cols // k)
            pad = np.zeros((rows * k, cols * k), dtype=bool)
            pad[:grid.rows, :grid.cols] = reachable
            reach = pad.reshape(rows, k, cols, k).any(axis=(1, 3))
        else:
            reach = reachable
            rows, cols = grid.shape
        self.reach = reach
        self.ids = -np.ones(reach.shape, dtype=np.int64)
        rr, cc = np.nonzero(reach)
        self.rr, self.cc = rr, cc
        self.ids[rr, cc] = np.arange(len(rr))
        src, dst, w = [], [], []
        for dr, dc, cost in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2)), (1, -1, math.sqrt(2))):
            r2, c2 = rr + dr, cc + dc
            ok = (r2 >= 0) & (r2 < rows) & (c2 >= 0) & (c2 < cols)
            ok[ok] &= reach[r2[ok], c2[ok]]
            if dr and dc:
                ok[ok] &= reach[rr[ok] + dr, cc[ok]] & reach[rr[ok], cc[ok] + dc]
            src.append(self.ids[rr[ok], cc[ok]])
            dst.append(self.ids[r2[ok], c2[ok]])
            w.append(np.full(ok.sum(), cost * grid.resolution * k))
        n = len(rr)
        m = csr_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(n, n))
        self.m = (m + m.T).tocsr()  # both directions once: the searches need no conversion each

    def node(self, x: float, y: float) -> int:
        r, c = self.grid.world_to_cell(x, y)
        r, c = r // self.k, c // self.k
        if 0 <= r < self.reach.shape[0] and 0 <= c < self.reach.shape[1] and self.ids[r, c] >= 0:
            return int(self.ids[r, c])
        return int(np.argmin((self.rr - r) ** 2 + (self.cc - c) ** 2))

    def xy(self, nodes) -> np.ndarray:
        nodes = np.asarray(nodes, dtype=np.int64)
        off = (self.k - 1) / 2.0
        rc = np.column_stack([self.rr[nodes] * self.k + off, self.cc[nodes] * self.k + off])
        x, y = self.grid.grid_to_world_continuous(rc[:, 0] + 0.5, rc[:, 1] + 0.5)
        return np.column_stack([x, y])

    def distances(self, nodes: list[int], *, limit: float = np.inf) -> np.ndarray:
        """Geodesic distances (m) between the nodes; beyond ``limit`` m: inf."""
        from scipy.sparse.csgraph import dijkstra

        return dijkstra(self.m, directed=True, indices=nodes, limit=limit)[:, nodes]

    def path(self, a: int, b: int, length: float) -> np.ndarray:
        """World points (K, 2) of a shortest path from node a to node b (``length`` m apart)."""
        from scipy.sparse.csgraph import dijkstra

        if a == b:
            return self.xy([a])
        lim = length + 2 * self.grid.resolution * self.k if math.isfinite(length) else np.inf
        _, pred = dijkstra(self.m, directed=True, indices=a, return_predecessors=True, limit=lim)
        seq = [b]
        while seq[-1] != a and pred[seq[-1]] >= 0:
            seq.append(int(pred[seq[-1]]))
        return self.xy(seq[::-1])


def _tour_distances(graph: _Graph, nodes: list[int], *, local: float = 12.0) -> np.ndarray:
    """Distances for ordering a tour: exact geodesics between all nodes on small problems; on
    large ones exact within ``local`` m and, farther, the straight line times 1.5 plus ``local``
    (an order needs the near ones right)."""
    if len(nodes) <= 80:
        return graph.distances(nodes)
    d = graph.distances(nodes, limit=local)
    far = ~np.isfinite(d)
    if far.any():
        xy = graph.xy(nodes)
        e = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        d[far] = 1.5 * e[far] + local
    return d


def _walk_length(graph: _Graph, nodes: list[int], known=None) -> float:
    """Geodesic length (m) of the walk through the nodes in order: ``known(a, b)`` where it
    gives an exact figure (not None), else one search a leg."""
    from scipy.sparse.csgraph import dijkstra

    total = 0.0
    for a, b in zip(nodes, nodes[1:]):
        if a == b:
            continue
        d = known(a, b) if known is not None else None
        if d is None:
            d = float(dijkstra(graph.m, directed=True, indices=a)[b])
        total += d
    return total


def path_frames(points: np.ndarray, spacing: float) -> np.ndarray:
    """Camera poses (x, y, heading) every ``spacing`` m along a polyline, looking along it."""
    if len(points) < 2:
        return np.zeros((0, 3))
    seg = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < spacing:
        return np.zeros((0, 3))
    at = np.arange(spacing / 2, s[-1], spacing)
    x = np.interp(at, s, points[:, 0])
    y = np.interp(at, s, points[:, 1])
    # heading from a point 0.3 m behind to one 0.3 m ahead (the follower smooths corners)
    xa, ya = np.interp(at + 0.3, s, points[:, 0]), np.interp(at + 0.3, s, points[:, 1])
    xb, yb = np.interp(at - 0.3, s, points[:, 0]), np.interp(at - 0.3, s, points[:, 1])
    return np.column_stack([x, y, np.arctan2(ya - yb, xa - xb)])


def look_turn(headings) -> float:
    """Radians turned through the headings in the order ``fill_headings`` visits them."""
    if len(headings) < 2:
        return 0.0
    start = headings[0]
    rel = sorted(wrap_angle(h - start) % (2 * math.pi) for h in headings)
    return float(rel[-1])


def tour_time(points, length: float, params: ExplorationParams) -> float:
    """Expected seconds of a tour: path length / speed + stop_time per stop + look_time per heading
    and the turns between headings at turn_rate."""
    p = params
    looks = sum(len(q.headings) for q in points)
    turns = sum(look_turn(q.headings) for q in points)
    return length / p.speed + len(points) * p.stop_time + looks * p.look_time + turns / p.turn_rate


def coverage_points(grid: OccupancyGrid, start: tuple[float, float], params: ExplorationParams | None = None) -> Tour:
    """Our exploration: what each detector must see (walls within the face and the ring models,
    the open floor within the well model), a greedy viewpoint set cover of it (a stop sees all
    around: its look headings bring what it must see into the camera's field of view), a short
    tour; then stops are dropped, fewest own targets first, while the other stops' looks (and,
    with ``drive_credit``, the frames while driving the tour's paths) keep the coverage at
    ``target_coverage`` of what the candidates can see. Deterministic.

    Returns a ``Tour`` whose ``extra`` holds ``targets`` (``Targets``), ``seeable``, ``candidates``,
    ``expected_time_s``, ``frames`` (credited poses while driving), ``patches`` (the patch rule,
    ``_PatchNeed``; None without it) and ``dropped`` (stops)."""

    p = params or ExplorationParams()
    reach = reachable_free(grid, start, radius=p.robot_radius + p.clearance)
    targets = plan_targets(grid, reach, p)
    cands = lattice_points(grid, reach, p.spacing)
    if len(cands) == 0 or len(targets) == 0:
        return Tour((), len(targets.cells), 0, 0.0, extra={"targets": targets, "expected_time_s": 0.0})
    caster = _Caster(grid, targets, p)
    vis = [caster.see(x, y) for x, y in cands]
    n = len(targets)
    seeable = np.zeros(n, dtype=bool)
    for v in vis:
        seeable[v] = True
    # targets no lattice point sees: candidates from the targets themselves (a reverse ray to a
    # place the robot can stand, as a next-best-view planner scores views of what is left)
    extra = _views_of(grid, reach, targets, np.nonzero(~seeable)[0], exclude=cands)
    if len(extra):
        ev = [caster.see(x, y) for x, y in extra]
        for v in ev:
            seeable[v] = True
        cands = np.concatenate([cands, extra])
        vis = vis + ev
    targets = Targets(**{**targets.__dict__, "seeable": seeable})
    caster.t = targets
    # the target share of each detector's seeable targets (not of all together: a detector's
    # hard walls may not hide behind another's easy ones)
    kinds = [targets.kind == k for k in range(len(targets.names))]
    need = np.array([p.target_coverage * np.count_nonzero(seeable & m) for m in kinds])
    # the cover goes on past the target (``overcover``), then stops are dropped back down to it:
    # big views chosen late often make earlier, smaller ones redundant
    goal = np.array([min(1.0, p.target_coverage + p.overcover) * np.count_nonzero(seeable & m) for m in kinds]) \
        if p.redundant_stops else need

    if p.patch_share > 0:
        ids, post = wall_patches(grid, targets, p.patch_size, post_extent=p.post_extent)
        patches = _PatchNeed(ids, seeable, p.patch_share, post, p.post_share)
    else:
        patches = None

    def short(mask, bound) -> bool:
        return (any(np.count_nonzero(mask & seeable & m) < b for m, b in zip(kinds, bound))
                or (patches is not None and patches.short(mask)))

    # lazy greedy set cover (gains only fall as more is covered)
    import heapq

    covered = np.zeros(n, dtype=bool)
    heap = [(-len(v), i) for i, v in enumerate(vis)]
    heapq.heapify(heap)
    chosen: list[tuple[int, np.ndarray]] = []
    picked = set()
    while short(covered, goal) and heap:
        g, i = heapq.heappop(heap)
        gain = int(np.count_nonzero(~covered[vis[i]]))
        if gain == 0:
            continue
        if heap and gain < -heap[0][0]:
            heapq.heappush(heap, (-gain, i))
            continue
        new = vis[i][~covered[vis[i]]]
        covered[new] = True
        chosen.append((i, new))
        picked.add(i)
    if patches is not None and patches.short(covered):
        # the patches the share left short: a lazy greedy cover of what they lack (the gain is
        # submodular too: what a view adds to a patch is capped by the patch's deficit)
        deficit = patches.deficit(covered)
        heap = [(-patches.gain(v, deficit), i) for i, v in enumerate(vis) if i not in picked]
        heap = [h for h in heap if h[0] < 0]
        heapq.heapify(heap)
        while deficit.any() and heap:
            g, i = heapq.heappop(heap)
            new = vis[i][~covered[vis[i]]]
            gain = patches.gain(new, deficit)
            if gain == 0:
                continue
            if heap and gain < -heap[0][0]:
                heapq.heappush(heap, (-gain, i))
                continue
            covered[new] = True
            chosen.append((i, new))
            deficit = patches.deficit(covered)
    graph = _Graph(grid, reach)
    nodes = [graph.node(*start)] + [graph.node(*cands[i]) for i, _ in chosen]
    dist0 = _tour_distances(graph, nodes)
    dpos = {nd: j for j, nd in enumerate(nodes)}
    order = order_tour(dist0)  # indices into nodes; 0 is the start
    stops = []  # (candidate index, assigned targets, headings, seen by its looks)
    for j in order[1:]:
        ci, new = chosen[j - 1]
        vx, vy = cands[ci]
        heads = _look_headings(vx, vy, targets.xy[new], p.fov, p.merge_headings)
        stops.append([ci, new, heads, _looks_see(caster, vx, vy, heads, p.fov), nodes[j]])
    # what each path segment's frames see (drive credit)
    seg_cache: dict[tuple[int, int], np.ndarray] = {}

    def seg_seen(a: int, b: int) -> np.ndarray:
        if not p.drive_credit:
            return np.zeros(0, dtype=np.int64)
        key = (a, b)
        if key not in seg_cache:
            d = float(dist0[dpos[a], dpos[b]])
            pts = graph.path(a, b, d if d <= 12.0 else np.inf)
            fr = path_frames(pts, p.frame_spacing)
            seen = [caster.see(x, y, h, p.drive_fov) for x, y, h in fr]
            ids, k = np.unique(np.concatenate(seen), return_counts=True) if seen else (np.zeros(0, dtype=np.int64),) * 2
            ids = ids[k >= p.drive_frames]
            seg_cache[key] = ids[targets.moving[ids]] if targets.moving is not None else ids
        return seg_cache[key]

    seq = [nodes[0]] + [s[4] for s in stops]
    counts = np.zeros(n, dtype=np.int64)
    for s in stops:
        counts[s[3]] += 1
    for a, b in zip(seq, seq[1:]):
        counts[seg_seen(a, b)] += 1
    dropped = 0
    if p.redundant_stops and len(stops) > 1:
        # fewest own targets first; stable on ties (deterministic)
        trial = sorted(range(len(stops)), key=lambda i: (len(stops[i][1]), i))
        alive = [True] * len(stops)
        for i in trial[:p.max_drop_trials]:
            idx = [j for j in range(len(stops)) if alive[j]]
            pos = idx.index(i)
            prev = nodes[0] if pos == 0 else stops[idx[pos - 1]][4]
            nxt = stops[idx[pos + 1]][4] if pos + 1 < len(idx) else None
            c2 = counts.copy()
            c2[stops[i][3]] -= 1
            if p.drive_credit:
                c2[seg_seen(prev, stops[i][4])] -= 1
                if nxt is not None:
                    c2[seg_seen(stops[i][4], nxt)] -= 1
                    c2[seg_seen(prev, nxt)] += 1
            if not short(c2 > 0, need):
                counts = c2
                alive[i] = False
                dropped += 1
        stops = [s for s, a in zip(stops, alive) if a]
    # each target left unseen by the frames while driving goes to the first stop that sees it;
    # a stop looks only where its own targets are
    seq = [nodes[0]] + [s[4] for s in stops]
    drive_seen = np.zeros(n, dtype=bool)
    for a, b in zip(seq, seq[1:]):
        drive_seen[seg_seen(a, b)] = True
    taken = drive_seen.copy()
    pts = []
    for s in stops:
        ci, new, heads, seen, _ = s
        own = seen[~taken[seen]]
        vx, vy = cands[ci]
        if len(own) == 0:
            continue
        taken[own] = True
        heads = _look_headings(vx, vy, targets.xy[own], p.fov, p.merge_headings)
        pts.append(ExplorationPoint(float(vx), float(vy), heads, int(len(own)), own))
    final_nodes = [nodes[0]] + [graph.node(q.x, q.y) for q in pts]
    local = len(nodes) > 80  # _tour_distances: exact within 12 m only

    def known(a, b):
        d = float(dist0[dpos[a], dpos[b]])
        return d if (not local or d <= 12.0) else None

    length = _walk_length(graph, final_nodes, known)
    seen_all = taken
    frames = []
    if p.drive_credit:
        for a, b in zip(final_nodes, final_nodes[1:]):
            frames.append(path_frames(graph.path(a, b, np.inf), p.frame_spacing))
    frames = np.concatenate(frames) if frames else np.zeros((0, 3))
    walls = [k for k, s in enumerate(targets.surfaces) if s == "wall"]
    wall_cells = len(targets.cells)
    wall_seen = np.zeros(wall_cells, dtype=bool)
    for k in walls[:1]:
        ids = np.nonzero((targets.kind == k) & seen_all)[0]
        wall_seen[targets.cell[ids]] = True
    points = tuple(pts)
    return Tour(points, wall_cells, int(wall_seen.sum()), length, "coverage",
                {"targets": targets, "seeable": int(seeable.sum()), "covered_targets": int((seen_all & seeable).sum()),
                 "candidates": len(cands), "dropped": dropped, "frames": frames, "patches": patches,
                 "expected_time_s": tour_time(points, length, p)})


def _views_of(grid: OccupancyGrid, reach: np.ndarray, targets: Targets, ids: np.ndarray, *,
              exclude: np.ndarray, step_deg: float = 5.0, limit: int = 2000) -> np.ndarray:
    """Viewpoints (x, y) for the targets ``ids``: for each, along reverse rays (every
    ``step_deg`` within its model's incidence about the wall normal, all round for floor
    places), the first reachable cell within its model's range before any blocking cell, the
    one nearest the middle of the range; one viewpoint per cell, none at an ``exclude`` point."""
    if len(ids) == 0:
        return np.zeros((0, 2))
    ids = ids[:limit]
    res = grid.resolution
    blocking = ~grid.free
    s = np.arange(0.0, float(targets.rmax[ids].max()) + res / 2, res / 2)
    cells = set()
    for t in ids:
        x0, y0 = targets.xy[t]
        wall = bool(np.any(targets.normals[t] != 0))
        if wall:
            base = math.atan2(targets.normals[t, 1], targets.normals[t, 0])
            half = math.degrees(math.acos(max(-1.0, min(1.0, float(targets.cos_inc[t])))))
            offs = np.radians(np.arange(-half, half + 1e-9, step_deg))
            ang = base + offs
        else:
            ang = np.radians(np.arange(0.0, 360.0, step_deg))
        px = x0 + np.cos(ang)[:, None] * s[None, :]
        py = y0 + np.sin(ang)[:, None] * s[None, :]
        r, c = grid.world_to_cell(px, py)
        inside = (r >= 0) & (r < grid.rows) & (c >= 0) & (c < grid.cols)
        r, c = np.where(inside, r, 0), np.where(inside, c, 0)
        block = (blocking[r, c] | ~inside) & (s[None, :] >= (0.08 if wall else 0.0))
        first = np.where(block.any(axis=1), block.argmax(axis=1), len(s))
        ok = reach[r, c] & inside & (np.arange(len(s))[None, :] < first[:, None]) \
            & (s[None, :] >= targets.rmin[t] + 0.05) & (s[None, :] <= targets.rmax[t] - 0.05)
        if not ok.any():
            continue
        mid = 0.5 * (targets.rmin[t] + targets.rmax[t])
        score = np.where(ok, np.abs(s[None, :] - mid), np.inf)
        k = int(np.argmin(score))
        cells.add((int(r.flat[k]), int(c.flat[k])))
    if not cells:
        return np.zeros((0, 2))
    rc = np.array(sorted(cells))
    x, y = grid.cell_to_world(rc[:, 0], rc[:, 1])
    pts = np.column_stack([x, y])
    if len(exclude):
        d = np.min(np.hypot(pts[:, None, 0] - exclude[None, :, 0], pts[:, None, 1] - exclude[None, :, 1]), axis=1)
        pts = pts[d > 1e-6]
    return pts


def _looks_see(caster: _Caster, x: float, y: float, headings, fov: float) -> np.ndarray:
    """Target ids the looks at these headings see from (x, y)."""
    seen = [caster.see(x, y, h, fov) for h in headings]
    return np.unique(np.concatenate(seen)) if seen else np.zeros(0, dtype=np.int64)


_LAST_CASTER: list = []  # (grid, targets, ray step, caster) of the last seen_mask call


def _caster_for(grid: OccupancyGrid, targets: Targets, p: ExplorationParams) -> _Caster:
    """The caster of ``seen_mask``: kept for the next call on the same grid and targets (a tour's
    re-plans at every point ask about standing and driving frames of one tour: the padded grids
    are built once, not twice a re-plan)."""
    if _LAST_CASTER and _LAST_CASTER[0] is grid and _LAST_CASTER[1] is targets and _LAST_CASTER[2] == p.ray_step:
        return _LAST_CASTER[3]
    caster = _Caster(grid, targets, p)
    _LAST_CASTER[:] = [grid, targets, p.ray_step, caster]
    return caster


def seen_mask(grid: OccupancyGrid, targets: Targets, poses: np.ndarray, params: ExplorationParams | None = None,
              *, fov: float | None = None, mask: np.ndarray | None = None, driving: bool = False,
              counts: np.ndarray | None = None) -> np.ndarray:
    """Which of the tour's targets the camera saw from ``poses`` (x, y, heading: where it took
    frames, from the pose estimate) within ``fov`` (default the look's); ``mask`` is updated in
    place when given (a running "seen" record). ``driving``: frames taken while driving, which
    count only for the models that find their objects in them (``Targets.moving``), and a target
    only once it is in ``params.drive_frames`` of them (``counts``: a running count per target,
    updated in place when given)."""
    p = params or ExplorationParams()
    out = np.zeros(len(targets), dtype=bool) if mask is None else mask
    caster = _caster_for(grid, targets, p)
    f = p.fov if fov is None else fov
    if driving and counts is None:
        counts = np.zeros(len(targets), dtype=np.int64)
    for x, y, h in np.asarray(poses, dtype=float).reshape(-1, 3):
        ids = caster.see(float(x), float(y), float(h), f)
        if driving:
            counts[ids] += 1
        else:
            out[ids] = True
    if driving:
        ok = counts >= p.drive_frames
        out |= ok & targets.moving if targets.moving is not None else ok
    return out


def replan(grid: OccupancyGrid, tour: Tour, index: int, pose, seen: np.ndarray,
           params: ExplorationParams | None = None, *, min_left: float = 0.05) -> Tour:
    """The tour from ``index`` on, re-planned from ``pose`` (x, y, yaw): every point whose own
    targets have been ``seen`` (a mask over ``tour.extra["targets"]``, ``seen_mask``) but for
    less than ``min_left`` of them (and 3) is dropped, unless those give a patch of wall what it
    still lacks (``tour.extra["patches"]``, the patch rule), the others look only where their unseen
    targets are, and the points left are re-ordered into a short path from the pose; points to be
    tried again (``tour.extra["retried"]``) stay at the end. Points before ``index`` stay.
    Deterministic."""
    p = params or ExplorationParams()
    targets = tour.extra.get("targets")
    rest = list(tour.points[index:])
    if targets is None or not rest:
        return tour
    keep = []
    skipped = 0
    patches = tour.extra.get("patches")
    deficit = patches.deficit(seen) if patches is not None else None
    for q in rest:
        if q.targets is None or len(q.targets) == 0:
            keep.append(q)
            continue
        left = q.targets[~seen[q.targets]]
        if len(left) <= max(3, min_left * len(q.targets)) and (patches is None or patches.gain(left, deficit) == 0):
            skipped += 1  # (but a point that still gives a patch of wall what it lacks stays)
            continue
        heads = _look_headings(q.x, q.y, targets.xy[left], p.fov, p.merge_headings)
        keep.append(ExplorationPoint(q.x, q.y, heads, int(len(left)), left))
    # points to be tried again (``extra["retried"]``: skipped once) stay at the end, in order
    again = set(tour.extra.get("retried", ()))
    tail = [q for q in keep if (q.x, q.y) in again]
    keep = [q for q in keep if (q.x, q.y) not in again]
    reach = reachable_free(grid, (pose[0], pose[1]), radius=p.robot_radius + p.clearance)
    if len(keep) > 1 and reach.any():
        graph = _Graph(grid, reach)
        nodes = [graph.node(pose[0], pose[1])] + [graph.node(q.x, q.y) for q in keep]
        dist = graph.distances(nodes)
        order = order_tour(dist)
        keep = [keep[i - 1] for i in order[1:]]
    keep += tail
    points = tuple(tour.points[:index]) + tuple(keep)
    extra = {**tour.extra, "replanned": tour.extra.get("replanned", 0) + 1,
             "skipped_seen": tour.extra.get("skipped_seen", 0) + skipped}
    return replace(tour, points=points, extra=extra)


def previous_points(grid: OccupancyGrid, start: tuple[float, float], *, max_range: float = 2.5,
                    min_range: float = 0.4, max_incidence: float = math.radians(65),
                    target_coverage: float = 0.995) -> Tour:
    """The planner before per-detector views (kept for comparison, as at b77a3b4): every wall
    cell (specks included) seen once from ``min_range``-``max_range`` within ``max_incidence``,
    no floor targets, a greedy set cover of it, look headings per point, a Christofides + 2-opt
    tour; no stop dropped. (The mission filled each point's looks to 60 degree gaps.)"""
    p = ExplorationParams(faces=None, rings=None, wells=None, max_range=max_range, min_range=min_range,
                          max_incidence=max_incidence, target_coverage=target_coverage)
    model = ViewModel(min_range, max_range, max_incidence)
    reach = reachable_free(grid, start, radius=p.robot_radius + p.clearance)
    cells, normals = wall_surface(grid, reach)
    cands = lattice_points(grid, reach, p.spacing)
    if len(cands) == 0 or len(cells) == 0:
        return Tour((), len(cells), 0, 0.0, "previous")
    vis = visibility(grid, cands, cells, normals, p, model)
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
    order = order_tour(dist, method="christofides")
    length = _path_len(order, dist)
    ordered = tuple(pts[i - 1] for i in order[1:])
    return Tour(ordered, len(cells), int(covered.sum()), length, "previous",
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
    seeable = np.zeros(len(cells), dtype=bool)
    for v in visibility(grid, lattice_points(grid, reach, p.spacing), cells, normals, p):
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


def verify_coverage(grid: OccupancyGrid, poses: np.ndarray, params: ExplorationParams | None = None, *,
                    start: tuple[float, float], frames: np.ndarray | None = None,
                    ray_step_deg: float = 0.25, reverse_step_deg: float = 2.0) -> dict:
    """An independent check of a tour, apart from the planner's own accounting.

    The denominator: every wall-surface cell from which a reverse ray (every ``reverse_step_deg``
    within the model's incidence about its normal, half-cell steps) reaches a cell where the robot
    can stand, at a distance within the model's range, before any blocking cell; and every open
    floor place (``floor_places``) that such a ray from it reaches. The numerator: what dense
    forward rays (every ``ray_step_deg``, quarter-cell steps) from the executed camera poses (the
    looks ``poses`` with the look field of view ``params.fov``; ``frames`` while driving with
    ``params.drive_fov``) hit first among those cells, within range and incidence.

    Returns per model ``{name: {"seeable": n, "seen": m, "coverage": m / n}}`` and ``"walls"``:
    the wall cells seen within every wall model, as a share of those seeable within every one.
    """
    p = params or ExplorationParams()
    reach = reachable_free(grid, start, radius=p.robot_radius + p.clearance)
    cells, normals = wall_surface(grid, reach, min_length=p.min_wall_length)
    floor = floor_places(grid, reach, spacing=p.floor_spacing)
    blocking = ~grid.free
    res = grid.resolution
    out = {}
    wx, wy = grid.cell_to_world(cells[:, 0], cells[:, 1]) if len(cells) else (np.zeros(0), np.zeros(0))
    fx, fy = grid.cell_to_world(floor[:, 0], floor[:, 1]) if len(floor) else (np.zeros(0), np.zeros(0))

    def march(x0, y0, ang, r0, r1, step):
        """(rows, cols) along rays from (x0, y0)[i] at ang[i], from r0 to r1 m; inside mask."""
        s = np.arange(r0, r1 + step / 2, step)
        px = x0[:, None] + np.cos(ang)[:, None] * s[None, :]
        py = y0[:, None] + np.sin(ang)[:, None] * s[None, :]
        r, c = grid.world_to_cell(px, py)
        inside = (r >= 0) & (r < grid.rows) & (c >= 0) & (c < grid.cols)
        return np.where(inside, r, 0), np.where(inside, c, 0), inside, s

    all_poses = [(np.asarray(poses, dtype=float).reshape(-1, 3), p.fov, False)]
    if frames is not None and len(frames):
        all_poses.append((np.asarray(frames, dtype=float).reshape(-1, 3), p.drive_fov, True))
    wall_ok_all, wall_seen_all = np.ones(len(cells), dtype=bool), np.ones(len(cells), dtype=bool)
    for name, surface, m in p.models():
        if surface == "wall":
            tx, ty = wx, wy
            base = np.arctan2(normals[:, 1], normals[:, 0]) if len(cells) else np.zeros(0)
            offs = np.radians(np.arange(-math.degrees(m.max_incidence), math.degrees(m.max_incidence) + 1e-9,
                                        reverse_step_deg))
        else:
            tx, ty = fx, fy
            base = np.zeros(len(floor))
            offs = np.radians(np.arange(0.0, 360.0, reverse_step_deg))
        nt = len(tx)
        seeable = np.zeros(nt, dtype=bool)
        for chunk in range(0, nt, 256):
            sl = slice(chunk, min(nt, chunk + 256))
            k = sl.stop - sl.start
            ang = (base[sl][:, None] + offs[None, :]).ravel()
            x0 = np.repeat(tx[sl], len(offs))
            y0 = np.repeat(ty[sl], len(offs))
            # from the target outwards: skip the wall cell itself (walls); the first blocking cell ends it
            start_r = res * 0.75 if surface == "wall" else res / 2
            r, c, inside, s = march(x0, y0, ang, start_r, m.max_range, res / 2)
            block = blocking[r, c] | ~inside
            if surface == "wall":  # leave the target's own cell, but no other: a cell hidden behind
                # its neighbours in a ragged wall is seen by no camera (with the first 8 cm skipped,
                # a camera standing everywhere saw 91 % of the depot's "seeable" wall)
                block[:, s < res * 0.75] = False
            first = np.where(block.any(axis=1), block.argmax(axis=1), len(s))
            ok = reach[r, c] & inside & (np.arange(len(s))[None, :] < first[:, None]) & (s[None, :] >= m.min_range)
            seeable[sl] = ok.any(axis=1).reshape(k, len(offs)).any(axis=1)
        seen = np.zeros(nt, dtype=bool)
        index = -np.ones(grid.shape, dtype=np.int64)
        if surface == "wall" and nt:
            index[cells[:, 0], cells[:, 1]] = np.arange(nt)
        elif nt:
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    index[np.clip(floor[:, 0] + dr, 0, grid.rows - 1), np.clip(floor[:, 1] + dc, 0, grid.cols - 1)] = np.arange(nt)
        for ps, fov, driving in all_poses:
            if driving and not m.moving:
                continue  # not found in frames while driving
            hits = np.zeros(nt, dtype=np.int64)  # frames while driving: a target needs p.drive_frames of them
            for x, y, h in ps:
                st = math.radians(ray_step_deg)  # multiples of the step, as a camera's pixels are fixed
                ang = np.arange(math.ceil((h - fov / 2) / st - 1e-9), math.floor((h + fov / 2) / st + 1e-9) + 1) * st
                n = len(ang)
                r, c, inside, s = march(np.full(n, x), np.full(n, y), ang, res / 4, m.max_range, res / 4)
                block = blocking[r, c] | ~inside
                anyb = block.any(axis=1)
                first = np.where(anyb, block.argmax(axis=1), len(s))
                if surface == "wall":
                    hit = index[r[anyb, first[anyb]], c[anyb, first[anyb]]]
                else:
                    before = np.arange(len(s))[None, :] < first[:, None]
                    hit = index[r[before], c[before]]
                hit = np.unique(hit[hit >= 0])
                if not len(hit):
                    continue
                dx, dy = tx[hit] - x, ty[hit] - y
                d = np.hypot(dx, dy)
                ok = (d >= m.min_range) & (d <= m.max_range)
                if surface == "wall":
                    cosi = -(dx * normals[hit, 0] + dy * normals[hit, 1]) / np.maximum(d, 1e-9)
                    ok &= cosi >= math.cos(m.max_incidence)
                if driving:
                    hits[hit[ok]] += 1
                else:
                    seen[hit[ok]] = True
            if driving:
                seen |= hits >= p.drive_frames
        out[name] = {"seeable": int(seeable.sum()), "seen": int((seen & seeable).sum()),
                     "coverage": float((seen & seeable).sum() / seeable.sum()) if seeable.any() else 1.0}
        if surface == "wall":
            wall_ok_all &= seeable
            wall_seen_all &= seen
    n = int(wall_ok_all.sum())
    out["walls"] = {"seeable": n, "seen": int((wall_ok_all & wall_seen_all).sum()),
                    "coverage": float((wall_ok_all & wall_seen_all).sum() / n) if n else 1.0,
                    "length_m": n * res}
    return out
