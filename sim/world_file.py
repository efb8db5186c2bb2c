"""World files, format version 1 (see WORLD_FORMAT.md): reading and validation.

``load_world(path)`` returns a :class:`sim.world.World` or raises :class:`sim.world.WorldError`
whose message is one line: the file, the key path (``rings[2].colour``) and what was expected. The
CLI prints that line and exits with status 2. ``validate_world`` checks the validity rules on a
world in memory too (the generator's worlds before they are written).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from navigation.grid import special_file
from robot_api.platform import ROBOT_RADIUS
from sim.world import Cylinder, Person, Poster, Ring, World, WorldError, object_footprints
from sim.world_spec import FORMAT_VERSION, WORLD, Ctx, show

__all__ = ["FORMAT_VERSION", "WorldError", "load_world", "parse_world", "validate_world"]

WALL_REACH = 1.0  # a wall must be within this of each face, ring and poster
MIN_PASSAGE = 0.5  # cylinders leave at least this much room to walls and to each other


# ---------------------------------------------------------------------------------------------
# loading: the structure of a world file is the table sim.world_spec.WORLD (it writes the JSON
# Schema of `mission world schema` too); the map-dependent rules are validate_world's, below


def load_world(path: str | os.PathLike) -> World:
    """Load and validate a world file. Raises WorldError (one line) on any problem."""
    import yaml

    path = Path(path)
    ctx = Ctx(str(path))
    if special_file(path):  # /dev/zero, a FIFO: a read would never end
        raise ctx.fail("", "expected a world file, got a device or a pipe")
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ctx.fail("", "world file not found") from None
    except IsADirectoryError:
        raise ctx.fail("", "expected a world file, got a directory") from None
    except (OSError, ValueError) as exc:  # ValueError: undecodable text, a NUL in the path, ...
        raise ctx.fail("", f"cannot read world file ({exc})") from None
    try:
        try:  # libyaml when there is one (7x faster); PyYAML's own parser words its errors better
            doc = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        except yaml.YAMLError as exc:
            if "maximum nesting depth" in str(exc):
                raise RecursionError from None  # PyYAML would only recurse into the same (slowly)
            doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "syntax error"
        if isinstance(exc, yaml.reader.ReaderError):  # a control character, a NUL, ...
            problem = f"unacceptable character #x{exc.character:04x} at position {exc.position}" \
                if isinstance(exc.character, int) else exc.reason
        raise ctx.fail("", f"not valid YAML{where}: {problem}") from None
    except RecursionError:
        raise ctx.fail("", "not valid YAML: nested too deeply") from None
    except ValueError as exc:  # PyYAML's own int(): an integer of more than 4300 digits
        raise ctx.fail("", f"not valid YAML: {show(str(exc), 120)}") from None
    world = parse_world(doc, ctx, base_dir=path.parent)
    validate_world(world, ctx)
    return world


def parse_world(doc, ctx: Ctx, *, base_dir: Path) -> World:
    """A parsed YAML document to a World: every key checked against the table ``WORLD``."""
    ctx.base_dir = base_dir
    v = WORLD.check(ctx, doc, "")
    robot = v["robot"]
    grid = v["map"] if "map" in v else v["grid"]
    return World(path=ctx.file, name=v["name"], grid=grid, wall_height=v["wall_height"],
                 time_budget=v["time_budget"], start=robot["start"],
                 initial_guess=robot.get("initial_guess", robot["start"]),
                 people=tuple(Person(**p) for p in v["people"]),
                 rings=tuple(Ring(**r) for r in v.get("rings", ())),
                 cylinders=tuple(Cylinder(**c) for c in v.get("cylinders", ())),
                 posters=tuple(Poster(**p) for p in v.get("posters", ())))


# ---------------------------------------------------------------------------------------------
# validation


def validate_world(world: World, ctx: Ctx | None = None) -> None:
    """The validity rules of WORLD_FORMAT.md; raises WorldError naming the first offending key."""
    ctx = ctx or Ctx(world.path)
    grid = world.grid
    names = [p.name for p in world.people]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise ctx.fail(f"people[{i}].name", f"duplicate name {show(n)} (names must be unique)")
    garg = [i for i, p in enumerate(world.people) if p.role == "gargamel"]
    if len(garg) != 1:
        where = f"people[{garg[1]}].role" if len(garg) > 1 else "people"
        raise ctx.fail(where, f"expected exactly one person with role gargamel, found {len(garg)}")
    women = {p.name for p in world.people if p.role == "woman"}
    g = world.people[garg[0]]
    for j, a in enumerate(g.approves or ()):
        if a not in women:
            raise ctx.fail(f"people[{garg[0]}].approves[{j}]", f"expected the name of a woman in people, got {show(a)}")

    xmin, xmax, ymin, ymax = grid.extent()

    def check_free(key: str, x: float, y: float) -> None:
        if not (xmin <= x <= xmax and ymin <= y <= ymax):  # far points: no cell index (no int overflow)
            raise ctx.fail(key, f"expected a point in free space, ({x:g}, {y:g}) is outside the map")
        if not grid.is_free(x, y):
            r, c = grid.world_to_cell(x, y)
            what = "outside the map" if not grid.in_bounds(r, c) else (
                "inside a wall" if grid.occupied[r, c] else "in unknown space")
            raise ctx.fail(key, f"expected a point in free space, ({x:g}, {y:g}) is {what}")

    for key, pose in (("robot.start", world.start), ("robot.initial_guess", world.initial_guess)):
        check_free(key, pose[0], pose[1])
    clear = world.wall_clearance(*world.start[:2])
    if clear < ROBOT_RADIUS:
        raise ctx.fail("robot.start", f"expected room for the robot (radius {ROBOT_RADIUS} m), the nearest wall is {clear:.2f} m away")

    wall_objects = ([(f"people[{i}]", p.at) for i, p in enumerate(world.people)]
                    + [(f"rings[{i}]", r.at) for i, r in enumerate(world.rings)]
                    + [(f"posters[{i}]", p.at) for i, p in enumerate(world.posters)])
    for key, at in wall_objects:
        check_free(f"{key}.at", *at)
        m = world.wall_mount(at)
        if not math.isfinite(m.wall_distance):
            raise ctx.fail(f"{key}.at", f"expected a wall within {WALL_REACH:g} m, the map has no wall")
        if m.wall_distance > WALL_REACH:
            raise ctx.fail(f"{key}.at", f"expected a wall within {WALL_REACH:g} m, the nearest is {m.wall_distance:.2f} m away")
    for i, c in enumerate(world.cylinders):
        key = f"cylinders[{i}].at"
        check_free(key, *c.at)
        d = world.wall_clearance(*c.at) - c.radius
        if d < MIN_PASSAGE:
            raise ctx.fail(key, f"expected at least {MIN_PASSAGE:g} m of passage between the cylinder and the walls, found {max(d, 0):.2f} m")
        dr = math.hypot(c.at[0] - world.start[0], c.at[1] - world.start[1]) - c.radius - ROBOT_RADIUS
        if dr < 0.05:
            raise ctx.fail(key, "expected the cylinder clear of the robot's start pose")
    for i, a in enumerate(world.cylinders):
        for j in range(i):
            b = world.cylinders[j]
            gap = math.hypot(a.at[0] - b.at[0], a.at[1] - b.at[1]) - a.radius - b.radius
            if gap < MIN_PASSAGE:
                raise ctx.fail(f"cylinders[{i}].at", f"expected at least {MIN_PASSAGE:g} m of passage to cylinders[{j}], found {max(gap, 0):.2f} m")

    feet = object_footprints(world)
    for i, (ka, xa, ya, ra) in enumerate(feet):
        for kb, xb, yb, rb in feet[:i]:
            if math.hypot(xa - xb, ya - yb) < ra + rb:
                raise ctx.fail(f"{ka}.at", f"overlaps {kb} (objects must not overlap)")
