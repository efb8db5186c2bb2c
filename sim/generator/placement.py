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

from navigation.grid import OccupancyGrid
from robot_api.geometry import wrap_angle
from robot_api.platform import ROBOT_RADIUS
from sim.generator.cast import Cast
from sim.generator.layout import components, label_at, robot_space
from sim.generator.params import GeneratorParams
from sim.placement import WallField, wall_mount
from sim.world import FACE_SIZE, N_FACES, Cylinder, Person, Poster, Ring


@dataclass
class Spot:
    """A wall object's place: ``at`` as in the world file, its wall mount and the wall's normal."""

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


def _wall_spot(rng, scene: _Scene, kind: str, band: np.ndarray, params: GeneratorParams) -> Spot | None:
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
        if not straight_wall(grid, m, params):
            continue
        ax, ay = m.x + m.nx * params.approach_distance, m.y + m.ny * params.approach_distance
        if label_at(grid, scene.labels, ax, ay) != scene.start_label:
            continue
        if math.hypot(ax - scene.start[0], ay - scene.start[1]) < 0.3:
            continue
        return Spot(kind, at, (m.x, m.y), (m.nx, m.ny))
    return None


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
    labels, n = components(space)
    if n != 1:
        return False
    lab = label_at(grid, labels, start[0], start[1])
    if lab == 0:
        return False
    for s in spots:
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


def try_place(rng, grid: OccupancyGrid, fld: WallField, cast: Cast, params: GeneratorParams, axis: float = 0.0):
    """Places for the start, the cast's wall objects and its wells, all reachable; None when one has none."""
    space = robot_space(grid, clearance=params.robot_clearance)
    labels, _ = components(space)
    start = _place_start(rng, grid, fld, labels, params)
    if start is None:
        return None
    scene = _Scene(grid, fld, space, labels, label_at(grid, labels, start[0], start[1]), start, axis)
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
