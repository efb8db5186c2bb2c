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
    __init__.py   generate_world, which ties them together and checks the result; the public API
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.generator.cast import WOMAN_NAMES, random_cast
from sim.generator.layout import Layout, layout_ok, outer_walls, random_layout, rasterise, robot_space, segment
from sim.generator.params import RESOLUTION, GeneratorParams
from sim.generator.placement import assemble, reachable, try_place
from sim.generator.writing import world_yaml, write_world_files
from sim.placement import WallField
from sim.solvability import check_story
from sim.world import World, WorldError
from sim.world_file import load_world, validate_world

__all__ = ["RESOLUTION", "WOMAN_NAMES", "GenerationError", "GeneratorParams", "Layout", "generate_world",
           "layout_ok", "outer_walls", "random_cast", "random_layout", "rasterise", "reachable", "robot_space",
           "segment", "world_yaml", "write_world_files"]


class GenerationError(RuntimeError):
    """No valid world could be made within the try budget (a bug or impossible parameters)."""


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
            scene = try_place(rng, grid, fld, cast, params, layout.rotation)
            if scene is None:
                last_error = "could not place every object"
                continue
            people, rings, cylinders, posters, guess = assemble(rng, scene, cast, fld)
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
