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

The written world is loaded back with :func:`sim.world_file.load_world` and its story checked with
:func:`sim.solvability.check_story`; placement is retried (same generator) until both pass, a bounded
number of times, then :class:`GenerationError` is raised.

The package, one module per step:

    params.py     GeneratorParams: sizes and margins
    layout.py     the arena: walls, rasterisation, free space
    placement.py  where the start, the wall objects and the wells go; reachability
    cast.py       the story: who wants what, the colours of rings and wells, the posters
    writing.py    world.yaml, map.yaml and map.pgm
    realise.py    a placed scene to a checked, written world; the reachable area; the header
    maps.py       generate_map_world: the story on any map_server map (--map, --region)
    __init__.py   generate_world, which ties them together and checks the result; the public API

Hard placements (``HardParams``; ``mission world generate --hard``, and 30 % of the objects on
every map world): faces, rings and posters on pillars and free-standing posts, in corners, at wall
ends and door frames, beside clutter, wells in narrow passages; each still usable by the robot
(a face a reachable pose within 0.9 m and 40 degrees of its normal with line of sight, a ring a
reachable pick pose). The time budget of hard arenas and map worlds comes from the reachable free
area (``BudgetRule``: max(900, ceil(11.6 * m^2 / 10) * 10) s; 155 m^2 -> 1800 s, the arena's
~35 m^2 -> 900 s); plain arenas keep 900 s.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from sim.generator.cast import WOMAN_NAMES, random_cast
from sim.generator.layout import (Layout, add_posts, components, layout_ok, outer_walls, random_layout, rasterise,
                                  robot_space, segment)
from sim.generator.params import RESOLUTION, BudgetRule, GeneratorParams, HardParams
from sim.generator.placement import WALL_KINDS, WELL_KINDS, map_features, reachable, try_place
from sim.generator.maps import generate_map_world
from sim.generator.realise import GenerationError, check_seed, hard_kinds, reachable_area, realise
from sim.generator.writing import world_yaml, write_world_files
from sim.placement import WallField

__all__ = ["RESOLUTION", "WALL_KINDS", "WELL_KINDS", "WOMAN_NAMES", "BudgetRule", "GenerationError",
           "GeneratorParams", "HardParams", "Layout", "generate_map_world", "generate_world", "hard_kinds",
           "layout_ok", "outer_walls", "random_cast", "random_layout", "rasterise", "reachable",
           "reachable_area", "robot_space", "segment", "world_yaml", "write_world_files"]


def generate_world(seed: int, out_dir: Path, params: GeneratorParams = GeneratorParams(), *,
                   hard: HardParams | None = None, accept=None) -> Path:
    """Write a random valid, solvable world for ``seed`` into ``out_dir`` (created if missing).

    Writes ``world.yaml``, ``map.yaml`` and ``map.pgm``; returns the path of ``world.yaml``. The same
    seed gives byte-identical files. Raises GenerationError when no valid world was found within
    the try budget (``params.layout_tries`` layouts x ``params.placement_tries`` placements), and
    WorldError for a negative seed.

    ``hard`` (``mission world generate --hard``): the arena gets free-standing posts (round pillars
    and square posts, ``HardParams.posts``), a share ``hard.fraction`` of the objects goes to hard
    places (faces and rings on posts, in corners, at wall ends and door frames, beside clutter;
    wells in narrow passages; ``HardParams``), and the header names the reachable free area, the
    budget it gives (``BudgetRule``) and every hard placement. Without it the worlds are the
    plain arenas of before, byte for byte.

    ``accept``: ``accept(world) -> None`` or why not, a last check of each world before it is
    written (``realise``); a rejected one is drawn again. ``mission world generate`` passes
    ``mission.reachability.story_reachable`` (every solution needs nothing the robot cannot
    reach), which this package may not import. Worlds it accepts are the same bytes as without.
    """
    check_seed(seed)
    out_dir = Path(out_dir)
    rng = np.random.default_rng(int(seed))
    last_error = "no layout passed the free-space checks"
    if hard is not None:
        params = replace(params, candidate_tries=hard.plain_tries)
    for _ in range(params.layout_tries):
        layout = random_layout(rng, params)
        if hard is not None:
            layout = add_posts(rng, layout, hard)
        grid = rasterise(layout, params)
        if not layout_ok(grid, params):
            continue
        fld = WallField.from_grid(grid)
        feats = space = None
        budget, area = 900, None
        if hard is not None:
            space = robot_space(grid, clearance=params.robot_clearance)
            feats = map_features(grid, fld, space, hard, params)
            area = reachable_area(grid, space, params)
            budget = BudgetRule().budget(area)
        for _ in range(params.placement_tries):
            cast = random_cast(rng)
            scene = try_place(rng, grid, fld, cast, params, layout.rotation, hard=hard, feats=feats, space=space)
            if scene is None:
                last_error = "could not place every object"
                continue
            if hard is None:
                comment = f"generated by sim.generator (seed {seed}, layout {layout.kind}); do not edit"
            else:
                comment = (f"generated by sim.generator --hard (seed {seed}, layout {layout.kind}, "
                           f"{len(layout.posts)} posts); do not edit")
            path, last_error = realise(rng, scene, cast, fld, out_dir, name=f"generated-{seed}", comment=comment,
                                       time_budget=budget, area=area, accept=accept)
            if path is not None:
                return path
    raise GenerationError(f"seed {seed}: no valid world after {params.layout_tries} layouts ({last_error})")
