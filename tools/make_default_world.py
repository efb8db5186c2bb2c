"""Write the bundled default world (sim/data/default/: world.yaml, map.yaml, map.pgm).

A hand-designed RInS-like arena, 6 m x 6 m inside, slightly rotated (1.5 degrees, so the walls are
staircased like a SLAM map), with a room in the north-west (door to the south-east), a free-standing
wall in the south-west and an alcove in the south-east. Coordinates below are in the arena frame
(interior [0, 6] x [0, 6], x east, y north); they are rotated into the map frame on writing. Each
wall object is slid along its wall by up to 0.3 m to a place where the staircased wall snaps to
within 2 degrees of its drawn direction (sim.placement fits the wall over +-0.35 m, and a single
staircase step in that window tilts the fit by up to 8 degrees).

The story: Gargamel likes long, dark hair and approves of ana, cilka and eva.
  eva     long dark, green, willing             -> the solution (green ring and green well exist)
  ana     long dark, red, refuses               -> decoy: refuses
  berta   short bright, green, willing          -> decoy: hair does not match
  cilka   long dark, yellow, willing            -> decoy: no yellow ring (there is a yellow well,
                                                   and a flat picture of a yellow ring on a wall)
  dora    long dark, blue, willing              -> decoy: not approved by gargamel

Run from the repository root:  .venv/bin/python tools/make_default_world.py [OUT_DIR]
The output is deterministic; commit it.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from sim.generator import (GeneratorParams, Layout, outer_walls, rasterise, reachable, world_yaml,
                           write_world_files)
from sim.generator.layout import parallel, spur
from sim.placement import WallField, wall_mount
from sim.solvability import check_story
from sim.world import Cylinder, Person, Poster, Ring
from sim.world_file import load_world
from robot_api.geometry import wrap_angle

W = H = 6.0
T = 0.075  # wall polygon width: 2 to 3 cells at 0.05 m
ROTATION = math.radians(1.5)

WALLS = [
    parallel(2, 2.0, -0.03, 1.9, W, H, T),  # room, south wall (y = 4), door from x = 1.9 to 3.0
    spur(2, 3.0, 2.0, W, H, T),  # room, east wall (x = 3, from the north wall down to y = 4)
    spur(0, 4.0, 2.0, W, H, T),  # alcove wall (x = 4, from the south wall up to y = 2)
    parallel(3, 1.5, 1.0, 2.6, W, H, T),  # free-standing wall (x = 1.5, y = 1.0 to 2.6)
]

# (name, face, at, hair, favourite colour, will marry)
WOMEN = [
    ("ana", 40, (1.23, 1.8), ("long", "dark"), "red", False),  # west face of the free-standing wall
    ("berta", 7, (1.0, 5.78), ("short", "bright"), "green", True),  # in the room, north wall
    ("cilka", 63, (0.22, 2.9), ("long", "dark"), "yellow", True),  # west wall
    ("dora", 25, (5.78, 4.6), ("long", "dark"), "blue", True),  # east wall
    ("eva", 88, (5.78, 1.0), ("long", "dark"), "green", True),  # east wall, in the alcove
]
GARGAMEL = ("gargamel", 12, (3.26, 5.0), ("long", "dark"), ("ana", "cilka", "eva"))  # east face of the room wall
RINGS = [  # (colour, at, height)
    ("green", (4.6, 5.78), 0.4),  # north wall, east part
    ("red", (0.22, 5.0), 0.38),  # in the room, west wall
    ("blue", (2.5, 0.22), 0.42),  # south wall
    ("black", (3.74, 1.0), 0.4),  # west face of the alcove wall
    ("white", (1.0, 3.74), 0.35),  # south face of the room wall
]
CYLINDERS = [  # (colour, at)
    ("green", (4.6, 3.4)),
    ("yellow", (2.6, 1.2)),
    ("red", (1.4, 5.0)),  # in the room
    ("blue", (2.6, 3.0)),
]
POSTERS = [  # (image, at)
    ("ring:yellow", (5.0, 0.22)),  # south wall, in the alcove
    ("nonface:3", (2.3, 5.78)),  # in the room, north wall
    ("nonface:57", (5.78, 3.0)),  # east wall
]
START = (3.1, 2.3, math.pi / 2)
GUESS = (3.28, 2.16, math.pi / 2 + 0.09)  # 0.23 m and 5 degrees off


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1] / "sim" / "data" / "default"
    params = GeneratorParams()
    layout = Layout(W, H, T, ROTATION, tuple(outer_walls(W, H, T) + WALLS), kind="default")
    grid = rasterise(layout, params)

    field = WallField.from_grid(grid)

    def pt(p):
        x, y = layout.to_world(p[0], p[1])
        return (round(float(x), 3) + 0.0, round(float(y), 3) + 0.0)

    def snap_error(at) -> float:
        m = wall_mount(grid, at, field)
        return abs((math.atan2(m.ny, m.nx) - ROTATION + math.pi / 4) % (math.pi / 2) - math.pi / 4)

    def wall_pt(p):
        """A wall object's point: slid along its wall (up to 0.3 m) to where the staircased wall
        snaps to within 2 degrees of its drawn direction."""
        m = wall_mount(grid, pt(p), field)
        # the drawn wall runs along an arena axis: the one closest to the snapped tangent
        ang = math.atan2(m.ny, m.nx) - ROTATION
        along_x = abs(math.sin(ang)) > abs(math.cos(ang))  # normal mostly along y: the wall runs along x
        for k in (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6):
            q = (p[0] + 0.05 * k, p[1]) if along_x else (p[0], p[1] + 0.05 * k)
            if snap_error(pt(q)) <= math.radians(2.0):
                return pt(q)
        raise SystemExit(f"default world: no straight wall near {p}")

    def pose(p):
        x, y = pt(p)
        return (x, y, round(wrap_angle(p[2] + ROTATION), 3))

    g_name, g_face, g_at, g_prefers, g_approves = GARGAMEL
    people = [Person(g_name, g_face, wall_pt(g_at), role="gargamel", prefers=g_prefers, approves=g_approves)]
    people += [Person(n, f, wall_pt(a), role="woman", hair=h, favourite_colour=c, will_marry=m)
               for n, f, a, h, c, m in WOMEN]
    rings = [Ring(c, wall_pt(a), h) for c, a, h in RINGS]
    cylinders = [Cylinder(c, pt(a)) for c, a in CYLINDERS]
    posters = [Poster(i, wall_pt(a)) for i, a in POSTERS]
    text = world_yaml(name="default", comment="the bundled default world; written by tools/make_default_world.py",
                      time_budget=900, start=pose(START), guess=pose(GUESS), people=people, rings=rings,
                      cylinders=cylinders, posters=posters)
    path = write_world_files(out, grid, text)

    world = load_world(path)  # raises WorldError if anything is invalid
    story = check_story(world)
    if story.solutions != ("eva",):
        raise SystemExit(f"default world: expected eva as the only solution, got {story.summary()}")

    class _S:  # approach spots of the wall objects, as the generator checks them
        def __init__(self, m):
            self.mount, self.normal = (m.x, m.y), (m.nx, m.ny)

    spots = [_S(world.wall_mount(o.at)) for o in (*world.people, *world.rings, *world.posters)]
    wells = [(c.at[0], c.at[1], c.radius) for c in world.cylinders]
    if not reachable(world.grid, world.start, spots, wells, params):
        raise SystemExit("default world: some approach spot is not reachable from the start")
    print(path)
    print(story.summary())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
