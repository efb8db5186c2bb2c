"""Draw the hand-made example arenas in worlds/ and write their world files.

    python worlds/make_worlds.py            # (re)write worlds/<name>/world.yaml for every arena
    python worlds/make_worlds.py --check    # only draw and check, write nothing

Each arena is drawn with numpy as a free-space shape (rectangles, polygons, discs) whose walls are
the free space dilated by a few cells; free-standing walls and pillars are drawn on top. The grid
goes inline into world.yaml (format 1, '#' wall, '.' free, '?' unknown outside). Object positions
are hand-picked points about 0.2 m in front of a wall; the script loads every written world back,
validates it, checks that its story has a solution, and also checks the comfort margins the world
generator keeps (straight wall behind each wall object, spacing between faces and between rings,
room around the wells, every approach spot reachable from the start). Any failure exits 1.

These layouts are meant to look unlike those of sim/generator/ (a rectangle with spurs, a room or a
corridor wall): an L-shaped hall, a corridor with rooms off it, a pillared hall with a partition,
a long gallery with alcoves, and a crooked room with a 45-degree wall and a rounded corner.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.path import Path as MplPath
from scipy import ndimage

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from navigation.grid import OccupancyGrid  # noqa: E402
from robot_api.platform import ROBOT_RADIUS  # noqa: E402
from sim.generator import GeneratorParams, reachable  # noqa: E402
from sim.generator.placement import Spot, straight_wall  # noqa: E402
from sim.placement import WallField  # noqa: E402
from sim.solvability import check_story  # noqa: E402
from sim.world import WorldError  # noqa: E402
from sim.world_file import load_world  # noqa: E402
from robot_api.geometry import wrap_angle

RES = 0.05


# ------------------------------------------------------------------------------------ drawing


class Canvas:
    """A grid covering [x0, x1] x [y0, y1] (metres) at RES; masks are over cell centres."""

    def __init__(self, x0: float, y0: float, x1: float, y1: float):
        self.x0, self.y0 = x0, y0
        self.cols = int(round((x1 - x0) / RES))
        self.rows = int(round((y1 - y0) / RES))
        c = np.arange(self.cols)
        r = np.arange(self.rows)
        self.X = x0 + (c[None, :] + 0.5) * RES + np.zeros((self.rows, 1))
        self.Y = y0 + (self.rows - r[:, None] - 0.5) * RES + np.zeros((1, self.cols))  # row 0 = largest y
        self.free = np.zeros((self.rows, self.cols), bool)
        self.wall = np.zeros((self.rows, self.cols), bool)

    # shapes (boolean masks)
    def rect(self, xa, ya, xb, yb):
        return (self.X > xa) & (self.X < xb) & (self.Y > ya) & (self.Y < yb)

    def poly(self, pts):
        inside = MplPath(np.asarray(pts, float)).contains_points(np.stack([self.X.ravel(), self.Y.ravel()], 1))
        return inside.reshape(self.X.shape)

    def disc(self, cx, cy, r):
        return np.hypot(self.X - cx, self.Y - cy) < r

    def band(self, p, q, width):
        """A straight wall of ``width`` along the segment p-q (any direction: staircased cells)."""
        p, q = np.asarray(p, float), np.asarray(q, float)
        d = q - p
        t = np.clip(((self.X - p[0]) * d[0] + (self.Y - p[1]) * d[1]) / (d @ d), 0.0, 1.0)
        return np.hypot(self.X - (p[0] + t * d[0]), self.Y - (p[1] + t * d[1])) <= width / 2

    def enclose(self, cells: int = 3, square: bool = True):
        """Outer walls: every non-free cell within ``cells`` of the free space (square or round)."""
        if square:
            near = ndimage.binary_dilation(self.free, np.ones((3, 3), bool), iterations=cells)
        else:
            near = ndimage.distance_transform_edt(~self.free) <= cells + 0.01
        self.wall |= near & ~self.free

    def add_wall(self, mask):
        self.wall |= mask
        self.free &= ~mask

    def rows_text(self) -> str:
        chars = np.full(self.free.shape, "?")
        chars[self.free] = "."
        chars[self.wall] = "#"
        return "\n".join("".join(row) for row in chars) + "\n"

    @property
    def origin(self):
        return [round(self.x0, 3), round(self.y0, 3), 0.0]


# ------------------------------------------------------------------------------------ worlds


@dataclass
class Arena:
    name: str  # directory and world name
    title: str
    canvas: Canvas
    start: tuple[float, float, float]
    guess: tuple[float, float, float]
    gargamel: dict
    women: list[dict]
    rings: list[tuple]  # (colour, x, y, height)
    wells: list[tuple]  # (colour, x, y)
    posters: list[tuple]  # (image, x, y)
    time_budget: float = 900
    notes: list[str] = field(default_factory=list)


def woman(name, face, x, y, length, colour, fav, willing):
    return dict(name=name, face=face, at=(x, y), hair=(length, colour), fav=fav, willing=willing)


def l_hall() -> Arena:
    """An L-shaped hall: a 7.5 m arm along the south, a 7 m arm up the west, both 2.8 m wide."""
    cv = Canvas(-0.25, -0.25, 7.75, 7.25)
    cv.free |= cv.rect(0.0, 0.0, 7.5, 2.8) | cv.rect(0.0, 0.0, 2.8, 7.0)
    cv.enclose(3)
    return Arena(
        name="l_hall", title="L-shaped hall, two 2.8 m wide arms (7.5 m and 7 m)", canvas=cv,
        start=(4.6, 1.3, 3.05), guess=(4.78, 1.21, 3.12),
        gargamel=dict(name="gargamel", face=5, at=(7.3, 1.4), prefers=("long", "dark")),
        women=[
            woman("marta", 21, 1.4, 6.8, "long", "dark", "green", True),  # the solution
            woman("lucija", 33, 3.9, 0.2, "long", "dark", "red", False),  # refuses
            woman("ajda", 47, 0.2, 4.2, "short", "bright", "blue", True),  # hair does not match
            woman("neza", 58, 2.6, 5.3, "long", "dark", "yellow", True),  # no yellow ring
        ],
        rings=[("green", 5.6, 2.6, 0.4), ("red", 0.2, 1.2, 0.35), ("white", 6.2, 0.2, 0.45)],
        wells=[("green", 1.4, 4.4), ("red", 6.0, 1.5), ("blue", 1.4, 1.4), ("yellow", 4.0, 1.9)],
        posters=[("nonface:17", 6.6, 2.6), ("ring:green", 0.2, 6.0)],
    )


def corridor_rooms() -> Arena:
    """A 1.4 m corridor along the south with three 2.6 m deep rooms off it (doors 1.0, 0.9, 1.1 m)."""
    cv = Canvas(-0.25, -0.25, 8.65, 4.4)
    cv.free |= cv.rect(0.0, 0.0, 8.4, 1.4)  # the corridor
    rooms = [(0.0, 2.7), (2.85, 5.55), (5.7, 8.4)]
    doors = [(0.9, 1.9), (4.4, 5.3), (6.2, 7.3)]
    for (xa, xb), (da, db) in zip(rooms, doors):
        cv.free |= cv.rect(xa, 1.55, xb, 4.15)
        cv.free |= cv.rect(da, 1.3, db, 1.65)  # the doorway through the 0.15 m wall
    cv.enclose(3)
    return Arena(
        name="corridor_rooms", title="corridor (8.4 x 1.4 m) with three small rooms off it, doorways 0.9-1.1 m",
        canvas=cv, start=(0.7, 0.7, 0.0), guess=(0.58, 0.83, -0.07), time_budget=1200,
        gargamel=dict(name="gargamel", face=2, at=(8.2, 0.7), prefers=("long", "dark"), approves=["klara", "irena"]),
        women=[
            woman("zoja", 9, 1.35, 3.95, "long", "dark", "white", True),  # not approved
            woman("klara", 14, 4.2, 3.95, "long", "dark", "blue", True),  # the solution
            woman("irena", 26, 7.05, 3.95, "long", "dark", "blue", False),  # refuses
            woman("vida", 39, 2.5, 0.2, "short", "dark", "red", True),  # hair does not match
            woman("tea", 77, 3.6, 1.75, "short", "bright", "white", True),  # hair does not match
        ],
        rings=[("red", 0.2, 2.8, 0.38), ("white", 5.35, 2.6, 0.42), ("blue", 8.2, 2.7, 0.4)],
        wells=[("blue", 1.45, 2.6), ("red", 4.0, 2.5), ("white", 7.1, 2.85)],
        posters=[("nonface:61", 3.05, 2.8), ("ring:blue", 5.9, 0.2)],
    )


def pillar_hall() -> Arena:
    """An 8 x 6.8 m hall with four 0.5 m square pillars and a 4 m partition from the north wall."""
    cv = Canvas(-0.25, -0.25, 8.25, 7.05)
    cv.free |= cv.rect(0.0, 0.0, 8.0, 6.8)
    cv.enclose(3)
    cv.add_wall(cv.rect(3.95, 2.8, 4.10, 6.9))  # the partition, joined to the north wall
    for cx, cy in ((1.8, 1.6), (6.2, 1.6), (2.0, 4.6), (6.0, 4.6)):
        cv.add_wall(cv.rect(cx - 0.25, cy - 0.25, cx + 0.25, cy + 0.25))
    return Arena(
        name="pillar_hall", title="8 x 6.8 m hall, four square pillars, a partition wall; Gargamel is called azrael",
        canvas=cv, start=(5.0, 2.6, 1.2), guess=(5.12, 2.45, 1.27), time_budget=1200,
        gargamel=dict(name="azrael", face=66, at=(3.75, 5.3), prefers=("short", "bright")),
        women=[
            woman("teja", 3, 6.2, 6.6, "short", "bright", "yellow", True),  # the solution
            woman("nika", 18, 4.3, 3.7, "short", "bright", "black", True),  # no black well
            woman("kaja", 44, 4.4, 0.2, "short", "bright", "yellow", False),  # refuses
            woman("pia", 52, 5.55, 4.6, "long", "dark", "green", True),  # hair does not match (on a pillar)
            woman("lana", 90, 0.2, 3.2, "long", "bright", "red", True),  # hair does not match
        ],
        rings=[("yellow", 7.8, 3.1, 0.4), ("red", 0.2, 5.8, 0.32), ("green", 6.8, 0.2, 0.45), ("black", 1.6, 6.6, 0.38)],
        wells=[("yellow", 2.3, 3.15), ("red", 7.0, 2.9), ("green", 2.9, 1.0), ("white", 5.2, 5.9)],
        posters=[("nonface:42", 2.25, 1.6), ("ring:yellow", 1.0, 0.2)],
    )


def gallery() -> Arena:
    """A long, narrow gallery (8.4 x 1.6 m) with six alcoves, two of them deep bays; centred on 0."""
    cv = Canvas(-4.4, -2.6, 4.4, 2.6)
    cv.free |= cv.rect(-4.2, -0.8, 4.2, 0.8)
    alcoves = [(-3.5, -2.3, 0.8, 1.7), (-0.8, 0.8, 0.8, 2.4), (2.1, 3.3, 0.8, 1.7),  # north side
               (-2.2, -1.0, -1.7, -0.8), (1.0, 2.6, -2.4, -0.8), (3.0, 3.9, -1.7, -0.8)]  # south side
    for xa, xb, ya, yb in alcoves:
        cv.free |= cv.rect(xa, ya - 0.01, xb, yb + 0.01)
    cv.enclose(3)
    return Arena(
        name="gallery", title="long narrow gallery (8.4 x 1.6 m) with six alcoves along it, two of them deep bays", canvas=cv,
        start=(-3.3, 0.0, 0.05), guess=(-3.13, -0.09, 0.0), time_budget=1200,
        gargamel=dict(name="gargamel", face=71, at=(-4.0, 0.0), prefers=("long", "bright")),
        women=[
            woman("ema", 8, -2.9, 1.5, "long", "bright", "white", True),  # the solution
            woman("mia", 29, 2.7, 1.5, "long", "bright", "red", False),  # refuses
            woman("alja", 35, -1.6, -1.5, "short", "dark", "white", True),  # hair does not match
            woman("zala", 83, 4.0, 0.0, "long", "bright", "black", True),  # no black ring
            woman("hana", 95, 3.45, -1.5, "long", "bright", "white", True),  # a second solution
        ],
        rings=[("white", -2.7, -0.6, 0.4), ("red", 3.7, 0.6, 0.35), ("blue", 1.5, 0.6, 0.45)],
        wells=[("white", 0.0, 1.6), ("black", 1.8, -1.6), ("red", -1.0, 0.0)],
        posters=[("ring:white", -3.6, -0.6), ("nonface:11", 0.0, -0.6)],
    )


def crooked_room() -> Arena:
    """An irregular room: a 45-degree wall across the north-east, a rounded north-west corner
    (radius 1.5 m) and a niche in the west wall."""
    cv = Canvas(-1.45, -0.25, 6.75, 5.95)
    room = cv.poly([(0.0, 0.0), (6.5, 0.0), (6.5, 3.2), (4.0, 5.7), (0.0, 5.7)])
    corner = cv.rect(-1.0, 4.2, 1.5, 6.0) & ~cv.disc(1.5, 4.2, 1.5)  # cut away to round the corner
    cv.free |= (room & ~corner) | cv.rect(-1.2, 0.9, 0.05, 2.5)  # the niche
    cv.enclose(3, square=False)
    # a short free-standing wall at 45 degrees in the south-east, like a screen
    cv.add_wall(cv.band((4.3, 1.1), (5.2, 2.0), 0.15))
    return Arena(
        name="crooked_room", title="irregular room: a 45-degree wall, a rounded corner, a niche, a diagonal screen",
        canvas=cv, start=(2.4, 2.2, -0.6), guess=(2.25, 2.34, -0.66),
        gargamel=dict(name="gargamel", face=49, at=(-1.0, 1.7), prefers=("short", "dark")),
        women=[
            woman("spela", 61, 5.11, 4.31, "short", "dark", "red", True),  # the solution (on the diagonal)
            woman("tjasa", 12, 2.0, 0.2, "short", "dark", "red", False),  # refuses
            woman("mojca", 70, 6.3, 1.0, "long", "bright", "red", True),  # hair does not match
            woman("brina", 99, 3.2, 5.5, "short", "dark", "green", True),  # no green well
        ],
        rings=[("red", 4.0, 0.2, 0.4), ("green", 0.2, 3.5, 0.35), ("blue", 6.3, 2.6, 0.45)],
        wells=[("red", 3.0, 3.4), ("blue", 1.4, 1.2), ("yellow", 5.0, 3.0)],
        posters=[("nonface:30", 0.58, 5.12), ("ring:red", 2.3, 5.5)],
    )


ARENAS = [l_hall, corridor_rooms, pillar_hall, gallery, crooked_room]


# ------------------------------------------------------------------------------------ writing


def _f(v: float) -> str:
    s = f"{v:.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def world_text(a: Arena) -> str:
    pt = lambda p: f"{{x: {_f(p[0])}, y: {_f(p[1])}}}"  # noqa: E731
    pose = lambda p: f"{{x: {_f(p[0])}, y: {_f(p[1])}, yaw: {_f(p[2])}}}"  # noqa: E731
    g = a.gargamel
    out = [f"# {a.title}", "# hand-drawn example arena; written by worlds/make_worlds.py (edit that, then rerun it)",
           "format: 1", f"name: {a.name.replace('_', '-')}", "wall_height: 0.5", f"time_budget: {_f(a.time_budget)}",
           "", "robot:", f"  start: {pose(a.start)}", f"  initial_guess: {pose(a.guess)}", "", "people:",
           f"  - name: {g['name']}", f"    face: {g['face']}", f"    at: {pt(g['at'])}", "    role: gargamel",
           f"    prefers: {{hair_length: {g['prefers'][0]}, hair_colour: {g['prefers'][1]}}}"]
    if g.get("approves") is not None:
        out.append(f"    approves: [{', '.join(g['approves'])}]")
    for w in a.women:
        out += [f"  - name: {w['name']}", f"    face: {w['face']}", f"    at: {pt(w['at'])}", "    role: woman",
                f"    hair: {{length: {w['hair'][0]}, colour: {w['hair'][1]}}}",
                f"    favourite_colour: {w['fav']}", f"    will_marry: {'true' if w['willing'] else 'false'}"]
    out += ["", "rings:"]
    for colour, x, y, h in a.rings:
        out += [f"  - colour: {colour}", f"    at: {pt((x, y))}", f"    height: {_f(h)}"]
    out += ["", "cylinders:"]
    for colour, x, y in a.wells:
        out += [f"  - colour: {colour}", f"    at: {pt((x, y))}", "    radius: 0.12"]
    out += ["", "posters:"]
    for image, x, y in a.posters:
        out += [f"  - image: \"{image}\"", f"    at: {pt((x, y))}"]
    cv = a.canvas
    out += ["", f"# {cv.cols} x {cv.rows} cells ({cv.cols * RES:g} x {cv.rows * RES:g} m); first row = largest y",
            "grid:", f"  resolution: {RES:g}", f"  origin: [{', '.join(_f(v) for v in cv.origin)}]", "  rows: |"]
    out += ["    " + line for line in cv.rows_text().splitlines()]
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------------------ checks


def comfort_problems(world) -> list[str]:
    """The margins the world generator keeps, beyond the format's validity rules."""
    p = GeneratorParams()
    grid: OccupancyGrid = world.grid
    fld = WallField.from_grid(grid)
    problems = []
    spots = []
    objs = ([("face", f"people[{i}] {q.name}", q.at) for i, q in enumerate(world.people)]
            + [("ring", f"rings[{i}] {r.colour}", r.at) for i, r in enumerate(world.rings)]
            + [("poster_ring" if q.image.startswith("ring:") else "poster_face", f"posters[{i}]", q.at)
               for i, q in enumerate(world.posters)])
    for kind, key, at in objs:
        m = world.wall_mount(at)
        if not 0.1 <= m.wall_distance <= 0.35:
            problems.append(f"{key}: {m.wall_distance:.2f} m from its wall (want 0.1-0.35)")
        if not straight_wall(grid, m, p):
            problems.append(f"{key}: not on a straight stretch of wall (corner or wall end within {p.corner_clearance} m)")
        s = Spot(kind, at, (m.x, m.y), (m.nx, m.ny))
        for o, okey in spots:
            d = math.hypot(m.x - o.mount[0], m.y - o.mount[1])
            need = p.object_spacing
            if kind in ("face", "poster_face") and o.kind in ("face", "poster_face"):
                need = p.face_spacing
            if kind in ("ring", "poster_ring") and o.kind in ("ring", "poster_ring"):
                need = p.ring_spacing
            if d < need:
                problems.append(f"{key}: {d:.2f} m from {okey} (want {need})")
        spots.append((s, key))
    wells = [(c.at[0], c.at[1], c.radius) for c in world.cylinders]
    for i, c in enumerate(world.cylinders):
        if fld.clearance(*c.at) - c.radius < p.well_wall_passage:
            problems.append(f"cylinders[{i}]: {fld.clearance(*c.at) - c.radius:.2f} m passage to a wall (want {p.well_wall_passage})")
        for j in range(i):
            b = world.cylinders[j]
            gap = math.hypot(c.at[0] - b.at[0], c.at[1] - b.at[1]) - c.radius - b.radius
            if gap < p.well_well_passage:
                problems.append(f"cylinders[{i}]: {gap:.2f} m from cylinders[{j}] (want {p.well_well_passage})")
        for s, key in spots:
            d = math.hypot(c.at[0] - s.mount[0], c.at[1] - s.mount[1])
            if d < p.well_object_distance:
                problems.append(f"cylinders[{i}]: {d:.2f} m from {key} (want {p.well_object_distance})")
    if fld.clearance(*world.start[:2]) < p.start_clearance:
        problems.append(f"robot.start: {fld.clearance(*world.start[:2]):.2f} m from a wall (want {p.start_clearance})")
    d = math.hypot(world.start[0] - world.initial_guess[0], world.start[1] - world.initial_guess[1])
    dyaw = abs(math.degrees(wrap_angle(world.start[2] - world.initial_guess[2])))
    if not (0.1 <= d <= 0.25 and 1.0 <= dyaw <= 8.0):
        problems.append(f"robot.initial_guess: {d:.2f} m and {dyaw:.1f} deg off (want 0.1-0.25 m, 1-8 deg)")
    if fld.clearance(*world.initial_guess[:2]) < ROBOT_RADIUS:
        problems.append("robot.initial_guess: too close to a wall")
    if not reachable(grid, world.start, [s for s, _ in spots], wells, p):
        # say which
        from sim.generator.layout import components, label_at, robot_space
        labels, _ = components(robot_space(grid, wells, clearance=p.robot_clearance))
        lab = label_at(grid, labels, *world.start[:2])
        for s, key in spots:
            ax, ay = s.mount[0] + s.normal[0] * p.approach_distance, s.mount[1] + s.normal[1] * p.approach_distance
            if label_at(grid, labels, ax, ay) != lab:
                problems.append(f"{key}: approach spot ({ax:.2f}, {ay:.2f}) not reachable from the start")
        problems.append("not every approach spot is reachable in one connected free space")
    return problems


def thin_walls(grid: OccupancyGrid) -> int:
    """Wall cells that are a single cell thick across both axes (walls should be >= 2 cells)."""
    occ = np.pad(grid.occupied, 1)
    lone_h = occ[1:-1, 1:-1] & ~occ[1:-1, :-2] & ~occ[1:-1, 2:]
    lone_v = occ[1:-1, 1:-1] & ~occ[:-2, 1:-1] & ~occ[2:, 1:-1]
    return int((lone_h & lone_v).sum() + 0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="draw and check only; write nothing")
    args = ap.parse_args(argv)
    bad = 0
    for make in ARENAS:
        a = make()
        text = world_text(a)
        path = HERE / a.name / "world.yaml"
        if args.check:
            import tempfile
            tmp = Path(tempfile.mkdtemp()) / "world.yaml"
            tmp.write_text(text)
            path = tmp
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
        try:
            world = load_world(path)  # validates too
        except WorldError as exc:
            print(f"{a.name}: PROBLEM {exc}")
            bad += 1
            continue
        story = check_story(world)
        problems = comfort_problems(world)
        if not story.solvable:
            problems.append(f"story has no solution: {story.reason}")
        if thin_walls(world.grid):
            problems.append(f"{thin_walls(world.grid)} wall cells are one cell thick")
        faces = [q.face for q in world.people]
        if len(set(faces)) != len(faces):
            problems.append("two people share a face")
        xmin, xmax, ymin, ymax = world.grid.extent()
        print(f"{a.name}: {world.grid.cols}x{world.grid.rows} cells ({xmax - xmin:.2f} x {ymax - ymin:.2f} m), "
              f"solutions {', '.join(story.solutions) or '-'}; "
              + "; ".join(f"{n}: {r}" for n, r in story.reasons))
        for msg in problems:
            print(f"  PROBLEM {msg}")
        bad += bool(problems)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
