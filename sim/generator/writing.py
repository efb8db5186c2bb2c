"""The files of a generated world: the ``world.yaml`` text, with a stable layout and number
formatting (``world_yaml``), and ``map.pgm`` / ``map.yaml`` beside it (``write_world_files``)."""

from __future__ import annotations

from pathlib import Path

from navigation.grid import OccupancyGrid


def _fmt(v: float) -> str:
    s = f"{v:.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def world_yaml(*, name: str, comment: str, time_budget: float, start, guess, people, rings, cylinders,
               posters, map_name: str = "map.yaml") -> str:
    """World file text (format 1) with a stable layout and number formatting; ``comment``: the
    header, one ``#`` line per line of it."""
    pt = lambda p: f"{{x: {_fmt(p[0])}, y: {_fmt(p[1])}}}"  # noqa: E731
    pose = lambda p: f"{{x: {_fmt(p[0])}, y: {_fmt(p[1])}, yaw: {_fmt(p[2])}}}"  # noqa: E731
    out = [f"# {line}" if line else "#" for line in comment.split("\n")] + ["format: 1", f"name: {name}", f"map: {map_name}", "wall_height: 0.5",
           f"time_budget: {_fmt(time_budget)}", "", "robot:", f"  start: {pose(start)}",
           f"  initial_guess: {pose(guess)}", "", "people:"]
    for p in people:
        out += [f"  - name: {p.name}", f"    face: {p.face}", f"    at: {pt(p.at)}"]
        if p.height != 0.35:
            out.append(f"    height: {_fmt(p.height)}")
        out.append(f"    role: {p.role}")
        if p.role == "gargamel":
            out.append(f"    prefers: {{hair_length: {p.prefers[0]}, hair_colour: {p.prefers[1]}}}")
            if p.approves is not None:
                out.append(f"    approves: [{', '.join(p.approves)}]")
        else:
            out += [f"    hair: {{length: {p.hair[0]}, colour: {p.hair[1]}}}",
                    f"    favourite_colour: {p.favourite_colour}",
                    f"    will_marry: {'true' if p.will_marry else 'false'}"]
    out += ["", "rings:"] if rings else ["", "rings: []"]
    for r in rings:
        out += [f"  - colour: {r.colour}", f"    at: {pt(r.at)}", f"    height: {_fmt(r.height)}"]
    out += ["", "cylinders:"] if cylinders else ["", "cylinders: []"]
    for c in cylinders:
        out += [f"  - colour: {c.colour}", f"    at: {pt(c.at)}"]
        if c.radius != 0.12:
            out.append(f"    radius: {_fmt(c.radius)}")
        if c.height != 0.4:
            out.append(f"    height: {_fmt(c.height)}")
    out += ["", "posters:"] if posters else ["", "posters: []"]
    for p in posters:
        out += [f"  - image: \"{p.image}\"", f"    at: {pt(p.at)}"]
        if p.height != 0.35:
            out.append(f"    height: {_fmt(p.height)}")
    return "\n".join(out) + "\n"


def write_world_files(out_dir: Path, grid: OccupancyGrid, text: str) -> Path:
    """Write ``map.pgm``, ``map.yaml`` and ``world.yaml`` into out_dir; returns the world path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    grid.to_pgm(out_dir / "map.pgm")
    (out_dir / "map.yaml").write_text(grid.map_server_yaml("map.pgm"))
    path = out_dir / "world.yaml"
    path.write_text(text)
    return path
