"""The fields of a world file (format 1, WORLD_FORMAT.md) as one table, and what it drives.

``WORLD`` is the table: every key of a world file with its type, range, default, whether it is
required, a title and a description. The same table drives

- the loader's structural checks (``check``, used by :mod:`sim.world_file`): unknown and missing
  keys, types, ranges, choices, patterns, each failing with the one-line message the CLI prints
  (``<file>: rings[2].colour: expected one of ...``), and
- the JSON Schema of world files (:func:`world_schema`, ``mission world schema``), for editors (the
  YAML language server shows the titles and descriptions, completes keys and flags mistakes).

A JSON Schema cannot say everything the validator checks. Left to the validator alone
(:func:`sim.world_file.validate_world` and the map loaders):

- anything that needs the map: points in free space, a wall within reach, passages, overlaps,
  the robot's room at its start; the map file itself (it is another file) and a PNG poster's file;
  an inline grid's rows of equal length;
- rules across items: unique names, *at most* one Gargamel (the schema says "at least one": draft-07
  has no ``maxContains``), ``approves`` naming women of ``people``;
- finite numbers (JSON has no NaN or infinity, YAML has: ``.nan`` passes a ``minimum``);
- a face index written as a float (``12.0`` is an integer to JSON Schema, not to the loader);
- a trailing newline after a name: JSON Schema's ``$`` (ECMA 262) refuses it, but the Python
  ``jsonschema`` package's (``re.search``) lets it through.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from robot_api.messages import COLOURS, HAIR_COLOURS, HAIR_LENGTHS
from sim.world import N_FACES, WorldError

FORMAT_VERSION = 1
NAME_PATTERN = r"[a-z0-9_-]+"
SCHEMA_DIALECT = "http://json-schema.org/draft-07/schema#"  # what editors' YAML language server supports

MISSING = object()


# ---------------------------------------------------------------------------------------------
# error lines


class Ctx:
    """Where a check is: the world file (named in every error line) and its directory."""

    def __init__(self, file: str, base_dir: Path | None = None):
        self.file = file
        self.base_dir = base_dir if base_dir is not None else Path(file).parent

    def fail(self, key: str, what: str) -> WorldError:
        return WorldError(f"{self.file}: {key}: {what}" if key else f"{self.file}: {what}")


def type_name(v) -> str:
    if v is None:
        return "nothing"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "a mapping"}.get(type(v), type(v).__name__)


def show(v, limit: int = 60) -> str:
    """A value as an error line shows it: its repr, cut to about ``limit`` characters."""
    try:
        text = repr(v)
    except (ValueError, RecursionError):  # an integer with more digits than Python prints, ...
        text = f"{type_name(v)} of {v.bit_length()} bits" if isinstance(v, int) else type_name(v)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def show_key(k) -> str:
    """A mapping key as a key path shows it: plain when it is a plain name, else its repr."""
    return k if isinstance(k, str) and k.isprintable() and k.strip() == k and k and ": " not in k else show(k)


# ---------------------------------------------------------------------------------------------
# value types: each checks a value (returning it converted) and writes its JSON Schema


class Type:
    def check(self, ctx: Ctx, v, key: str):
        raise NotImplementedError

    def schema(self) -> dict:
        raise NotImplementedError


@dataclass(frozen=True)
class Number(Type):
    """A finite number (an integer or a float, not a boolean), optionally bounded."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False

    def check(self, ctx, v, key) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ctx.fail(key, f"expected a number, got {type_name(v)} {show(v)}")
        try:
            v = float(v)
        except OverflowError:  # an integer too large for a float
            raise ctx.fail(key, "expected a finite number, got a huge integer") from None
        if not math.isfinite(v):
            raise ctx.fail(key, f"expected a finite number, got {show(v)}")
        lo, hi = self.lo, self.hi
        if lo is not None and (v < lo or (self.lo_open and v == lo)):
            raise ctx.fail(key, f"expected a number {'>' if self.lo_open else '>='} {lo:g}, got {v:g}")
        if hi is not None and v > hi:
            raise ctx.fail(key, f"expected a number <= {hi:g}, got {v:g}")
        return v

    def schema(self):
        out: dict[str, Any] = {"type": "number"}
        if self.lo is not None:
            out["exclusiveMinimum" if self.lo_open else "minimum"] = self.lo
        if self.hi is not None:
            out["maximum"] = self.hi
        return out


@dataclass(frozen=True)
class Index(Type):
    """An integer index 0..n-1 (not a boolean, not a float)."""

    n: int
    what: str = "face index"

    def check(self, ctx, v, key) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ctx.fail(key, f"expected an integer {self.what} 0..{self.n - 1}, got {type_name(v)} {show(v)}")
        if not 0 <= v < self.n:
            raise ctx.fail(key, f"expected a {self.what} 0..{self.n - 1}, got {show(v)}")
        return v

    def schema(self):
        return {"type": "integer", "minimum": 0, "maximum": self.n - 1}


@dataclass(frozen=True)
class Const(Type):
    value: Any

    def check(self, ctx, v, key):
        if isinstance(v, bool) or v != self.value:
            raise ctx.fail(key, f"expected {self.value}, got {show(v)}")
        return v

    def schema(self):
        return {"const": self.value}


@dataclass(frozen=True)
class Text(Type):
    """A string; with ``pattern`` (a Python/ECMA regular expression, matched whole) a constrained one."""

    pattern: str | None = None
    what: str = ""  # "expected <what>, got ..." when the pattern does not match
    schema_pattern: str | None = None  # the schema's pattern where the loader parses the text itself

    def check(self, ctx, v, key) -> str:
        if not isinstance(v, str):
            raise ctx.fail(key, f"expected a string, got {type_name(v)} {show(v)}")
        if self.pattern is not None and not re.fullmatch(self.pattern, v):
            raise ctx.fail(key, f"expected {self.what}, got {show(v)}")
        return v

    def schema(self):
        out = {"type": "string"}
        pattern = self.pattern if self.schema_pattern is None else self.schema_pattern
        if pattern is not None:
            out["pattern"] = f"^(?:{pattern})$"
        return out


@dataclass(frozen=True)
class Choice(Type):
    choices: tuple[str, ...]

    def check(self, ctx, v, key) -> str:
        if not isinstance(v, str) or v not in self.choices:
            raise ctx.fail(key, f"expected one of {', '.join(self.choices)}, got {show(v)}")
        return v

    def schema(self):
        return {"type": "string", "enum": list(self.choices)}


@dataclass(frozen=True)
class Boolean(Type):
    def check(self, ctx, v, key) -> bool:
        if not isinstance(v, bool):
            raise ctx.fail(key, f"expected true or false, got {type_name(v)} {show(v)}")
        return v

    def schema(self):
        return {"type": "boolean"}


@dataclass(frozen=True)
class ListOf(Type):
    """A list of ``item``; ``nullable``: an empty key (``rings:``) is an empty list."""

    item: Type
    nullable: bool = False
    noun: str = "a list"
    contains: dict | None = None  # schema only: an item every valid list has (validate_world checks it)

    def check(self, ctx, v, key) -> tuple:
        if v is None and self.nullable:
            return ()
        if not isinstance(v, list):
            raise ctx.fail(key, f"expected {self.noun}, got {type_name(v)}")
        return tuple(self.item.check(ctx, x, f"{key}[{i}]") for i, x in enumerate(v))

    def schema(self):
        out: dict[str, Any] = {"type": ["array", "null"] if self.nullable and not self.contains else "array",
                               "items": self.item.schema()}
        if self.contains:
            out["contains"] = self.contains
        return out


@dataclass(frozen=True)
class Triple(Type):
    """A list of exactly three numbers, such as a map origin ``[x, y, yaw]``."""

    what: str = "[x, y, yaw]"

    def check(self, ctx, v, key) -> tuple[float, float, float]:
        if not (isinstance(v, list) and len(v) == 3):
            raise ctx.fail(key, f"expected {self.what}, got {show(v)}")
        return tuple(Number().check(ctx, o, f"{key}[{i}]") for i, o in enumerate(v))

    def schema(self):
        return {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}


@dataclass(frozen=True)
class Field:
    """One key of a mapping.

    ``required``: True, False, or the set of variants (``role`` values) for which it is required;
    ``variants``: the variants that may have it (None: all); ``default``: the value when absent
    (checked like a given one); ``build``: ``(ctx, value, key) -> value`` run right after the check
    (load a map, ...)."""

    name: str
    type: Type
    title: str
    doc: str = ""
    required: bool | frozenset = False
    default: Any = MISSING
    variants: frozenset | None = None
    build: Callable | None = None

    def required_for(self, variant) -> bool:
        return self.required is True or (isinstance(self.required, frozenset) and variant in self.required)

    def allowed_for(self, variant) -> bool:
        return self.variants is None or variant in self.variants

    def schema(self) -> dict:
        out = {"title": self.title}
        if self.doc:
            out["description"] = self.doc
        out.update({k: v for k, v in self.type.schema().items() if k not in out})
        if self.default is not MISSING:
            out["default"] = self.default
        return out


@dataclass(frozen=True)
class Record(Type):
    """A mapping with the keys ``fields``, checked in table order.

    ``discriminator``: the field whose value (checked first) picks the variant, and with it which
    keys are allowed and required; ``exactly_one``: ``(names, what)``, groups of keys of which
    exactly one must be given (checked on reaching the group's first field); ``build``: ``(ctx,
    values, key) -> value`` from the checked values (absent optional keys without a default are
    absent from ``values``)."""

    fields: tuple[Field, ...]
    title: str = ""
    doc: str = ""
    discriminator: str | None = None
    exactly_one: tuple[tuple[tuple[str, ...], str], ...] = ()
    build: Callable | None = None

    def field(self, name: str) -> Field:
        return next(f for f in self.fields if f.name == name)

    def check(self, ctx, v, key):
        if not isinstance(v, dict):
            raise ctx.fail(key, f"expected a mapping, got {type_name(v)}")
        pre = f"{key}." if key else ""
        variant = None
        if self.discriminator is not None:
            d = self.field(self.discriminator)
            variant = d.type.check(ctx, v.get(d.name, d.default), f"{pre}{d.name}")
        allowed = {f.name for f in self.fields if f.allowed_for(variant)}
        for k in v:
            if not isinstance(k, str) or k not in allowed:
                raise ctx.fail(f"{pre}{show_key(k)}", f"unknown key (expected one of: {', '.join(sorted(allowed))})")
        for k in sorted(f.name for f in self.fields if f.allowed_for(variant) and f.required_for(variant)):
            if k not in v:
                raise ctx.fail(f"{pre}{k}", "missing required key")
        groups = {names[0]: (names, what) for names, what in self.exactly_one}
        values = {}
        for f in self.fields:
            if f.name in groups:
                names, what = groups[f.name]
                given = [n for n in names if n in v]
                if len(given) != 1:
                    got = "neither" if not given else "both" if len(names) == 2 else ", ".join(given)
                    raise ctx.fail(names[0], f"expected exactly one of {what}, got {got}")
            if f.name in v:
                value = v[f.name]
            elif f.default is not MISSING and f.allowed_for(variant):
                value = f.default
            else:
                continue
            k = f"{pre}{f.name}"
            value = f.type.check(ctx, value, k)
            values[f.name] = f.build(ctx, value, k) if f.build else value
        return self.build(ctx, values, key) if self.build else values

    def schema(self):
        out: dict[str, Any] = {"type": "object"}
        if self.title:
            out["title"] = self.title
        if self.doc:
            out["description"] = self.doc
        out["properties"] = {f.name: f.schema() for f in self.fields}
        required = [f.name for f in self.fields if f.required is True]
        if required:
            out["required"] = required
        out["additionalProperties"] = False
        conditions = []
        if self.discriminator is not None:
            d = self.field(self.discriminator)
            for value in d.type.choices:
                when: dict[str, Any] = {"properties": {d.name: {"const": value}}}
                if value != d.default:
                    when["required"] = [d.name]
                then: dict[str, Any] = {}
                req = [f.name for f in self.fields if f.required is not True and f.required_for(value)]
                if req:
                    then["required"] = req
                banned = [f.name for f in self.fields if not f.allowed_for(value)]
                if banned:
                    then["properties"] = {n: False for n in banned}
                conditions.append({"if": when, "then": then})
        for names, _ in self.exactly_one:
            conditions.append({"oneOf": [{"required": [n]} for n in names]})
        if conditions:
            out["allOf"] = conditions
        return out


@dataclass(frozen=True)
class PosterImage(Type):
    """``nonface:<0..99>``, ``ring:<colour>``, or a path to a PNG (relative to the world file)."""

    def check(self, ctx, v, key) -> str:
        from navigation.grid import decode_image_bytes

        s = Text().check(ctx, v, key)
        if s.startswith("nonface:"):
            idx = s.split(":", 1)[1]
            if not re.fullmatch(r"[0-9]{1,9}", idx) or not 0 <= int(idx) < N_FACES:
                raise ctx.fail(key, f"expected nonface:<0..{N_FACES - 1}>, got {show(s)}")
            return f"nonface:{int(idx)}"
        if s.startswith("ring:"):
            colour = s.split(":", 1)[1]
            if colour not in COLOURS:
                raise ctx.fail(key, f"expected ring:<colour> with a colour of {', '.join(COLOURS)}, got {show(s)}")
            return s
        p = Path(s)
        if not p.is_absolute():
            p = ctx.base_dir / p
        if p.suffix.lower() != ".png":
            raise ctx.fail(key, f"expected nonface:<i>, ring:<colour> or a path to a PNG, got {show(s)}")
        try:
            found = p.is_file()
        except OSError as exc:  # a name too long, ...
            raise ctx.fail(key, f"cannot read poster image {show(str(p))} ({exc.strerror})") from None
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

    def schema(self):
        assert N_FACES == 100, "the nonface pattern below spells out 0..99"
        return {"type": "string", "anyOf": [
            {"pattern": r"^nonface:(?:0{0,8}[0-9]|0{0,7}[1-9][0-9])$", "description": "a non-face picture 0..99"},
            {"pattern": f"^ring:(?:{'|'.join(COLOURS)})$", "description": "a flat picture of a ring"},
            {"pattern": r"^(?!nonface:|ring:).*[^/]\.[pP][nN][gG]/*$",
             "description": "a PNG file, relative to the world file"},
        ]}


# ---------------------------------------------------------------------------------------------
# the table

#: rows of an inline grid for the schema, as the loader reads them (``str.splitlines``, blank lines
#: before and after dropped): lines of '#', '.' and '?' (the loader names the row and column of a bad
#: cell; rows of equal length: the loader only)
_LINE_BREAK = r"(?:\r\n|[\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029])"
GRID_ROWS_PATTERN = rf"(?:\s*{_LINE_BREAK})?[#.?]+(?:{_LINE_BREAK}[#.?]+)*(?:{_LINE_BREAK}\s*)?"


def _point(ctx, v, key):
    return (v["x"], v["y"])


def _pose(ctx, v, key):
    return (v["x"], v["y"], v["yaw"])


def _pair(a: str, b: str):
    return lambda ctx, v, key: (v[a], v[b])


POINT = Record((
    Field("x", Number(), "x", "metres east in the map frame", required=True),
    Field("y", Number(), "y", "metres north in the map frame", required=True),
), build=_point)

POSE = Record((
    Field("x", Number(), "x", "metres east in the map frame", required=True),
    Field("y", Number(), "y", "metres north in the map frame", required=True),
    Field("yaw", Number(), "yaw", "radians, counter-clockwise from east", default=0.0),
), build=_pose)

HAIR = Record((
    Field("length", Choice(HAIR_LENGTHS), "hair length", required=True),
    Field("colour", Choice(HAIR_COLOURS), "hair colour", required=True),
), build=_pair("length", "colour"))

PREFERS = Record((
    Field("hair_length", Choice(HAIR_LENGTHS), "preferred hair length", required=True),
    Field("hair_colour", Choice(HAIR_COLOURS), "preferred hair colour", required=True),
), build=_pair("hair_length", "hair_colour"))

GARGAMEL, WOMAN = frozenset({"gargamel"}), frozenset({"woman"})

PERSON = Record((
    Field("name", Text(NAME_PATTERN, "a name of a-z, 0-9, '_' or '-'"), "name",
          "unique among people; a-z, 0-9, '_' or '-'", required=True),
    Field("face", Index(N_FACES), "face", f"index into skimage.data.lfw_subset() faces (0..{N_FACES - 1})",
          required=True),
    Field("at", POINT, "where", "a point near a wall (within 1 m): the face snaps onto the nearest wall, "
          "looking into free space", required=True),
    Field("height", Number(lo=0.2, hi=1.5), "height", "metres: the face's centre above the floor", default=0.35),
    Field("role", Choice(("gargamel", "woman")), "role", "exactly one person has role gargamel", default="woman"),
    Field("hair", HAIR, "hair", "what the robot's gallery says of this person's hair (required for a woman)",
          required=WOMAN),
    Field("prefers", PREFERS, "Gargamel's preference", "the hair he wants (gargamel only)", required=GARGAMEL,
          variants=GARGAMEL),
    Field("approves", ListOf(Text(), noun="a list of names"), "whom Gargamel says yes to",
          "names of women in people (gargamel only); absent: every woman who matches his preference",
          variants=GARGAMEL),
    Field("favourite_colour", Choice(COLOURS), "favourite colour", "her ring and well colour (woman only)",
          required=WOMAN, variants=WOMAN),
    Field("will_marry", Boolean(), "will marry", "whether she says yes (woman only)", required=WOMAN,
          variants=WOMAN),
), title="person", doc="a face on a wall, and an entry of the robot's gallery", discriminator="role")

RING = Record((
    Field("colour", Choice(COLOURS), "colour", required=True),
    Field("at", POINT, "where", "a point within 1 m of a wall: the ring hangs on the nearest wall", required=True),
    Field("height", Number(lo=0.15, hi=0.8), "height", "metres above the floor", default=0.4),
), title="ring", doc="a ring hung near the nearest wall, to be picked by the arm")

CYLINDER = Record((
    Field("colour", Choice(COLOURS), "colour", required=True),
    Field("at", POINT, "where", "the centre, in free space, leaving passages of at least 0.5 m", required=True),
    Field("radius", Number(lo=0.05, hi=0.5), "radius", "metres", default=0.12),
    Field("height", Number(lo=0.1, hi=1.5), "height", "metres", default=0.4),
), title="cylinder", doc="a wishing well on the floor")

POSTER = Record((
    Field("image", PosterImage(), "image", "nonface:<0..99> (lfw_subset's non-faces), ring:<colour> (a flat "
          "picture of a ring), or a path to a PNG relative to the world file", required=True),
    Field("at", POINT, "where", "a point within 1 m of a wall: the poster snaps onto the nearest wall",
          required=True),
    Field("height", Number(lo=0.15, hi=1.5), "height", "metres: the picture's centre above the floor",
          default=0.35),
), title="poster", doc="a decoy picture on a wall")


def _build_grid(ctx, v, key):
    from navigation.grid import MapError, OccupancyGrid

    try:
        return OccupancyGrid.from_rows(v["rows"], resolution=v["resolution"], origin=v["origin"],
                                       source=f"{ctx.file}: {key}.rows")
    except MapError as exc:
        raise WorldError(str(exc)) from None


def _load_map(ctx, v, key):
    from navigation.grid import MapError, OccupancyGrid

    path = Path(v)
    if not path.is_absolute():
        path = ctx.base_dir / path
    try:
        return OccupancyGrid.from_map_server(path)
    except MapError as exc:  # name the world file and its key too, then the map's own
        raise ctx.fail(key, str(exc)) from None


GRID = Record((
    Field("resolution", Number(lo=0.0, lo_open=True), "resolution", "metres per cell", required=True),
    Field("origin", Triple(), "origin", "[x, y, yaw] of the lower-left cell (metres, radians), as in map_server",
          required=True),
    Field("rows", Text(schema_pattern=GRID_ROWS_PATTERN), "rows", "one line per row of cells, the first line the largest y: '#' wall, '.' free, "
          "'?' unknown; every row as long as the first", required=True),
), title="inline grid", doc="the map as text rows, instead of map", build=_build_grid)

ROBOT = Record((
    Field("start", POSE, "start pose", "the true start pose", required=True),
    Field("initial_guess", POSE, "initial guess", "the pose the robot is told; default: the start pose"),
))

WORLD = Record((
    Field("format", Const(FORMAT_VERSION), "format version", f"the world file format: {FORMAT_VERSION}",
          required=True),
    Field("name", Text(), "name", "free text", required=True),
    Field("map", Text(), "map", "a ROS map_server YAML (image, resolution, origin, negate, occupied_thresh, "
          "free_thresh), relative to this file; exactly one of map and grid", build=_load_map),
    Field("grid", GRID, "inline grid", "the map as text rows; exactly one of map and grid"),
    Field("wall_height", Number(lo=0.0, lo_open=True, hi=10.0), "wall height", "metres", default=0.5),
    Field("time_budget", Number(lo=0.0, lo_open=True), "time budget",
          "simulated seconds for the whole mission; worlds generated on maps (and --hard arenas) get "
          "max(900, ceil(11.6 * A / 10) * 10) for A m^2 of reachable free area (155 m^2: 1800 s)", default=900),
    Field("robot", ROBOT, "robot", required=True),
    Field("people", ListOf(PERSON, nullable=True, contains={
        "type": "object", "properties": {"role": {"const": "gargamel"}}, "required": ["role"]}),
        "people", "faces on walls, and the robot's gallery of known people; exactly one has role gargamel",
        required=True),
    Field("rings", ListOf(RING, nullable=True), "rings", "hung near the nearest wall, to be picked by the arm"),
    Field("cylinders", ListOf(CYLINDER, nullable=True), "cylinders", "wishing wells on the floor"),
    Field("posters", ListOf(POSTER, nullable=True), "posters", "decoys on walls"),
), title=f"World file, format {FORMAT_VERSION}",
    doc="A world for the mission executive (WORLD_FORMAT.md). Units: metres, radians; frame: the map "
        "frame (x east, y north, z up, REP 103). Paths are relative to the world file.",
    exactly_one=((("map", "grid"), "'map' (a map_server YAML) or 'grid' (an inline grid)"),))



def world_schema() -> dict:
    """The JSON Schema (draft-07) of world files, from the same table the loader checks with."""
    return {"$schema": SCHEMA_DIALECT, **WORLD.schema()}
