"""The last step of generation, shared by the arena (``generate_world``) and maps
(``generate_map_world``): a placed scene assembled into a world, checked, written and loaded back
(``realise``); the reachable free area the time budget comes from (``reachable_area``); the
header that names the area, the budget and the hard placements (``hard_header``, read back by
``hard_kinds``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.generator.params import GeneratorParams
from sim.generator.placement import assemble, placement_kinds
from sim.generator.writing import world_yaml, write_world_files
from sim.solvability import check_story
from sim.world import World, WorldError
from sim.world_file import load_world, validate_world


class GenerationError(RuntimeError):
    """No valid world could be made within the try budget (a bug or impossible parameters)."""


def check_seed(seed) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        # WorldError: the CLI prints it as one line and exits 2
        raise WorldError(f"--seed {seed!r}: expected a non-negative integer")


def reachable_area(grid, comp: np.ndarray, params: GeneratorParams = GeneratorParams()) -> float:
    """The reachable free area (m^2): free cells within the robot's clearance of the robot space
    ``comp`` it can reach (the floor its body can cover). The time budget comes from it."""
    from sim.generator.placement import distance_to

    if not comp.any():
        return 0.0
    d = distance_to(comp, grid.resolution)
    cells = grid.free & (d <= params.robot_clearance + grid.resolution / 2)
    return float(cells.sum()) * grid.resolution ** 2


def hard_header(kinds: dict[str, str], area: float, budget: int) -> str:
    """The header lines of a world with hard placements: the area and budget, then the hard
    placements as ``key kind`` pairs (``hard_kinds`` reads them back)."""
    hard = [f"{k} {v}" for k, v in kinds.items() if v != "plain"]
    lines = [f"reachable free area {area:.1f} m^2 -> time_budget {budget} s "
             f"(max(900, ceil(11.6 * area / 10) * 10), sim.generator.params.BudgetRule)",
             f"hard placements ({len(hard)} of {len(kinds)} objects):"]
    for i in range(0, len(hard), 6):
        lines.append("  " + ", ".join(hard[i:i + 6]))
    return "\n".join(lines)


def hard_kinds(world_yaml_path) -> dict[str, str]:
    """The hard placements named in a generated world's header: key -> kind (``people[2]``:
    ``pillar``, ...); empty for a plain world."""
    out = {}
    inside = False
    for line in Path(world_yaml_path).read_text().splitlines():
        if not line.startswith("#"):
            break
        text = line[1:].strip()
        if text.startswith("hard placements"):
            inside = True
            continue
        if inside and text:
            for part in text.split(","):
                key, _, kind = part.strip().partition(" ")
                out[key] = kind
    return out


def realise(rng, scene, cast, fld, out_dir: Path, *, name: str, comment: str, time_budget: int,
            area: float | None = None, accept=None):
    """Assemble a placed scene into a world, check it (validity, story), write it, load it back
    and check again: ``(path, None)``, or ``(None, why not)`` for the caller to try again. With
    ``area`` the header names the area, the budget and the hard placements. ``accept``: a last
    check of the world before it is written, ``accept(world) -> None`` or why not (``mission``
    passes ``mission.reachability.story_reachable``, which sim may not import); a world it
    accepts is written as without it, byte for byte."""
    grid = scene.grid
    people, rings, cylinders, posters, guess = assemble(rng, scene, cast, fld)
    world = World(path=str(out_dir / "world.yaml"), name=name, grid=grid, wall_height=0.5,
                  time_budget=float(time_budget), start=scene.start, initial_guess=guess, people=tuple(people),
                  rings=tuple(rings), cylinders=tuple(cylinders), posters=tuple(posters))
    try:
        validate_world(world)
    except WorldError as exc:
        return None, str(exc)
    if not check_story(world).solvable:  # cannot happen by construction; checked anyway
        return None, "story has no solution"
    if accept is not None:
        why = accept(world)
        if why is not None:
            return None, why
    if area is not None:
        comment += "\n" + hard_header(placement_kinds(scene, people, rings, cylinders, posters), area, time_budget)
    text = world_yaml(name=name, comment=comment, time_budget=time_budget, start=scene.start, guess=guess,
                      people=people, rings=rings, cylinders=cylinders, posters=posters)
    path = write_world_files(out_dir, grid, text)
    try:
        loaded = load_world(path)
    except WorldError as exc:
        return None, str(exc)
    if not check_story(loaded).solvable or not np.array_equal(loaded.grid.data, grid.data):
        return None, "the written world differs from the generated one"
    return path, None

