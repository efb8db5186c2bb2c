"""Random, valid, solvable RInS-like worlds from a seed.

``generate_world(seed, out_dir)`` writes ``world.yaml``, ``map.yaml`` and ``map.pgm`` into
``out_dir`` and returns the path of ``world.yaml``. All randomness comes from
``numpy.random.default_rng(seed)``: the same seed gives byte-identical files.

The arena: a walled rectangle of about 5 to 7 m a side at 0.05 m per cell, walls 2 to 3 cells
thick, with internal walls (spurs from the outer walls, a room with a door, a free-standing
corridor wall or a T), usually rotated by a few degrees and rasterised with OpenCV without
anti-aliasing, so that the walls are staircased like a SLAM map. Outside the arena is unknown.

The objects: Gargamel, 4 to 6 women (at least one full solution of the story; the others are
decoys: hair that does not match, refusals, favourite colours without a ring or a well, or not
approved by Gargamel), 4 to 8 rings, 3 to 6 wells and 1 to 3 posters (non-faces and flat ring
pictures). Faces, rings and posters stand 0.15 to 0.3 m in front of straight wall stretches (not in
corners, spaced apart); wells stand in open floor with wider passages than the validity rule asks;
every approach spot (0.5 m in front of each wall object, 0.45 m around each well) is reachable by a
robot of radius 0.18 m with 5 cm to spare, in one connected free space.

The written world is loaded back with :func:`sim.world.load_world` and its story checked with
:func:`sim.story.check_story`; placement is retried (same generator) until both pass, a bounded
number of times, then :class:`GenerationError` is raised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from navigation.grid import OccupancyGrid, grey_to_occupancy
from robot_api.messages import COLOURS, HAIR_COLOURS, HAIR_LENGTHS
from sim.placement import WallField, wall_mount
from sim.story import check_story
from sim.world import (FACE_SIZE, N_FACES, ROBOT_RADIUS, Cylinder, Person, Poster, Ring, World, WorldError,
                       load_world, validate_world)
from robot_api.geometry import wrap_angle

RESOLUTION = 0.05
WOMAN_NAMES = ("ana", "berta", "cilka", "dora", "eva", "fani", "greta", "hana", "iva", "jana", "katja", "lea",
               "maja", "nina", "olga", "petra", "rozi", "sara", "tina", "urska", "vesna", "zala")


class GenerationError(RuntimeError):
    """No valid world could be made within the try budget (a bug or impossible parameters)."""


@dataclass(frozen=True)
class GeneratorParams:
    """Sizes and margins of generated worlds (metres, radians). Defaults are the documented ones."""

    resolution: float = RESOLUTION
    arena_min: float = 5.0  # interior edge length range
    arena_max: float = 6.6
    wall_thickness: tuple[float, float] = (0.055, 0.095)  # drawn polygon width; rasterises to 2-3 cells
    max_rotation: float = math.radians(4.0)
    rotation_probability: float = 0.75
    margin: float = 0.25  # unknown border around the arena
    robot_clearance: float = ROBOT_RADIUS + 0.05  # free space the robot needs around its centre
    comfort_radius: float = 0.45  # passages narrower than twice this are "narrow"
    approach_distance: float = 0.5  # approach spot in front of faces, rings and posters
    well_approach: float = 0.45  # approach spots around a well
    wall_offset: tuple[float, float] = (0.15, 0.30)  # `at` in front of the wall surface
    corner_clearance: float = 0.45  # no other wall in front of the wall plane within this
    max_normal_error: float = math.radians(5.0)  # snapped normal vs the drawn wall's direction
    face_spacing: float = 1.2  # between faces and face-like posters (robustifier merge distance)
    ring_spacing: float = 0.8  # between rings and ring pictures
    object_spacing: float = 0.6  # between any two wall objects
    well_wall_passage: float = 0.65  # between a well and the walls (validity asks 0.5)
    well_well_passage: float = 0.8  # between two wells
    well_object_distance: float = 0.9  # between a well's centre and any wall object
    well_radius: float = 0.12
    start_clearance: float = 0.4
    layout_tries: int = 40
    placement_tries: int = 8
    candidate_tries: int = 400


# ---------------------------------------------------------------------------------------- layout


@dataclass(frozen=True)
class Layout:
    """An arena in its own frame: interior [0, width] x [0, height], walls as rectangles.

    ``walls`` are axis-aligned rectangles ``(x0, y0, x1, y1)`` in the arena frame; the arena frame
    maps to the world by a rotation ``rotation`` about the interior's centre, which lands on the
    world origin.
    """

    width: float
    height: float
    thickness: float
    rotation: float
    walls: tuple[tuple[float, float, float, float], ...]
    kind: str = "custom"

    def to_world(self, x, y):
        """Arena-frame point(s) to world (map frame) point(s)."""
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        dx = np.asarray(x, dtype=float) - self.width / 2
        dy = np.asarray(y, dtype=float) - self.height / 2
        return c * dx - s * dy, s * dx + c * dy


def outer_walls(width: float, height: float, t: float) -> list[tuple[float, float, float, float]]:
    return [(-t, -t, width + t, 0.0), (-t, height, width + t, height + t), (-t, 0.0, 0.0, height),
            (width, 0.0, width + t, height)]


def segment(x0: float, y0: float, x1: float, y1: float, t: float, *, overlap: float = 0.03):
    """An axis-aligned wall of thickness t along the centre line (x0, y0)-(x1, y1), extended by
    ``overlap`` at both ends so that it joins the wall it starts from."""
    if abs(y1 - y0) < 1e-9:  # horizontal
        xa, xb = sorted((x0, x1))
        return (xa - overlap, y0 - t / 2, xb + overlap, y0 + t / 2)
    ya, yb = sorted((y0, y1))
    return (x0 - t / 2, ya - overlap, x0 + t / 2, yb + overlap)


def _spur(side: int, u: float, length: float, W: float, H: float, t: float):
    """A wall from outer side ``side`` (0 bottom, 1 right, 2 top, 3 left) at position u along it."""
    if side == 0:
        return segment(u, 0.0, u, length, t)
    if side == 2:
        return segment(u, H, u, H - length, t)
    if side == 3:
        return segment(0.0, u, length, u, t)
    return segment(W, u, W - length, u, t)


def _parallel(side: int, depth: float, a: float, b: float, W: float, H: float, t: float, overlap: float = 0.0):
    """A wall parallel to outer side ``side`` at distance ``depth`` from it, from a to b along it."""
    if side == 0:
        return segment(a, depth, b, depth, t, overlap=overlap)
    if side == 2:
        return segment(a, H - depth, b, H - depth, t, overlap=overlap)
    if side == 3:
        return segment(depth, a, depth, b, t, overlap=overlap)
    return segment(W - depth, a, W - depth, b, t, overlap=overlap)


def random_layout(rng: np.random.Generator, params: GeneratorParams = GeneratorParams()) -> Layout:
    """A random arena: size, wall thickness, rotation and internal walls."""
    W = float(rng.uniform(params.arena_min, params.arena_max))
    H = float(rng.uniform(params.arena_min, params.arena_max))
    t = float(rng.uniform(*params.wall_thickness))
    rot = float(rng.uniform(-params.max_rotation, params.max_rotation)) if rng.random() < params.rotation_probability else 0.0
    kind = str(rng.choice(["spurs", "room", "corridor", "tee"]))
    along = lambda side: W if side in (0, 2) else H  # noqa: E731  length of a side
    across = lambda side: H if side in (0, 2) else W  # noqa: E731  distance to the opposite side
    walls = []
    if kind == "spurs":
        for _ in range(int(rng.integers(2, 4))):
            side = int(rng.integers(4))
            u = float(rng.uniform(1.2, along(side) - 1.2))
            walls.append(_spur(side, u, float(rng.uniform(1.2, min(2.4, 0.5 * across(side)))), W, H, t))
    elif kind == "room":
        side = int(rng.integers(4))
        depth = float(rng.uniform(1.6, 2.2))
        L = along(side)
        door = float(rng.uniform(1.0, 1.3))
        if rng.random() < 0.5:  # door at one end
            if rng.random() < 0.5:
                walls.append(_parallel(side, depth, -0.03, L - door, W, H, t))
            else:
                walls.append(_parallel(side, depth, door, L + 0.03, W, H, t))
        else:  # door in the middle
            p = float(rng.uniform(1.2, L - 1.2 - door))
            walls.append(_parallel(side, depth, -0.03, p, W, H, t))
            walls.append(_parallel(side, depth, p + door, L + 0.03, W, H, t))
        if rng.random() < 0.7:  # a spur on the far side of the room wall
            opp = (side + 2) % 4
            room_left = across(side) - depth
            walls.append(_spur(opp, float(rng.uniform(1.2, along(opp) - 1.2)),
                               float(rng.uniform(0.9, max(1.0, room_left - 1.4))), W, H, t))
    elif kind == "corridor":
        side = int(rng.integers(4))
        depth = float(rng.uniform(1.2, 1.7))
        L = along(side)
        a = float(rng.uniform(1.0, 1.6))
        b = float(rng.uniform(L - 1.6, L - 1.0))
        walls.append(_parallel(side, depth, a, b, W, H, t))
        if rng.random() < 0.7:
            opp = (side + 2) % 4
            walls.append(_spur(opp, float(rng.uniform(1.2, along(opp) - 1.2)),
                               float(rng.uniform(0.9, max(1.0, across(side) - depth - 1.4))), W, H, t))
    else:  # tee: a spur with a crossbar at its tip, and another spur
        side = int(rng.integers(4))
        u = float(rng.uniform(2.0, along(side) - 2.0))
        length = float(rng.uniform(1.3, min(2.2, 0.5 * across(side))))
        walls.append(_spur(side, u, length, W, H, t))
        half = float(rng.uniform(0.5, 0.8))
        walls.append(_parallel(side, length, u - half, u + half, W, H, t))
        opp = (side + 2) % 4
        walls.append(_spur(opp, float(rng.uniform(1.2, along(opp) - 1.2)),
                           float(rng.uniform(0.9, max(1.0, across(side) - length - 1.5))), W, H, t))
    return Layout(W, H, t, rot, tuple(outer_walls(W, H, t) + walls), kind)


def rasterise(layout: Layout, params: GeneratorParams = GeneratorParams()) -> OccupancyGrid:
    """Draw a layout into an occupancy grid (map_server image values: 0 wall, 254 free, 205 unknown).

    The grid's origin has yaw 0 (like a SLAM map): the layout's rotation is in the raster itself.
    """
    res = params.resolution
    W, H, t, rot = layout.width, layout.height, layout.thickness, layout.rotation
    c, s = abs(math.cos(rot)), abs(math.sin(rot))
    ex = (c * (W + 2 * t) + s * (H + 2 * t)) / 2 + params.margin
    ey = (s * (W + 2 * t) + c * (H + 2 * t)) / 2 + params.margin
    half_c, half_r = int(math.ceil(ex / res)), int(math.ceil(ey / res))
    cols, rows = 2 * half_c, 2 * half_r
    origin = (float(f"{-half_c * res:.6g}"), float(f"{-half_r * res:.6g}"), 0.0)
    img = np.full((rows, cols), 205, dtype=np.uint8)
    shift = 8

    def poly(x0, y0, x1, y1):
        xs, ys = layout.to_world(np.array([x0, x1, x1, x0]), np.array([y0, y0, y1, y1]))
        col = (xs - origin[0]) / res - 0.5  # OpenCV pixel centres are integers
        row = rows - (ys - origin[1]) / res - 0.5
        return np.round(np.stack([col, row], axis=1) * (1 << shift)).astype(np.int32)

    cv2.fillPoly(img, [poly(0.0, 0.0, W, H)], 254, lineType=cv2.LINE_8, shift=shift)
    cv2.fillPoly(img, [poly(*w) for w in layout.walls], 0, lineType=cv2.LINE_8, shift=shift)
    data = grey_to_occupancy(img)
    return OccupancyGrid(data=data, resolution=res, origin=origin, source="<generated>")


# ---------------------------------------------------------------------------------------- free space


def robot_space(grid: OccupancyGrid, cylinders=(), *, clearance: float = ROBOT_RADIUS + 0.05) -> np.ndarray:
    """Cells where the centre of a disc robot keeps ``clearance`` (m) from every non-free cell and
    from every cylinder ``(x, y, radius)``: the free space eroded by the robot."""
    res = grid.resolution
    dist = ndimage.distance_transform_edt(grid.free)  # cells, centre to the nearest non-free centre
    ok = (dist - 0.5) * res >= clearance
    if len(cylinders):
        rr, cc = np.mgrid[0:grid.rows, 0:grid.cols]
        xs, ys = grid.cell_to_world(rr, cc)
        for x, y, r in cylinders:
            ok &= np.hypot(xs - x, ys - y) - r >= clearance
    return ok


def _components(space: np.ndarray) -> tuple[np.ndarray, int]:
    return ndimage.label(space)


def _label_at(grid: OccupancyGrid, labels: np.ndarray, x: float, y: float) -> int:
    r, c = grid.world_to_cell(x, y)
    if not grid.in_bounds(r, c):
        return 0
    return int(labels[r, c])


def layout_ok(grid: OccupancyGrid, params: GeneratorParams = GeneratorParams()) -> bool:
    """One connected robot space, and no sizeable region behind a passage narrower than 2 x comfort."""
    _, n = _components(robot_space(grid, clearance=params.robot_clearance))
    if n != 1:
        return False
    labels, n = _components(robot_space(grid, clearance=params.comfort_radius))
    if n == 0:
        return False
    sizes = np.bincount(labels.ravel())[1:]
    return sizes.max() >= 0.97 * sizes.sum()


# ---------------------------------------------------------------------------------------- placement


@dataclass
class _Spot:
    kind: str  # face, ring, poster_face, poster_ring
    at: tuple[float, float]
    mount: tuple[float, float]
    normal: tuple[float, float]


@dataclass
class _Scene:
    grid: OccupancyGrid
    field_: WallField
    space: np.ndarray
    labels: np.ndarray
    start_label: int
    start: tuple[float, float, float]
    axis: float = 0.0  # the layout's rotation: drawn walls run along axis + k * 90 degrees
    spots: list = field(default_factory=list)
    wells: list = field(default_factory=list)  # (x, y, r)


def _r3(v: float) -> float:
    return float(f"{v:.3f}") + 0.0  # + 0.0: no negative zero


def _wall_spot(rng, scene: _Scene, kind: str, band: np.ndarray, params: GeneratorParams) -> _Spot | None:
    """A point in front of a straight stretch of wall, clear of corners and of other objects."""
    grid, fld = scene.grid, scene.field_
    res = grid.resolution
    near_face = kind in ("face", "poster_face")
    near_ring = kind in ("ring", "poster_ring")
    for _ in range(params.candidate_tries):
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
        if not _straight_wall(grid, m, params):
            continue
        ax, ay = m.x + m.nx * params.approach_distance, m.y + m.ny * params.approach_distance
        if _label_at(grid, scene.labels, ax, ay) != scene.start_label:
            continue
        if math.hypot(ax - scene.start[0], ay - scene.start[1]) < 0.3:
            continue
        return _Spot(kind, at, (m.x, m.y), (m.nx, m.ny))
    return None


def _straight_wall(grid: OccupancyGrid, m, params: GeneratorParams) -> bool:
    """Wall behind the whole object (and a little more), and no other wall in front of its plane."""
    res = grid.resolution
    n = np.array([m.nx, m.ny])
    tng = np.array([-m.ny, m.nx])
    p0 = np.array([m.x, m.y])
    # wall behind: for every column across the width (+5 cm each side), an occupied cell within 10 cm
    us = np.linspace(-(FACE_SIZE / 2 + 0.05), FACE_SIZE / 2 + 0.05, 9)
    ds = np.arange(0.01, 0.10 + 1e-9, res / 4)
    pts = p0[None, None, :] + us[:, None, None] * tng - ds[None, :, None] * n
    r, c = grid.world_to_cell(pts[..., 0], pts[..., 1])
    inb = grid.in_bounds(r, c)
    occ = np.zeros(r.shape, dtype=bool)
    occ[inb] = grid.occupied[r[inb], c[inb]]
    if not occ.any(axis=1).all():
        return False
    # nothing occupied in front of the wall plane within corner_clearance
    k = int(math.ceil(params.corner_clearance / res)) + 1
    r0, c0 = grid.world_to_cell(m.x, m.y)
    rlo, rhi = max(r0 - k, 0), min(r0 + k + 1, grid.rows)
    clo, chi = max(c0 - k, 0), min(c0 + k + 1, grid.cols)
    rr, cc = np.nonzero(~grid.free[rlo:rhi, clo:chi])
    if len(rr) == 0:
        return True
    xs, ys = grid.cell_to_world(rr + rlo, cc + clo)
    dx, dy = np.atleast_1d(xs) - m.x, np.atleast_1d(ys) - m.y
    near = np.hypot(dx, dy) <= params.corner_clearance
    ahead = dx * m.nx + dy * m.ny
    return not np.any(near & (ahead > 0.05))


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
    grid, fld = scene.grid, scene.field_
    rad = params.well_radius
    cells = np.argwhere(scene.labels == scene.start_label)
    for _ in range(n):
        placed = False
        for _ in range(params.candidate_tries):
            r, c = cells[int(rng.integers(len(cells)))]
            x, y = grid.cell_to_world(r, c)
            x = _r3(x + float(rng.uniform(-0.025, 0.025)))
            y = _r3(y + float(rng.uniform(-0.025, 0.025)))
            if not grid.is_free(x, y) or fld.clearance(x, y) - rad < params.well_wall_passage:
                continue
            if math.hypot(x - scene.start[0], y - scene.start[1]) - rad - ROBOT_RADIUS < 0.3:
                continue
            if any(math.hypot(x - wx, y - wy) - rad - wr < params.well_well_passage for wx, wy, wr in scene.wells):
                continue
            if any(math.hypot(x - s.mount[0], y - s.mount[1]) < params.well_object_distance for s in scene.spots):
                continue
            scene.wells.append((x, y, rad))
            placed = True
            break
        if not placed:
            return False
    return True


def reachable(grid: OccupancyGrid, start, spots, wells, params: GeneratorParams = GeneratorParams()) -> bool:
    """With the wells as obstacles: one connected robot space, holding the start, every wall
    object's approach spot and, for each well, at least one spot at ``well_approach`` around it."""
    space = robot_space(grid, wells, clearance=params.robot_clearance)
    labels, n = _components(space)
    if n != 1:
        return False
    lab = _label_at(grid, labels, start[0], start[1])
    if lab == 0:
        return False
    for s in spots:
        ax = s.mount[0] + s.normal[0] * params.approach_distance
        ay = s.mount[1] + s.normal[1] * params.approach_distance
        if _label_at(grid, labels, ax, ay) != lab:
            return False
    for x, y, _ in wells:
        angles = np.linspace(-math.pi, math.pi, 16, endpoint=False)
        if not any(_label_at(grid, labels, x + params.well_approach * math.cos(a),
                             y + params.well_approach * math.sin(a)) == lab for a in angles):
            return False
    return True


# ---------------------------------------------------------------------------------------- the story


@dataclass
class _Cast:
    prefers: tuple[str, str]
    approves: tuple[str, ...] | None
    women: list  # (name, hair, favourite_colour, will_marry)
    ring_colours: list
    well_colours: list
    poster_images: list


def _other_hair(rng, prefers):
    options = [(a, b) for a in HAIR_LENGTHS for b in HAIR_COLOURS if (a, b) != prefers]
    return options[int(rng.integers(len(options)))]


def random_cast(rng: np.random.Generator) -> _Cast:
    """Gargamel's wish, the women (one full solution and decoys), the colours of rings and wells,
    and the posters."""
    prefers = (str(rng.choice(HAIR_LENGTHS)), str(rng.choice(HAIR_COLOURS)))
    n_women = int(rng.integers(4, 7))
    n_rings = int(rng.integers(4, 9))
    n_wells = int(rng.integers(3, 7))
    n_posters = int(rng.integers(1, 4))
    sol = str(rng.choice(COLOURS))
    others = [c for c in COLOURS if c != sol]
    decoy_kinds = ["mismatch", "refuses", "no_ring", "no_well", "unapproved", "mismatch", "refuses"]
    kinds = ["solution"] + [str(rng.choice(decoy_kinds)) for _ in range(n_women - 1)]
    # at most one colour without rings and one without wells, so that there are colours to spare
    no_ring = str(rng.choice(others)) if "no_ring" in kinds else None
    no_well = None
    if "no_well" in kinds:
        choices = [c for c in others if c != no_ring]
        no_well = str(rng.choice(choices))
    names = [str(n) for n in rng.choice(WOMAN_NAMES, size=n_women, replace=False)]
    women = []
    for name, kind in zip(names, kinds):
        hair, fav, willing = prefers, sol, True
        if kind == "mismatch":
            hair, fav, willing = _other_hair(rng, prefers), str(rng.choice(COLOURS)), bool(rng.random() < 0.7)
        elif kind == "refuses":
            fav, willing = str(rng.choice(COLOURS)), False
        elif kind == "no_ring":
            fav, willing = no_ring, bool(rng.random() < 0.8)
        elif kind == "no_well":
            fav, willing = no_well, bool(rng.random() < 0.8)
        elif kind == "unapproved":
            fav = str(rng.choice(COLOURS))
        women.append((name, hair, fav, willing, kind))
    approves = None
    if "unapproved" in kinds or rng.random() < 0.25:
        approves = tuple(w[0] for w in women if w[1] == prefers and w[4] != "unapproved")
    # colours of rings and wells: the solution's colour exactly once each, no ring of no_ring,
    # no well of no_well; distinct colours first, repeats only when more are needed
    def colours(n, banned):
        pool = [c for c in others if c != banned]
        pool = [pool[i] for i in rng.permutation(len(pool))]
        out = [sol] + pool[: n - 1]
        while len(out) < n:
            out.append(pool[int(rng.integers(len(pool)))])
        return [out[i] for i in rng.permutation(len(out))]

    ring_colours = colours(n_rings, no_ring)
    well_colours = colours(n_wells, no_well)
    nonfaces = [int(i) for i in rng.choice(N_FACES, size=n_posters, replace=False)]
    posters = []
    for i in range(n_posters):
        if rng.random() < 0.5:
            # a flat ring picture, in a colour that matters when possible
            c = str(rng.choice([sol, no_ring or sol, str(rng.choice(COLOURS))]))
            posters.append(f"ring:{c}")
        else:
            posters.append(f"nonface:{nonfaces[i]}")
    order = rng.permutation(n_women)
    women = [women[i] for i in order]
    return _Cast(prefers, approves, [w[:4] for w in women], ring_colours, well_colours, posters)


# ---------------------------------------------------------------------------------------- writing


def _fmt(v: float) -> str:
    s = f"{v:.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def world_yaml(*, name: str, comment: str, time_budget: float, start, guess, people, rings, cylinders,
               posters, map_name: str = "map.yaml") -> str:
    """World file text (format 1) with a stable layout and number formatting."""
    pt = lambda p: f"{{x: {_fmt(p[0])}, y: {_fmt(p[1])}}}"  # noqa: E731
    pose = lambda p: f"{{x: {_fmt(p[0])}, y: {_fmt(p[1])}, yaw: {_fmt(p[2])}}}"  # noqa: E731
    out = [f"# {comment}", "format: 1", f"name: {name}", f"map: {map_name}", "wall_height: 0.5",
           f"time_budget: {_fmt(time_budget)}", "", "robot:", f"  start: {pose(start)}",
           f"  initial_guess: {pose(guess)}", "", "people:"]
    for p in people:
        out += [f"  - name: {p.name}", f"    face: {p.face}", f"    at: {pt(p.at)}"]
        if p.height != 0.35:
            out.append(f"    height: {_fmt(p.height)}")
        out.append(f"    role: {p.role}")
        if p.role == "gargamel":
            out.append(f"    prefers: {{hair_length: {p.prefers[0]}, hair_colour: {p.prefers[1]}}}")
            if p.approves is not None:
                out.append(f"    approves: [{', '.join(p.approves)}]")
        else:
            out += [f"    hair: {{length: {p.hair[0]}, colour: {p.hair[1]}}}",
                    f"    favourite_colour: {p.favourite_colour}",
                    f"    will_marry: {'true' if p.will_marry else 'false'}"]
    out += ["", "rings:"] if rings else ["", "rings: []"]
    for r in rings:
        out += [f"  - colour: {r.colour}", f"    at: {pt(r.at)}", f"    height: {_fmt(r.height)}"]
    out += ["", "cylinders:"] if cylinders else ["", "cylinders: []"]
    for c in cylinders:
        out += [f"  - colour: {c.colour}", f"    at: {pt(c.at)}"]
        if c.radius != 0.12:
            out.append(f"    radius: {_fmt(c.radius)}")
        if c.height != 0.4:
            out.append(f"    height: {_fmt(c.height)}")
    out += ["", "posters:"] if posters else ["", "posters: []"]
    for p in posters:
        out += [f"  - image: \"{p.image}\"", f"    at: {pt(p.at)}"]
        if p.height != 0.35:
            out.append(f"    height: {_fmt(p.height)}")
    return "\n".join(out) + "\n"


def write_world_files(out_dir: Path, grid: OccupancyGrid, text: str) -> Path:
    """Write ``map.pgm``, ``map.yaml`` and ``world.yaml`` into out_dir; returns the world path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    grid.to_pgm(out_dir / "map.pgm")
    (out_dir / "map.yaml").write_text(grid.map_server_yaml("map.pgm"))
    path = out_dir / "world.yaml"
    path.write_text(text)
    return path


# ---------------------------------------------------------------------------------------- main


def _try_place(rng, grid: OccupancyGrid, fld: WallField, cast: _Cast, params: GeneratorParams, axis: float = 0.0):
    space = robot_space(grid, clearance=params.robot_clearance)
    labels, _ = _components(space)
    start = _place_start(rng, grid, fld, labels, params)
    if start is None:
        return None
    scene = _Scene(grid, fld, space, labels, _label_at(grid, labels, start[0], start[1]), start, axis)
    # wall band: free cells 0.1 to 0.35 m from the nearest wall
    dist_m = fld.dist * grid.resolution
    band = np.argwhere(grid.free & (dist_m >= 0.1) & (dist_m <= 0.35))
    if len(band) == 0:
        return None
    kinds = ["face"] * (1 + len(cast.women)) + ["ring"] * len(cast.ring_colours)
    kinds += ["poster_ring" if p.startswith("ring:") else "poster_face" for p in cast.poster_images]
    for kind in kinds:
        s = _wall_spot(rng, scene, kind, band, params)
        if s is None:
            return None
        scene.spots.append(s)
    if not _place_wells(rng, scene, len(cast.well_colours), params):
        return None
    if not reachable(grid, start, scene.spots, scene.wells, params):
        return None
    return scene


def _assemble(rng, scene: _Scene, cast: _Cast, fld: WallField):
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


def generate_world(seed: int, out_dir: Path, params: GeneratorParams = GeneratorParams()) -> Path:
    """Write a random valid, solvable world for ``seed`` into ``out_dir`` (created if missing).

    Writes ``world.yaml``, ``map.yaml`` and ``map.pgm``; returns the path of ``world.yaml``. The same
    seed gives byte-identical files. Raises GenerationError when no valid world was found within
    the try budget (``params.layout_tries`` layouts x ``params.placement_tries`` placements), and
    WorldError for a negative seed.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        # WorldError: the CLI prints it as one line and exits 2
        raise WorldError(f"--seed {seed!r}: expected a non-negative integer")
    out_dir = Path(out_dir)
    rng = np.random.default_rng(int(seed))
    last_error = "no layout passed the free-space checks"
    for _ in range(params.layout_tries):
        layout = random_layout(rng, params)
        grid = rasterise(layout, params)
        if not layout_ok(grid, params):
            continue
        fld = WallField.from_grid(grid)
        for _ in range(params.placement_tries):
            cast = random_cast(rng)
            scene = _try_place(rng, grid, fld, cast, params, layout.rotation)
            if scene is None:
                last_error = "could not place every object"
                continue
            people, rings, cylinders, posters, guess = _assemble(rng, scene, cast, fld)
            world = World(path=str(out_dir / "world.yaml"), name=f"generated-{seed}", grid=grid, wall_height=0.5,
                          time_budget=900.0, start=scene.start, initial_guess=guess, people=tuple(people),
                          rings=tuple(rings), cylinders=tuple(cylinders), posters=tuple(posters))
            try:
                validate_world(world)
            except WorldError as exc:
                last_error = str(exc)
                continue
            if not check_story(world).solvable:  # cannot happen by construction; checked anyway
                last_error = "story has no solution"
                continue
            text = world_yaml(name=f"generated-{seed}",
                              comment=f"generated by sim.generator (seed {seed}, layout {layout.kind}); do not edit",
                              time_budget=900, start=scene.start, guess=guess, people=people, rings=rings,
                              cylinders=cylinders, posters=posters)
            path = write_world_files(out_dir, grid, text)
            try:
                loaded = load_world(path)
            except WorldError as exc:
                last_error = str(exc)
                continue
            if not check_story(loaded).solvable or not np.array_equal(loaded.grid.data, grid.data):
                last_error = "the written world differs from the generated one"
                continue
            return path
    raise GenerationError(f"seed {seed}: no valid world after {params.layout_tries} layouts ({last_error})")
