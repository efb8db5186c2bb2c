"""Where the objects of a generated world stand: the robot's start and initial guess, the faces,
rings and posters in front of straight stretches of wall, the wells in open floor, and whether
every approach spot is reachable (``reachable``). ``try_place`` places the objects of a cast;
``assemble`` makes the world's people, rings, cylinders and posters from the places.

(``sim.placement`` is the loader's geometry of wall objects, which this module uses.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from navigation.grid import OccupancyGrid
from robot_api.geometry import wrap_angle
from robot_api.platform import ROBOT_RADIUS
from sim.generator.cast import Cast
from sim.generator.layout import components, label_at, robot_space
from sim.generator.params import GeneratorParams, HardParams
from sim.placement import WallField, wall_mount
from sim.world import FACE_SIZE, N_FACES, Cylinder, Person, Poster, Ring

WALL_KINDS = ("pillar", "clutter", "corner", "wall_end", "door")  # hard wall-object kinds (HardParams)
WELL_KINDS = ("narrow",)  # hard well kinds


@dataclass
class Spot:
    """A wall object's place: ``at`` as in the world file, its wall mount and the wall's normal."""

    kind: str  # face, ring, poster_face, poster_ring
    at: tuple[float, float]
    mount: tuple[float, float]
    normal: tuple[float, float]
    style: str = "plain"  # plain, or a hard kind: pillar, clutter, corner, wall_end, door (HardParams)


@dataclass
class _Scene:
    grid: OccupancyGrid
    field_: WallField
    space: np.ndarray
    labels: np.ndarray
    start_label: int
    start: tuple[float, float, float]
    axis: float | None = 0.0  # the layout's rotation: drawn walls run along axis + k * 90 degrees (None: a map)
    spots: list = field(default_factory=list)
    wells: list = field(default_factory=list)  # (x, y, r)
    well_styles: list = field(default_factory=list)  # plain or narrow, per well
    hard: HardParams | None = None
    feats: "MapFeatures | None" = None
    exhausted: set = field(default_factory=set)  # (style, kind) that found no place (maps: the floor only fills up)


def _r3(v: float) -> float:
    return float(f"{v:.3f}") + 0.0  # + 0.0: no negative zero


def _wall_spot(rng, scene: _Scene, kind: str, band: np.ndarray, params: GeneratorParams,
               style: str = "plain") -> Spot | None:
    """A point in front of a wall for a ``kind`` object. ``style`` plain: a straight stretch of
    wall, clear of corners and of other objects, its approach spot reachable. A hard kind
    (``WALL_KINDS``): a place of that kind (``classify_mount``) that the robot can still use
    (``spot_feasible``). ``any``: whatever place the robot can use (maps with no plain place)."""
    grid, fld = scene.grid, scene.field_
    res = grid.resolution
    near_face = kind in ("face", "poster_face")
    near_ring = kind in ("ring", "poster_ring")
    tries = params.candidate_tries if style == "plain" or scene.hard is None else scene.hard.candidate_tries
    if scene.feats is not None:
        band = _uncrowded(scene, kind, band, params)
        if len(band) == 0:
            return None
    for _ in range(tries):
        i = int(rng.integers(len(band)))
        r, c = band[i]
        qx, qy = grid.cell_to_world(r, c)
        qx += float(rng.uniform(-res / 2, res / 2))
        qy += float(rng.uniform(-res / 2, res / 2))
        m1 = wall_mount(grid, (qx, qy), fld)
        if not math.isfinite(m1.wall_distance):
            continue
        d = float(rng.uniform(*params.wall_offset))
        at = (_r3(m1.x + m1.nx * d), _r3(m1.y + m1.ny * d))
        if not grid.is_free(*at):
            continue
        m = wall_mount(grid, at, fld)  # what the loader will compute
        if math.hypot(m.x - m1.x, m.y - m1.y) > 0.04 or (m.nx * m1.nx + m.ny * m1.ny) < 0.98:
            continue
        if not (params.wall_offset[0] - 0.03 <= m.wall_distance <= params.wall_offset[1] + 0.03):
            continue
        if scene.feats is not None and scene.feats.extent is not None and scene.hard is not None:
            # maps and hard arenas: what the picture or the ring hangs on is at least
            # ``min_support`` across (a SLAM map's speck is noise: Gargamel's face on a 15 cm speck
            # of willow_garage was never planned to be seen: the tour leaves specks out too)
            support = fld_nearest(scene.feats, grid, np.array([m.x, m.y]), np.array([m.nx, m.ny]))
            if support is None or scene.feats.extent[support] < scene.hard.min_support - 1e-9:
                continue
        if style == "plain" and scene.axis is not None:
            err = (math.atan2(m.ny, m.nx) - scene.axis + math.pi / 4) % (math.pi / 2) - math.pi / 4
            if abs(err) > params.max_normal_error:
                continue
        # spacing to the other wall objects
        bad = False
        for o in scene.spots:
            dd = math.hypot(m.x - o.mount[0], m.y - o.mount[1])
            need = params.object_spacing
            if near_face and o.kind in ("face", "poster_face"):
                need = params.face_spacing
            if near_ring and o.kind in ("ring", "poster_ring"):
                need = params.ring_spacing
            if dd < need:
                bad = True
                break
        if bad:
            continue
        if any(math.hypot(m.x - wx, m.y - wy) < params.well_object_distance for wx, wy, _ in scene.wells):
            continue  # wells placed first (maps)
        got = "plain"
        if style == "plain":
            if not straight_wall(grid, m, params):
                continue
            if scene.feats is not None and classify_mount(grid, m, scene.feats, scene.hard, params) != "plain":
                continue
            ax, ay = m.x + m.nx * params.approach_distance, m.y + m.ny * params.approach_distance
            if label_at(grid, scene.labels, ax, ay) != scene.start_label:
                continue
            if scene.feats is not None and not spot_feasible(grid, scene.labels, scene.start_label, kind, (m.x, m.y),
                                                             (m.nx, m.ny), scene.hard):
                continue  # maps and hard arenas: the robot's own rule too (a ring's pick pose, a face's view)
        else:
            got = classify_mount(grid, m, scene.feats, scene.hard, params)
            if style != "any" and got != style:
                continue
            if not spot_feasible(grid, scene.labels, scene.start_label, kind, (m.x, m.y), (m.nx, m.ny), scene.hard):
                continue
            ax, ay = m.x + m.nx * params.approach_distance, m.y + m.ny * params.approach_distance
        if math.hypot(ax - scene.start[0], ay - scene.start[1]) < 0.3:
            continue
        return Spot(kind, at, (m.x, m.y), (m.nx, m.ny), got)
    return None


def _uncrowded(scene: _Scene, kind: str, band: np.ndarray, params: GeneratorParams, slack: float = 0.15) -> np.ndarray:
    """The candidate cells still worth a wall mount (maps, where the floor is soon taken): those
    whose nearest wall cell keeps the spacing, less ``slack`` (the mount may slide a little
    along the wall), to every placed object and well. Vectorized over the band."""
    if len(band) == 0 or not (scene.spots or scene.wells):
        return band
    fld = scene.field_
    wx, wy = scene.grid.cell_to_world(fld.nearest[0][band[:, 0], band[:, 1]], fld.nearest[1][band[:, 0], band[:, 1]])
    wx, wy = np.atleast_1d(wx), np.atleast_1d(wy)
    ok = np.ones(len(band), dtype=bool)
    near_face = kind in ("face", "poster_face")
    near_ring = kind in ("ring", "poster_ring")
    for o in scene.spots:
        need = params.object_spacing
        if near_face and o.kind in ("face", "poster_face"):
            need = params.face_spacing
        if near_ring and o.kind in ("ring", "poster_ring"):
            need = params.ring_spacing
        ok &= np.hypot(wx - o.mount[0], wy - o.mount[1]) >= need - slack
    for x, y, _ in scene.wells:
        ok &= np.hypot(wx - x, wy - y) >= params.well_object_distance - slack
    return band[ok]


# ------------------------------------------------------------------------- hard places on any map


@dataclass(frozen=True, eq=False)
class MapFeatures:
    """Where the hard places of a map are: its occupied blobs (``blobs``, 8-connected labels;
    ``small[label]``: a post, pillar or piece of clutter), the distance (m) of every cell to the
    nearest small blob, the start component (``comp``), candidate cells per wall-object kind
    (``bands``: plain and each of ``WALL_KINDS``, ``(n, 2)`` rows and columns) and per well kind
    (``well_cells``: plain and narrow); ``extent[label]``: the larger side (m) of each blob's box."""

    blobs: np.ndarray
    small: np.ndarray
    small_dist: np.ndarray
    comp: np.ndarray
    bands: dict
    well_cells: dict
    extent: np.ndarray | None = None


def distance_to(mask: np.ndarray, res: float) -> np.ndarray:
    """Distance (m, cell centre to cell centre) from every cell to the nearest True cell of
    ``mask``; inf everywhere when it has none. OpenCV's exact Euclidean transform (a few times
    faster than scipy's on a map of a million cells)."""
    import cv2

    if not mask.any():
        return np.full(mask.shape, np.inf)
    d = cv2.distanceTransform(np.where(mask, 0, 255).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return d.astype(float) * res


def map_features(grid: OccupancyGrid, fld: WallField, comp: np.ndarray, hard: HardParams,
                 params: GeneratorParams = GeneratorParams()) -> MapFeatures:
    """The hard places of ``grid`` near the start component ``comp`` (a boolean mask of the robot
    space the robot can reach), all vectorized: blobs by connected components, distances by
    distance transforms, corners and wall ends by Harris corners of the occupied cells."""
    import cv2

    res = grid.resolution
    occ = grid.occupied
    blobs, n = ndimage.label(occ, structure=np.ones((3, 3), dtype=bool))
    small = np.zeros(n + 1, dtype=bool)
    extent = np.zeros(n + 1)
    for i, sl in enumerate(ndimage.find_objects(blobs), start=1):
        if sl is None:
            continue
        h, w = sl[0].stop - sl[0].start, sl[1].stop - sl[1].start
        extent[i] = max(h, w) * res
        small[i] = max(h, w) * res <= hard.blob_max_extent
    sizes = np.bincount(blobs.ravel(), minlength=n + 1)
    small &= sizes >= hard.blob_min_cells
    small[0] = False
    small_dist = distance_to(small[blobs], res)
    comp_dist = distance_to(comp, res)
    dist_m = fld.dist * res
    generic = grid.free & (dist_m >= 0.1) & (dist_m <= 0.35) & (comp_dist <= max(hard.view_distances) + 0.1)
    on_small = small[blobs[fld.nearest[0], fld.nearest[1]]] if occ.any() else np.zeros(occ.shape, dtype=bool)
    resp = cv2.cornerHarris(occ.astype(np.float32), 5, 3, 0.04)
    strong = resp > 0.02 * float(resp.max()) if float(resp.max()) > 0 else np.zeros(occ.shape, dtype=bool)
    near_corner = distance_to(strong, res) <= hard.corner_reach + 0.1
    bands = {"plain": np.argwhere(generic & ~on_small & ~near_corner & (small_dist > hard.clutter_reach)),
             "pillar": np.argwhere(generic & on_small),
             "clutter": np.argwhere(generic & ~on_small & (small_dist <= hard.clutter_reach))}
    corner = np.argwhere(generic & ~on_small & near_corner)
    for k in ("corner", "wall_end", "door"):
        bands[k] = corner
    clear = (fld.dist - 0.5) * res - params.well_radius
    well_cells = {"plain": np.argwhere(comp & (clear >= params.well_wall_passage)),
                  "narrow": np.argwhere(comp & (clear >= hard.narrow_passage[0]) & (clear <= hard.narrow_passage[1]))}
    return MapFeatures(blobs, small, small_dist, comp, bands, well_cells, extent)


def classify_mount(grid: OccupancyGrid, m, feats: MapFeatures, hard: HardParams | None,
                   params: GeneratorParams = GeneratorParams()) -> str:
    """What kind of place a wall mount is: ``pillar`` (its wall is a small blob), ``door`` or
    ``wall_end`` (the wall behind ends within 10 cm of the object's edge; a door when another
    wall continues ``door_width`` across the gap), ``clutter`` (a small blob within
    ``clutter_reach``), ``corner`` (another wall within ``corner_reach`` in front of the object's
    plane), else ``plain``."""
    hard = hard or HardParams()
    res = grid.resolution
    n = np.array([m.nx, m.ny])
    t = np.array([-m.ny, m.nx])
    p0 = np.array([m.x, m.y])
    support = fld_nearest(feats, grid, p0, n)
    if support is not None and feats.small[support]:
        return "pillar"
    # the wall behind, column by column along the wall: occupied within 1-10 cm behind the plane
    half = FACE_SIZE / 2 + 0.10
    far = half + hard.door_width[1] + 0.1
    us = np.arange(-far, far + 1e-9, res / 2)
    ds = np.arange(0.01, 0.10 + 1e-9, res / 4)
    pts = p0[None, None, :] + us[:, None, None] * t - ds[None, :, None] * n
    occ = grid.mask_at(grid.occupied, pts[..., 0], pts[..., 1])
    on = occ.any(axis=1)
    centre = np.abs(us) <= half
    if not on[centre].all():
        for side in (1, -1):
            idx = np.nonzero(side * us >= 0)[0]
            idx = idx[np.argsort(side * us[idx])]
            prof = on[idx]
            off = np.nonzero(~prof)[0]
            if len(off) == 0 or side * us[idx[off[0]]] > half:
                continue
            back = np.nonzero(prof[off[0]:])[0]
            if len(back):
                gap = abs(us[idx[off[0] + back[0]]] - us[idx[off[0]]])
                if hard.door_width[0] <= gap <= hard.door_width[1]:
                    return "door"
        return "wall_end"
    rr, cc = grid.world_to_cell(m.x, m.y)
    if grid.in_bounds(rr, cc) and feats.small_dist[rr, cc] <= hard.clutter_reach:
        return "clutter"
    if _ahead_blocked(grid, m, hard.corner_reach):
        return "corner"
    return "plain"


def fld_nearest(feats: MapFeatures, grid: OccupancyGrid, p0, n):
    """The blob label of the occupied cell a mount sits on (just behind it), or None."""
    res = grid.resolution
    for d in np.arange(0.0, 0.12 + 1e-9, res / 4):
        r, c = grid.world_to_cell(*(p0 - n * d))
        if not grid.in_bounds(r, c):
            return None
        if grid.occupied[r, c]:
            return int(feats.blobs[r, c])
    return None


def _line_of_sight(grid: OccupancyGrid, a, b) -> bool:
    """No occupied cell on the segment a-b (sampled at a quarter cell)."""
    d = math.hypot(b[0] - a[0], b[1] - a[1])
    k = max(int(math.ceil(d / (grid.resolution / 4))), 1)
    s = np.linspace(0.0, 1.0, k + 1)
    r, c = grid.world_to_cell(a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]))
    inb = grid.in_bounds(r, c)
    if not inb.all():
        return False
    return not grid.occupied[r, c].any()


def spot_feasible(grid: OccupancyGrid, labels: np.ndarray, lab: int, kind: str, mount, normal,
                  hard: HardParams | None) -> bool:
    """Can the robot use a wall object at ``mount`` (unit ``normal`` into the room)? A ring: a
    pick pose (base centre ``pick_distances`` out from the wall surface, level with it) in the
    robot's reachable space (``labels == lab``). A face or poster: a reachable pose
    ``view_distances`` in front of it within ``view_angles`` of its normal, with line of sight
    (Dialogue.listener hears within 1 m and 50 degrees)."""
    hard = hard or HardParams()
    mx, my = mount
    nx, ny = normal
    if kind == "ring":
        for d in np.arange(hard.pick_distances[0], hard.pick_distances[1] + 1e-9, 0.02):
            if label_at(grid, labels, mx + nx * d, my + ny * d) == lab:
                return True
        return False
    for d in hard.view_distances:
        for a in hard.view_angles:
            ca, sa = math.cos(a), math.sin(a)
            vx, vy = ca * nx - sa * ny, sa * nx + ca * ny
            px, py = mx + vx * d, my + vy * d
            if label_at(grid, labels, px, py) == lab and _line_of_sight(grid, (px, py), (mx + nx * 0.03, my + ny * 0.03)):
                return True
    return False


def straight_wall(grid: OccupancyGrid, m, params: GeneratorParams) -> bool:
    """Wall behind the whole object (and a little more), and no other wall in front of its plane."""
    res = grid.resolution
    n = np.array([m.nx, m.ny])
    tng = np.array([-m.ny, m.nx])
    p0 = np.array([m.x, m.y])
    # wall behind: for every column across the width (+5 cm each side), an occupied cell within 10 cm
    us = np.linspace(-(FACE_SIZE / 2 + 0.05), FACE_SIZE / 2 + 0.05, 9)
    ds = np.arange(0.01, 0.10 + 1e-9, res / 4)
    pts = p0[None, None, :] + us[:, None, None] * tng - ds[None, :, None] * n
    occ = grid.mask_at(grid.occupied, pts[..., 0], pts[..., 1])
    if not occ.any(axis=1).all():
        return False
    # nothing occupied in front of the wall plane within corner_clearance
    return not _ahead_blocked(grid, m, params.corner_clearance)


def _ahead_blocked(grid: OccupancyGrid, m, reach: float) -> bool:
    """An occupied (or unknown) cell within ``reach`` of the mount, more than 5 cm in front of its plane."""
    res = grid.resolution
    k = int(math.ceil(reach / res)) + 1
    r0, c0 = grid.world_to_cell(m.x, m.y)
    rlo, rhi = max(r0 - k, 0), min(r0 + k + 1, grid.rows)
    clo, chi = max(c0 - k, 0), min(c0 + k + 1, grid.cols)
    rr, cc = np.nonzero(~grid.free[rlo:rhi, clo:chi])
    if len(rr) == 0:
        return False
    xs, ys = grid.cell_to_world(rr + rlo, cc + clo)
    dx, dy = np.atleast_1d(xs) - m.x, np.atleast_1d(ys) - m.y
    near = np.hypot(dx, dy) <= reach
    ahead = dx * m.nx + dy * m.ny
    return bool(np.any(near & (ahead > 0.05)))


def _place_start(rng, grid: OccupancyGrid, fld: WallField, labels: np.ndarray, params: GeneratorParams):
    cells = np.argwhere(labels > 0)
    for _ in range(params.candidate_tries):
        r, c = cells[int(rng.integers(len(cells)))]
        x, y = grid.cell_to_world(r, c)
        x, y = _r3(x), _r3(y)
        if fld.clearance(x, y) < params.start_clearance or labels[grid.world_to_cell(x, y)] == 0:
            continue
        yaw = _r3(float(rng.uniform(-math.pi, math.pi)))
        return (x, y, yaw)
    return None


def _place_guess(rng, grid: OccupancyGrid, fld: WallField, start):
    for _ in range(100):
        d = float(rng.uniform(0.1, 0.3))
        a = float(rng.uniform(-math.pi, math.pi))
        dyaw = float(rng.choice([-1.0, 1.0]) * rng.uniform(math.radians(2.0), math.radians(8.0)))
        x, y = _r3(start[0] + d * math.cos(a)), _r3(start[1] + d * math.sin(a))
        if grid.is_free(x, y) and fld.clearance(x, y) >= ROBOT_RADIUS:
            yaw = _r3(wrap_angle(start[2] + dyaw))
            return (x, y, yaw)
    return start

def _place_wells(rng, scene: _Scene, n: int, params: GeneratorParams) -> bool:
    """Wells in open floor (``well_wall_passage`` from the walls); with hard placements a share of
    them ``narrow`` (``HardParams.narrow_passage`` from the walls: a narrow room or corridor)."""
    cells = np.argwhere(scene.labels == scene.start_label) if scene.feats is None else None
    for _ in range(n):
        styles = ["plain"]
        if scene.feats is not None:  # a map (or a hard arena): narrow places when the seed says, or when no other
            narrow_first = scene.hard is not None and rng.random() < scene.hard.fraction
            styles = ["narrow", "plain"] if narrow_first else ["plain", "narrow"]
        placed = False
        for style in styles:
            if placed:
                break
            pool = cells if scene.feats is None else scene.feats.well_cells[style]
            if len(pool) == 0:
                continue
            lo, hi = (params.well_wall_passage, math.inf) if style == "plain" else (scene.hard or HardParams()).narrow_passage
            placed = _place_well(rng, scene, pool, style, lo, hi, params)
        if not placed:
            return False
    return True


def _place_well(rng, scene: _Scene, pool: np.ndarray, style: str, lo: float, hi: float, params: GeneratorParams) -> bool:
    """One well from the candidate cells ``pool``, ``lo`` to ``hi`` (m) of passage to the walls."""
    grid, fld = scene.grid, scene.field_
    rad = params.well_radius
    for _ in range(params.candidate_tries):
        r, c = pool[int(rng.integers(len(pool)))]
        x, y = grid.cell_to_world(r, c)
        x = _r3(x + float(rng.uniform(-0.025, 0.025)))
        y = _r3(y + float(rng.uniform(-0.025, 0.025)))
        if not grid.is_free(x, y):
            continue
        clear = fld.clearance(x, y) - rad
        if clear < lo or clear > hi:
            continue
        if math.hypot(x - scene.start[0], y - scene.start[1]) - rad - ROBOT_RADIUS < 0.3:
            continue
        if any(math.hypot(x - wx, y - wy) - rad - wr < params.well_well_passage for wx, wy, wr in scene.wells):
            continue
        if any(math.hypot(x - s.mount[0], y - s.mount[1]) < params.well_object_distance for s in scene.spots):
            continue
        scene.wells.append((x, y, rad))
        scene.well_styles.append(style)
        return True
    return False


def reachable(grid: OccupancyGrid, start, spots, wells, params: GeneratorParams = GeneratorParams(),
              hard: HardParams | None = None, *, space: np.ndarray | None = None) -> bool:
    """With the wells as obstacles: the robot space connected to the start keeps every cell of
    the start's component without them (in a one-room arena: one connected space) and holds
    every wall object's approach spot (plain: ``approach_distance`` along the normal; hard kinds,
    and with ``hard`` every object: ``spot_feasible``) and, for each well, at least one spot at
    ``well_approach`` around it.
    ``space``: the robot space without wells, when the caller has it (large maps)."""
    space0 = robot_space(grid, clearance=params.robot_clearance) if space is None else space
    labels0, _ = components(space0)
    lab0 = label_at(grid, labels0, start[0], start[1])
    if lab0 == 0:
        return False
    comp0 = labels0 == lab0
    space1 = robot_space(grid, wells, clearance=params.robot_clearance, base=space0)
    labels, _ = components(space1)
    lab = label_at(grid, labels, start[0], start[1])
    if lab == 0:
        return False
    if np.any(comp0 & space1 & (labels != lab)):
        return False
    for s in spots:
        if s.style != "plain" or hard is not None:  # hard kinds, and every object of a map or hard arena
            if not spot_feasible(grid, labels, lab, s.kind, s.mount, s.normal, hard):
                return False
            if s.style != "plain":
                continue
        ax = s.mount[0] + s.normal[0] * params.approach_distance
        ay = s.mount[1] + s.normal[1] * params.approach_distance
        if label_at(grid, labels, ax, ay) != lab:
            return False
    for x, y, _ in wells:
        angles = np.linspace(-math.pi, math.pi, 16, endpoint=False)
        if not any(label_at(grid, labels, x + params.well_approach * math.cos(a),
                             y + params.well_approach * math.sin(a)) == lab for a in angles):
            return False
    return True


def try_place(rng, grid: OccupancyGrid, fld: WallField, cast: Cast, params: GeneratorParams, axis: float | None = 0.0,
              *, hard: HardParams | None = None, feats: MapFeatures | None = None, space: np.ndarray | None = None,
              start_cells: np.ndarray | None = None):
    """Places for the start, the cast's wall objects and its wells, all reachable; None when one has none.

    Plain (``hard`` None, ``feats`` None): the arena's places. With ``feats`` (any map, or a hard
    arena): the start in ``start_cells`` (a mask; default the whole robot space), candidates from
    ``feats.bands``, and with ``hard`` a share ``hard.fraction`` of the objects, drawn by ``rng``,
    at a hard kind of place; an object with no place of its kind gets a plain one, and on a map
    with no plain place left, any place the robot can use.
    """
    space = robot_space(grid, clearance=params.robot_clearance) if space is None else space
    labels, _ = components(space)
    start = _place_start(rng, grid, fld, labels if start_cells is None else start_cells.astype(np.int32), params)
    if start is None:
        return None
    scene = _Scene(grid, fld, space, labels, label_at(grid, labels, start[0], start[1]), start, axis,
                   hard=hard, feats=feats)
    if feats is None:
        # wall band: free cells 0.1 to 0.35 m from the nearest wall
        dist_m = fld.dist * grid.resolution
        band = np.argwhere(grid.free & (dist_m >= 0.1) & (dist_m <= 0.35))
    else:
        band = feats.bands["plain"]
    if len(band) == 0 and feats is None:
        return None
    kinds = ["face"] * (1 + len(cast.women)) + ["ring"] * len(cast.ring_colours)
    kinds += ["poster_ring" if p.startswith("ring:") else "poster_face" for p in cast.poster_images]
    if feats is not None and not _place_wells(rng, scene, len(cast.well_colours), params):
        return None  # on a map the wells go first: open floor is scarcer than wall
    for kind in kinds:
        style = "plain"
        if hard is not None and feats is not None and rng.random() < hard.fraction:
            options = [k for k in WALL_KINDS if len(feats.bands[k])]
            if options:
                style = options[int(rng.integers(len(options)))]
        s = None
        for st in dict.fromkeys((style, "plain", "any") if feats is not None else (style, "plain")):
            if (st, kind) in scene.exhausted:
                continue
            if st == "any":
                pool = np.concatenate([feats.bands[k] for k in ("plain", "pillar", "clutter", "corner")])
            else:
                pool = band if st == "plain" else feats.bands[st]
            if len(pool):
                s = _wall_spot(rng, scene, kind, pool, params, st)
            if s is not None:
                break
            if feats is not None:
                scene.exhausted.add((st, kind))
        if s is None:
            return None
        scene.spots.append(s)
    if feats is None and not _place_wells(rng, scene, len(cast.well_colours), params):
        return None
    if not reachable(grid, start, scene.spots, scene.wells, params, hard, space=space if feats is not None else None):
        return None
    return scene


def placement_kinds(scene: _Scene, people, rings, cylinders, posters) -> dict[str, str]:
    """The kind of place of every object of an assembled scene, by key (``people[2]``,
    ``rings[0]``, ...): plain or one of ``WALL_KINDS`` / ``WELL_KINDS``."""
    by_at = {s.at: s.style for s in scene.spots}
    out = {}
    for key, items in (("people", people), ("rings", rings), ("posters", posters)):
        for i, o in enumerate(items):
            out[f"{key}[{i}]"] = by_at.get(tuple(o.at), "plain")
    by_well = {(x, y): st for (x, y, _), st in zip(scene.wells, scene.well_styles)}
    for i, c in enumerate(cylinders):
        out[f"cylinders[{i}]"] = by_well.get(tuple(c.at), "plain")
    return out


def assemble(rng, scene: _Scene, cast: Cast, fld: WallField):
    """The cast as world objects at the scene's places (people, rings, cylinders, posters) and the
    initial pose guess."""
    n_people = 1 + len(cast.women)
    faces = [int(i) for i in rng.choice(N_FACES, size=n_people, replace=False)]
    face_spots = scene.spots[:n_people]
    order = rng.permutation(n_people)  # who stands where; gargamel is entry 0 of the cast
    people = []
    garg = Person("gargamel", faces[0], face_spots[order[0]].at, role="gargamel", prefers=cast.prefers,
                  approves=cast.approves)
    people.append(garg)
    for k, (name, hair, fav, willing) in enumerate(cast.women, start=1):
        people.append(Person(name, faces[k], face_spots[order[k]].at, role="woman", hair=hair,
                             favourite_colour=fav, will_marry=willing))
    # gargamel's place in the file: random
    gi = int(rng.integers(n_people))
    people.insert(gi, people.pop(0))
    ring_spots = scene.spots[n_people:n_people + len(cast.ring_colours)]
    rings = [Ring(c, s.at, _r3(float(rng.choice([0.32, 0.35, 0.38, 0.4, 0.42, 0.45]))))
             for c, s in zip(cast.ring_colours, ring_spots)]
    poster_spots = scene.spots[n_people + len(cast.ring_colours):]
    posters = [Poster(img, s.at) for img, s in zip(cast.poster_images, poster_spots)]
    cylinders = [Cylinder(c, (x, y), r) for c, (x, y, r) in zip(cast.well_colours, scene.wells)]
    guess = _place_guess(rng, scene.grid, fld, scene.start)
    return people, rings, cylinders, posters, guess
