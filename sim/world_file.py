"""World files, format version 1 (see WORLD_FORMAT.md): reading and validation.

``load_world(path)`` returns a :class:`sim.world.World` or raises :class:`sim.world.WorldError`
whose message is one line: the file, the key path (``rings[2].colour``) and what was expected. The
CLI prints that line and exits with status 2. ``validate_world`` checks the validity rules on a
world in memory too (the generator's worlds before they are written).
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from navigation.grid import MapError, OccupancyGrid, decode_image_bytes, special_file
from robot_api.messages import COLOURS, HAIR_COLOURS, HAIR_LENGTHS
from robot_api.platform import ROBOT_RADIUS
from sim.world import N_FACES, Cylinder, Person, Poster, Ring, World, WorldError, object_footprints

FORMAT_VERSION = 1
WALL_REACH = 1.0  # a wall must be within this of each face, ring and poster
MIN_PASSAGE = 0.5  # cylinders leave at least this much room to walls and to each other
NAME_RE = re.compile(r"^[a-z0-9_-]+$")


# ---------------------------------------------------------------------------------------------
# loading


class _Ctx:
    def __init__(self, file: str):
        self.file = file

    def fail(self, key: str, what: str) -> WorldError:
        return WorldError(f"{self.file}: {key}: {what}" if key else f"{self.file}: {what}")


def _type_name(v) -> str:
    if v is None:
        return "nothing"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "a mapping"}.get(type(v), type(v).__name__)


def _show(v, limit: int = 60) -> str:
    """A value as an error line shows it: its repr, cut to about ``limit`` characters."""
    try:
        text = repr(v)
    except (ValueError, RecursionError):  # an integer with more digits than Python prints, ...
        text = f"{_type_name(v)} of {v.bit_length()} bits" if isinstance(v, int) else _type_name(v)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _key(k) -> str:
    """A mapping key as a key path shows it: plain when it is a plain name, else its repr."""
    return k if isinstance(k, str) and k.isprintable() and k.strip() == k and k and ": " not in k else _show(k)


def _mapping(ctx: _Ctx, v, key: str, required: set[str], optional: set[str]) -> dict:
    if not isinstance(v, dict):
        raise ctx.fail(key, f"expected a mapping, got {_type_name(v)}")
    pre = f"{key}." if key else ""
    for k in v:
        if not isinstance(k, str) or (k not in required and k not in optional):
            allowed = ", ".join(sorted(required | optional))
            raise ctx.fail(f"{pre}{_key(k)}", f"unknown key (expected one of: {allowed})")
    for k in sorted(required):
        if k not in v:
            raise ctx.fail(f"{pre}{k}", "missing required key")
    return v


def _num(ctx: _Ctx, v, key: str, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ctx.fail(key, f"expected a number, got {_type_name(v)} {_show(v)}")
    try:
        v = float(v)
    except OverflowError:  # an integer too large for a float
        raise ctx.fail(key, "expected a finite number, got a huge integer") from None
    if not math.isfinite(v):
        raise ctx.fail(key, f"expected a finite number, got {_show(v)}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ctx.fail(key, f"expected a number {'>' if lo_open else '>='} {lo:g}, got {v:g}")
    if hi is not None and v > hi:
        raise ctx.fail(key, f"expected a number <= {hi:g}, got {v:g}")
    return v


def _str(ctx: _Ctx, v, key: str) -> str:
    if not isinstance(v, str):
        raise ctx.fail(key, f"expected a string, got {_type_name(v)} {_show(v)}")
    return v


def _choice(ctx: _Ctx, v, key: str, choices) -> str:
    if not isinstance(v, str) or v not in choices:
        raise ctx.fail(key, f"expected one of {', '.join(choices)}, got {_show(v)}")
    return v


def _point(ctx: _Ctx, v, key: str) -> tuple[float, float]:
    m = _mapping(ctx, v, key, {"x", "y"}, set())
    return (_num(ctx, m["x"], f"{key}.x"), _num(ctx, m["y"], f"{key}.y"))


def _pose(ctx: _Ctx, v, key: str) -> tuple[float, float, float]:
    m = _mapping(ctx, v, key, {"x", "y"}, {"yaw"})
    return (_num(ctx, m["x"], f"{key}.x"), _num(ctx, m["y"], f"{key}.y"), _num(ctx, m.get("yaw", 0.0), f"{key}.yaw"))


def _list(ctx: _Ctx, v, key: str) -> list:
    if v is None:
        return []
    if not isinstance(v, list):
        raise ctx.fail(key, f"expected a list, got {_type_name(v)}")
    return v


def load_world(path: str | os.PathLike) -> World:
    """Load and validate a world file. Raises WorldError (one line) on any problem."""
    import yaml

    path = Path(path)
    ctx = _Ctx(str(path))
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
        raise ctx.fail("", f"not valid YAML: {_show(str(exc), 120)}") from None
    world = parse_world(doc, ctx, base_dir=path.parent)
    validate_world(world, ctx)
    return world


def parse_world(doc, ctx: _Ctx, *, base_dir: Path) -> World:
    top_req = {"format", "name", "robot", "people"}
    top_opt = {"map", "grid", "wall_height", "time_budget", "rings", "cylinders", "posters"}
    doc = _mapping(ctx, doc, "", top_req, top_opt)
    if isinstance(doc["format"], bool) or doc["format"] != FORMAT_VERSION:
        raise ctx.fail("format", f"expected {FORMAT_VERSION}, got {_show(doc['format'])}")
    name = _str(ctx, doc["name"], "name")

    if ("map" in doc) == ("grid" in doc):
        got = "both" if "map" in doc else "neither"
        raise ctx.fail("map", f"expected exactly one of 'map' (a map_server YAML) or 'grid' (an inline grid), got {got}")
    try:
        if "map" in doc:
            map_path = Path(_str(ctx, doc["map"], "map"))
            if not map_path.is_absolute():
                map_path = base_dir / map_path
            try:
                grid = OccupancyGrid.from_map_server(map_path)
            except MapError as exc:  # name the world file and its key too, then the map's own
                raise ctx.fail("map", str(exc)) from None
        else:
            g = _mapping(ctx, doc["grid"], "grid", {"resolution", "origin", "rows"}, set())
            res = _num(ctx, g["resolution"], "grid.resolution", lo=0.0, lo_open=True)
            origin = g["origin"]
            if not (isinstance(origin, list) and len(origin) == 3):
                raise ctx.fail("grid.origin", f"expected [x, y, yaw], got {_show(origin)}")
            origin = tuple(_num(ctx, o, f"grid.origin[{i}]") for i, o in enumerate(origin))
            rows = _str(ctx, g["rows"], "grid.rows")
            grid = OccupancyGrid.from_rows(rows, resolution=res, origin=origin, source=f"{ctx.file}: grid.rows")
    except MapError as exc:
        raise WorldError(str(exc)) from None

    wall_height = _num(ctx, doc.get("wall_height", 0.5), "wall_height", lo=0.0, lo_open=True, hi=10.0)
    time_budget = _num(ctx, doc.get("time_budget", 900), "time_budget", lo=0.0, lo_open=True)

    robot = _mapping(ctx, doc["robot"], "robot", {"start"}, {"initial_guess"})
    start = _pose(ctx, robot["start"], "robot.start")
    guess = _pose(ctx, robot["initial_guess"], "robot.initial_guess") if "initial_guess" in robot else start

    people = tuple(_person(ctx, p, f"people[{i}]") for i, p in enumerate(_list(ctx, doc["people"], "people")))
    rings = []
    for i, r in enumerate(_list(ctx, doc.get("rings"), "rings")):
        k = f"rings[{i}]"
        m = _mapping(ctx, r, k, {"colour", "at"}, {"height"})
        rings.append(Ring(_choice(ctx, m["colour"], f"{k}.colour", COLOURS), _point(ctx, m["at"], f"{k}.at"),
                          _num(ctx, m.get("height", 0.4), f"{k}.height", lo=0.15, hi=0.8)))
    cylinders = []
    for i, c in enumerate(_list(ctx, doc.get("cylinders"), "cylinders")):
        k = f"cylinders[{i}]"
        m = _mapping(ctx, c, k, {"colour", "at"}, {"radius", "height"})
        cylinders.append(Cylinder(_choice(ctx, m["colour"], f"{k}.colour", COLOURS), _point(ctx, m["at"], f"{k}.at"),
                                  _num(ctx, m.get("radius", 0.12), f"{k}.radius", lo=0.05, hi=0.5),
                                  _num(ctx, m.get("height", 0.4), f"{k}.height", lo=0.1, hi=1.5)))
    posters = []
    for i, p in enumerate(_list(ctx, doc.get("posters"), "posters")):
        k = f"posters[{i}]"
        m = _mapping(ctx, p, k, {"image", "at"}, {"height"})
        posters.append(Poster(_poster_image(ctx, m["image"], f"{k}.image", base_dir), _point(ctx, m["at"], f"{k}.at"),
                              _num(ctx, m.get("height", 0.35), f"{k}.height", lo=0.15, hi=1.5)))
    return World(path=ctx.file, name=name, grid=grid, wall_height=wall_height, time_budget=time_budget,
                 start=start, initial_guess=guess, people=people, rings=tuple(rings),
                 cylinders=tuple(cylinders), posters=tuple(posters))


def _person(ctx: _Ctx, v, k: str) -> Person:
    if not isinstance(v, dict):
        raise ctx.fail(k, f"expected a mapping, got {_type_name(v)}")
    role = _choice(ctx, v.get("role", "woman"), f"{k}.role", ("gargamel", "woman"))
    common = {"name", "face", "at"}
    if role == "gargamel":
        m = _mapping(ctx, v, k, common | {"prefers"}, {"height", "role", "approves", "hair"})
    else:
        m = _mapping(ctx, v, k, common | {"hair", "favourite_colour", "will_marry"}, {"height", "role"})
    name = _str(ctx, m["name"], f"{k}.name")
    if not NAME_RE.fullmatch(name):
        raise ctx.fail(f"{k}.name", f"expected a name of a-z, 0-9, '_' or '-', got {_show(name)}")
    face = m["face"]
    if isinstance(face, bool) or not isinstance(face, int):
        raise ctx.fail(f"{k}.face", f"expected an integer face index 0..{N_FACES - 1}, got {_type_name(face)} {_show(face)}")
    if not 0 <= face < N_FACES:
        raise ctx.fail(f"{k}.face", f"expected a face index 0..{N_FACES - 1}, got {_show(face)}")
    at = _point(ctx, m["at"], f"{k}.at")
    height = _num(ctx, m.get("height", 0.35), f"{k}.height", lo=0.2, hi=1.5)
    hair = None
    if "hair" in m:
        h = _mapping(ctx, m["hair"], f"{k}.hair", {"length", "colour"}, set())
        hair = (_choice(ctx, h["length"], f"{k}.hair.length", HAIR_LENGTHS),
                _choice(ctx, h["colour"], f"{k}.hair.colour", HAIR_COLOURS))
    if role == "gargamel":
        pr = _mapping(ctx, m["prefers"], f"{k}.prefers", {"hair_length", "hair_colour"}, set())
        prefers = (_choice(ctx, pr["hair_length"], f"{k}.prefers.hair_length", HAIR_LENGTHS),
                   _choice(ctx, pr["hair_colour"], f"{k}.prefers.hair_colour", HAIR_COLOURS))
        approves = None
        if "approves" in m:
            lst = m["approves"]
            if not isinstance(lst, list):
                raise ctx.fail(f"{k}.approves", f"expected a list of names, got {_type_name(lst)}")
            approves = tuple(_str(ctx, a, f"{k}.approves[{j}]") for j, a in enumerate(lst))
        return Person(name, face, at, height, role, prefers=prefers, approves=approves, hair=hair)
    fav = _choice(ctx, m["favourite_colour"], f"{k}.favourite_colour", COLOURS)
    wm = m["will_marry"]
    if not isinstance(wm, bool):
        raise ctx.fail(f"{k}.will_marry", f"expected true or false, got {_type_name(wm)} {_show(wm)}")
    return Person(name, face, at, height, role, hair=hair, favourite_colour=fav, will_marry=wm)


def _poster_image(ctx: _Ctx, v, key: str, base_dir: Path) -> str:
    s = _str(ctx, v, key)
    if s.startswith("nonface:"):
        idx = s.split(":", 1)[1]
        if not re.fullmatch(r"[0-9]{1,9}", idx) or not 0 <= int(idx) < N_FACES:
            raise ctx.fail(key, f"expected nonface:<0..{N_FACES - 1}>, got {_show(s)}")
        return f"nonface:{int(idx)}"
    if s.startswith("ring:"):
        colour = s.split(":", 1)[1]
        if colour not in COLOURS:
            raise ctx.fail(key, f"expected ring:<colour> with a colour of {', '.join(COLOURS)}, got {_show(s)}")
        return s
    p = Path(s)
    if not p.is_absolute():
        p = base_dir / p
    if p.suffix.lower() != ".png":
        raise ctx.fail(key, f"expected nonface:<i>, ring:<colour> or a path to a PNG, got {_show(s)}")
    try:
        found = p.is_file()
    except OSError as exc:  # a name too long, ...
        raise ctx.fail(key, f"cannot read poster image {_show(str(p))} ({exc.strerror})") from None
    if not found:
        raise ctx.fail(key, f"poster image not found: {p}")
    import cv2

    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ctx.fail(key, f"cannot read poster image {p} ({exc.strerror})") from None
    if decode_image_bytes(raw, cv2.IMREAD_COLOR) is None:
        raise ctx.fail(key, f"not a readable PNG image: {p}")
    return str(p.resolve())


# ---------------------------------------------------------------------------------------------
# validation


def validate_world(world: World, ctx: _Ctx | None = None) -> None:
    """The validity rules of WORLD_FORMAT.md; raises WorldError naming the first offending key."""
    ctx = ctx or _Ctx(world.path)
    grid = world.grid
    names = [p.name for p in world.people]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise ctx.fail(f"people[{i}].name", f"duplicate name {_show(n)} (names must be unique)")
    garg = [i for i, p in enumerate(world.people) if p.role == "gargamel"]
    if len(garg) != 1:
        where = f"people[{garg[1]}].role" if len(garg) > 1 else "people"
        raise ctx.fail(where, f"expected exactly one person with role gargamel, found {len(garg)}")
    women = {p.name for p in world.people if p.role == "woman"}
    g = world.people[garg[0]]
    for j, a in enumerate(g.approves or ()):
        if a not in women:
            raise ctx.fail(f"people[{garg[0]}].approves[{j}]", f"expected the name of a woman in people, got {_show(a)}")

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
