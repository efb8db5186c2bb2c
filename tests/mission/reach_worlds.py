"""A tiny world for the reachability check: an outer room and, behind a door of a given width,
an inner room holding ana (the only woman gargamel would have), her green ring and her green well."""

from __future__ import annotations

RES = 0.05
COLS, ROWS = 100, 80  # 5 m x 4 m
INNER_WALL = (60, 62)  # columns of the inner room's wall (x 3.00 to 3.10 m)
DOOR_Y0 = 1.7  # m, the door's lower edge


def grid_rows(door: float) -> list[str]:
    """The map, first line the largest y: 2-cell outer walls, the inner wall with a ``door`` m gap."""
    out = []
    for r in range(ROWS):
        y = (ROWS - r - 0.5) * RES
        row = []
        for c in range(COLS):
            wall = r < 2 or r >= ROWS - 2 or c < 2 or c >= COLS - 2
            if INNER_WALL[0] <= c < INNER_WALL[1] and not (DOOR_Y0 < y < DOOR_Y0 + door):
                wall = True
            row.append("#" if wall else ".")
        out.append("".join(row))
    return out


def write_inner_room_world(path, door: float):
    lines = ["format: 1", f"name: inner-room-{door:g}", "grid:", f"  resolution: {RES}", "  origin: [0.0, 0.0, 0.0]",
             "  rows: |"]
    lines += ["    " + r for r in grid_rows(door)]
    lines += ["robot:", "  start: {x: 1.5, y: 1.0, yaw: 0.0}", "people:",
              "  - name: gargamel", "    face: 0", "    at: {x: 0.2, y: 2.0}", "    role: gargamel",
              "    prefers: {hair_length: long, hair_colour: dark}",
              "  - name: ana", "    face: 1", "    at: {x: 4.8, y: 2.0}", "    hair: {length: long, colour: dark}",
              "    favourite_colour: green", "    will_marry: true",
              "  - name: berta", "    face: 2", "    at: {x: 1.5, y: 3.8}", "    hair: {length: short, colour: dark}",
              "    favourite_colour: red", "    will_marry: true",
              "rings:", "  - colour: green", "    at: {x: 4.0, y: 0.2}", "  - colour: red", "    at: {x: 1.0, y: 0.2}",
              "cylinders:", "  - colour: green", "    at: {x: 4.0, y: 3.0}", "  - colour: red", "    at: {x: 2.0, y: 2.5}"]
    path.write_text("\n".join(lines) + "\n")
    return path
