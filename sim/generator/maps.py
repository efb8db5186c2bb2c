"""The story on any ROS map_server map (``mission world generate --map MAP.yaml``).

``generate_map_world(map_yaml, seed, out_dir, region=None, hard=False)`` places the same cast as
the arena generator (:func:`sim.generator.cast.random_cast`: Gargamel, the women, rings, wells,
posters) on a map drawn by others: a SLAM map with noisy walls, clutter (table legs, shelves),
openings to unknown space. It writes ``world.yaml`` and the map it used (``map.yaml`` +
``map.pgm``: the trinary map, cropped to ``region`` when one is given, in the map frame; free
cells on its border, where the cut or the map's edge runs through floor, become wall) into
``out_dir``; the same map, region and seed give the same bytes.

Where objects may go: only in the robot space (free cells ``GeneratorParams.robot_clearance`` =
robot radius + 5 cm from every occupied or unknown cell) connected to the start, which is drawn in
the largest connected piece of it; every approach spot must lie there too, with the wells as
obstacles and without cutting any of it off (:func:`sim.generator.placement.reachable`, the
arena's own check). A share of the objects, drawn by the seed, goes to hard places
(``MapGenParams.plain_fraction``, 30 %, of them; ``HardParams.fraction``, 50 %, with ``hard``), each still
feasible for the robot.

The time budget comes from the reachable free area A (m^2, :func:`sim.generator.reachable_area`)
by ``BudgetRule``: ``max(900, ceil(11.6 * A / 10) * 10)`` s (155 m^2 -> 1800 s; the plain arena's
35 m^2 -> 900 s). The header of ``world.yaml`` names the map, the area, the budget and every hard
placement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from navigation.grid import FREE, OCCUPIED, UNKNOWN, MapError, OccupancyGrid
from sim.generator.cast import random_cast
from sim.generator.layout import components, robot_space
from sim.generator.params import BudgetRule, GeneratorParams, HardParams
from sim.generator.placement import map_features, try_place
from sim.generator.realise import GenerationError, check_seed, hard_kinds, reachable_area, realise
from sim.placement import WallField
from sim.world import WorldError


@dataclass(frozen=True)
class MapGenParams:
    """Parameters of worlds on maps (metres, m^2). Defaults are the documented ones."""

    generator: GeneratorParams = GeneratorParams()  # its candidate_tries replaced by hard.plain_tries
    hard: HardParams = HardParams()  # with --hard
    plain_fraction: float = 0.3  # share of hard placements without --hard (HardParams.fraction with it)
    budget: BudgetRule = BudgetRule()
    min_area: float = 6.0  # reachable free area the story needs at the least
    min_region: float = 1.0  # a region's shortest side
    placement_tries: int = 16


@dataclass(frozen=True)
class MapWorld:
    """What ``generate_map_world`` wrote: the world file, its area (m^2), budget (s) and the hard
    placements (key -> kind, as the header names them; plain objects are not listed)."""

    path: Path
    area_m2: float
    time_budget: int
    kinds: dict = field(default_factory=dict)


def parse_region(text: str) -> tuple[float, float, float, float]:
    """``"x0,y0,x1,y1"`` (metres, map frame) to a box; WorldError naming ``--region`` otherwise."""
    try:
        vals = tuple(float(v) for v in str(text).split(","))
    except ValueError:
        vals = ()
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals) or not (vals[0] < vals[2] and vals[1] < vals[3]):
        raise WorldError(f"--region {text}: expected x0,y0,x1,y1 (four numbers in metres, map frame, "
                         f"x0 < x1 and y0 < y1)")
    return vals


def load_map(path) -> OccupancyGrid:
    """A map_server map for ``--map``; WorldError naming ``--map`` and the map's own problem."""
    try:
        return OccupancyGrid.from_map_server(Path(path))
    except MapError as exc:
        raise WorldError(f"--map {exc}") from None


def _short(v: float) -> float:
    """A number as the written map_server YAML keeps it (6 significant digits)."""
    return float(f"{v:.6g}") + 0.0


class CachedGrid(OccupancyGrid):
    """An OccupancyGrid whose masks are computed once (read-only): placement asks for
    ``occupied`` and ``free`` thousands of times, and on a map of a million cells each would be
    a full comparison."""

    @cached_property
    def occupied(self) -> np.ndarray:
        return _read_only(self.data == OCCUPIED)

    @cached_property
    def free(self) -> np.ndarray:
        return _read_only(self.data == FREE)

    @cached_property
    def unknown(self) -> np.ndarray:
        return _read_only(self.data == UNKNOWN)


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _closed(data: np.ndarray) -> np.ndarray:
    """The grid with its free border cells made occupied: where the region's cut (or the map's
    own edge) runs through free floor, the world gets a wall, so that the robot cannot drive off
    the map (the simulator builds walls from occupied cells only)."""
    out = np.array(data, dtype=np.int8, copy=True)
    for sl in ((0, slice(None)), (-1, slice(None)), (slice(None), 0), (slice(None), -1)):
        edge = out[sl]
        edge[edge == FREE] = OCCUPIED
    return out


def crop_grid(grid: OccupancyGrid, region=None, *, text: str | None = None,
              params: MapGenParams = MapGenParams()) -> OccupancyGrid:
    """The grid cut to the cells that overlap ``region`` ``(x0, y0, x1, y1)`` (map frame), its
    origin moved so that every cell keeps its world position; the whole grid for None. Free
    cells on the border become walls (``_closed``: the cut is a wall). The origin and resolution
    are rounded as the written map keeps them (so the written world loads back to the same cells
    and points)."""
    res, origin = _short(grid.resolution), tuple(_short(v) for v in grid.origin)
    if region is None:
        return CachedGrid(data=_closed(grid.data), resolution=res, origin=origin, source=grid.source)
    x0, y0, x1, y1 = region
    where = f"--region {text if text is not None else ','.join(f'{v:g}' for v in region)}"
    if min(x1 - x0, y1 - y0) < params.min_region:
        raise WorldError(f"{where}: expected a region at least {params.min_region:g} m on each side")
    rows, cols = grid.world_to_grid_continuous(np.array([x0, x1, x1, x0]), np.array([y0, y0, y1, y1]))
    r0, r1 = max(int(math.floor(rows.min())), 0), min(int(math.ceil(rows.max())), grid.rows)
    c0, c1 = max(int(math.floor(cols.min())), 0), min(int(math.ceil(cols.max())), grid.cols)
    if r1 - r0 < 2 or c1 - c0 < 2:
        xmin, xmax, ymin, ymax = grid.extent()
        raise WorldError(f"{where}: outside the map (it covers x {xmin:g} to {xmax:g}, y {ymin:g} to {ymax:g} m)")
    ox, oy = grid.grid_to_world_continuous(float(r1), float(c0))
    return CachedGrid(data=_closed(grid.data[r0:r1, c0:c1]), resolution=res,
                         origin=(_short(float(ox)), _short(float(oy)), origin[2]), source=grid.source)


def well_capacity(grid: OccupancyGrid, feats, params: GeneratorParams = GeneratorParams(), *, cap: int = 6) -> int:
    """How many wells the cast may have on this map: a greedy packing of the well places
    (``feats.well_cells``, plain and narrow) at the wells' spacing, at most ``cap``."""
    cells = np.concatenate([feats.well_cells["plain"], feats.well_cells["narrow"]])
    if len(cells) == 0:
        return 0
    xs, ys = grid.cell_to_world(cells[:, 0], cells[:, 1])
    pts = np.stack([np.atleast_1d(xs), np.atleast_1d(ys)], axis=1)
    need = params.well_well_passage + 2 * params.well_radius
    chosen: list = []
    for p in pts[np.lexsort((pts[:, 1], pts[:, 0]))]:
        if all((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 >= need * need for q in chosen):
            chosen.append(p)
            if len(chosen) >= 2 * cap:
                break
    return min(cap, len(chosen))


def generate_map_world(map_yaml, seed: int, out_dir, *, region: str | tuple | None = None, hard: bool = False,
                       params: MapGenParams = MapGenParams(), accept=None) -> MapWorld:
    """Write a valid, solvable world on the map ``map_yaml`` for ``seed`` into ``out_dir``.

    ``region``: ``"x0,y0,x1,y1"`` or a tuple (metres, map frame) to crop the map to. Raises
    WorldError (bad input: the map, the region, the seed, a map with no free region the story
    fits in) before anything is written, and GenerationError when no placement passed within
    ``params.placement_tries``. ``accept``: as for ``generate_world`` (a last check of each world
    before it is written; ``mission world generate --map`` passes the reachability check).
    """
    check_seed(seed)
    box = parse_region(region) if isinstance(region, str) else region
    grid = crop_grid(load_map(map_yaml), box, text=region if isinstance(region, str) else None, params=params)
    gp = replace(params.generator, candidate_tries=params.hard.plain_tries)
    space0 = robot_space(grid, clearance=gp.robot_clearance)
    labels, n = components(space0)
    if n == 0:
        raise WorldError(f"--map {map_yaml}: no free space the robot (radius {gp.robot_clearance - 0.05:g} m plus "
                         f"5 cm) fits in" + (" inside --region" if box is not None else ""))
    sizes = np.bincount(labels.ravel())[1:]
    comp = labels == int(np.argmax(sizes)) + 1
    space = comp  # only the start's piece: nothing is placed in rooms the robot cannot reach
    area = reachable_area(grid, comp, gp)
    if area < params.min_area:
        raise WorldError(f"--map {map_yaml}: the largest free region the robot can reach is {area:.1f} m^2"
                         f"{' in --region' if box is not None else ''}, expected at least {params.min_area:g} m^2")
    budget = params.budget.budget(area)
    hp = params.hard if hard else replace(params.hard, fraction=params.plain_fraction)
    fld = WallField.from_grid(grid)
    feats = map_features(grid, fld, comp, hp, gp)
    max_wells = well_capacity(grid, feats, gp)
    if max_wells == 0:
        raise WorldError(f"--map {map_yaml}: no room for a well (a floor spot {hp.narrow_passage[0]:g} m from every "
                         f"wall) in the free region the robot can reach" + (" inside --region" if box is not None else ""))
    out_dir = Path(out_dir)
    rng = np.random.default_rng(int(seed))
    stem = Path(str(map_yaml)).stem
    name = f"{stem}-{seed}"
    where = "" if box is None else f", region {','.join(f'{v:g}' for v in box)}"
    comment = (f"generated by sim.generator.maps from {Path(str(map_yaml)).name} (seed {seed}{where}"
               f"{', --hard' if hard else ''}); do not edit")
    last_error = "could not place every object"
    for _ in range(params.placement_tries):
        cast = random_cast(rng, max_wells=max_wells)
        scene = try_place(rng, grid, fld, cast, gp, None, hard=hp, feats=feats, space=space, start_cells=comp)
        if scene is None:
            last_error = "could not place every object"
            continue
        path, last_error = realise(rng, scene, cast, fld, out_dir, name=name, comment=comment, time_budget=budget,
                                   area=area, accept=accept)
        if path is not None:
            return MapWorld(path, area, budget, hard_kinds(path))
    raise GenerationError(f"{map_yaml} seed {seed}: no valid world after {params.placement_tries} placements "
                          f"({last_error})")
