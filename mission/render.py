"""Top-down picture of a world: map, wall objects at their snapped mounts, rings, wells, robot.

``render_world(world, out_path)`` writes a PNG, SVG or PDF with matplotlib's Agg canvas (no
display, no pyplot state). Everything is drawn in world coordinates (metres, map frame); the
occupancy grid is one ``imshow`` (fast even for a 1165 x 945 office floor), rotated with the map
origin's yaw when it has one. The view is cropped to the known part of the map and the objects.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from robot_api.platform import ROBOT_RADIUS
from sim.world import FACE_SIZE, POSTER_SIZE, RING_RADIUS, RING_TUBE, World

#: RGB of the occupancy classes (walls dark, free light, unknown grey).
WALL_RGB = (0.18, 0.18, 0.20)
FREE_RGB = (0.97, 0.97, 0.95)
UNKNOWN_RGB = (0.74, 0.74, 0.74)

#: Display colours of the arena colours (yellow a little darker than pure, to read on white).
OBJECT_RGB = {"black": "#111111", "white": "#ffffff", "red": "#e02020", "green": "#20a040",
              "blue": "#2060e0", "yellow": "#f0c800"}
WOMAN_COLOUR = "#7b2fa8"
GARGAMEL_COLOUR = "#d40000"
START_COLOUR = "#0a64c8"
GUESS_COLOUR = "#e07000"
POSTER_COLOUR = "#8a6d3b"


def render_world(world: World, out_path: str | os.PathLike, *, dpi: int = 130) -> Path:
    """Draw a top-down picture of ``world`` into ``out_path`` (.png, .svg or .pdf).

    Args:
        world: a loaded world (sim.world.World).
        out_path: output file; the format follows the suffix.
        dpi: resolution for raster output.

    Returns:
        The path written.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch
    from matplotlib.transforms import Affine2D

    out_path = Path(out_path)
    grid = world.grid
    xmin, xmax, ymin, ymax = _view_box(world)
    span = max(xmax - xmin, ymax - ymin)
    # symbols are true size on an arena; on a big floor they grow so they stay visible
    k = max(1.0, span / 8.0)

    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    fig_w = 10.0
    fig_h = float(np.clip(7.5 * aspect, 3.5, 11.0))
    fig = Figure(figsize=(fig_w + 3.0, fig_h + 1.0))
    ax = fig.add_axes((0.07, 0.08, 0.68, 0.84))

    # --- occupancy grid
    rgb = np.empty(grid.shape + (3,), dtype=np.float32)
    rgb[...] = UNKNOWN_RGB
    rgb[grid.free] = FREE_RGB
    rgb[grid.occupied] = WALL_RGB
    ox, oy, oyaw = grid.origin
    im = ax.imshow(rgb, origin="upper", interpolation="nearest", zorder=0,
                   extent=(ox, ox + grid.width_m, oy, oy + grid.height_m))
    if oyaw != 0.0:
        im.set_transform(Affine2D().rotate_around(ox, oy, oyaw) + ax.transData)

    # --- faces: a segment along the wall, an arrow along the normal, the name
    for p in world.people:
        m = world.wall_mount(p.at)
        garg = p.role == "gargamel"
        colour = GARGAMEL_COLOUR if garg else WOMAN_COLOUR
        _wall_segment(ax, m, FACE_SIZE * k, colour, lw=5.0 if garg else 3.5, zorder=5)
        _normal_arrow(ax, m, 0.28 * k, colour, zorder=6)
        label = p.name if not garg or p.name == "gargamel" else f"{p.name} (Gargamel)"
        box = dict(boxstyle="round,pad=0.2", fc="#ffe680" if garg else "white", ec=colour,
                   lw=1.2 if garg else 0.6, alpha=0.92)
        _label(ax, m, 0.42 * k, label, colour=colour, bold=garg, box=box, zorder=8)

    # --- posters: a brown segment on the wall and a square marker (ring pictures: ring inside)
    for q in world.posters:
        m = world.wall_mount(q.at)
        _wall_segment(ax, m, POSTER_SIZE * k, POSTER_COLOUR, lw=3.5, zorder=5)
        px, py = m.x + m.nx * 0.12 * k, m.y + m.ny * 0.12 * k
        ax.plot([px], [py], marker="s", ms=9, mfc="white", mec=POSTER_COLOUR, mew=1.6, zorder=6)
        if q.image.startswith("ring:"):
            c = q.image.split(":", 1)[1]
            ax.plot([px], [py], marker="o", ms=5.5, mfc="none", mec=OBJECT_RGB.get(c, c), mew=2.0, zorder=7)
            text = f"ring picture ({c})"
        elif q.image.startswith("nonface:"):
            ax.plot([px], [py], marker="x", ms=5, mec=POSTER_COLOUR, mew=1.4, zorder=7)
            text = q.image
        else:
            ax.plot([px], [py], marker="+", ms=6, mec=POSTER_COLOUR, mew=1.4, zorder=7)
            text = Path(q.image).name
        _label(ax, m, 0.24 * k, text, colour=POSTER_COLOUR, fontsize=6.5, zorder=8,
               box=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75))

    # --- rings: hollow circles in their colour at the mount (white ones outlined in black)
    from matplotlib import patheffects

    for r in world.rings:
        m = world.wall_mount(r.at)
        rad = (RING_RADIUS + RING_TUBE) * k
        cx, cy = m.x + m.nx * rad, m.y + m.ny * rad
        col = OBJECT_RGB.get(r.colour, r.colour)
        ring = Circle((cx, cy), rad, fill=False, ec=col, lw=3.0, zorder=6)
        ring.set_path_effects([patheffects.Stroke(linewidth=4.6, foreground="black"), patheffects.Normal()])
        ax.add_patch(ring)

    # --- cylinders: filled discs of their true radius (black edge; thicker on white ones)
    for c in world.cylinders:
        col = OBJECT_RGB.get(c.colour, c.colour)
        ax.add_patch(Circle(c.at, c.radius * (k if k > 1 else 1.0), fc=col, ec="black",
                            lw=1.6 if c.colour == "white" else 0.8, zorder=6))

    # --- robot: true start (solid) and the initial guess it is told (dashed)
    _robot(ax, world.initial_guess, GUESS_COLOUR, dashed=True, k=k)
    _robot(ax, world.start, START_COLOUR, dashed=False, k=k)

    # --- axes, title, legend
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, color="#5080c0", alpha=0.18, lw=0.5)
    # parse_math=False: a name or file name is free text ("$x$" would be mathtext, or an error)
    ax.set_title(world.name, fontsize=13, fontweight="bold", parse_math=False)
    n = len(world.people), len(world.rings), len(world.cylinders), len(world.posters)
    ax.annotate(f"{Path(world.path).name}   {grid.cols}x{grid.rows} cells at {grid.resolution:g} m   "
                f"{n[0]} people, {n[1]} rings, {n[2]} cylinders, {n[3]} posters",
                xy=(0.5, 0.0), xycoords="axes fraction", xytext=(0, -34), textcoords="offset points",
                ha="center", va="top", fontsize=8, color="#444", parse_math=False)

    handles = [
        Patch(fc=WALL_RGB, ec="none", label="wall"),
        Patch(fc=FREE_RGB, ec="#999", label="free"),
        Patch(fc=UNKNOWN_RGB, ec="none", label="unknown"),
        Line2D([], [], color=GARGAMEL_COLOUR, lw=5, label="Gargamel's face"),
        Line2D([], [], color=WOMAN_COLOUR, lw=3.5, label="woman's face (arrow: facing)"),
        Line2D([], [], color=POSTER_COLOUR, lw=3.5, marker="s", ms=8, mfc="white", label="poster (non-face, x)"),
        Line2D([], [], color=POSTER_COLOUR, lw=0, marker="s", ms=8, mfc="white", label="poster (ring picture)"),
        Line2D([], [], lw=0, marker="o", ms=10, mfc="none", mec="#555", mew=2.5, label="ring (its colour)"),
        Line2D([], [], lw=0, marker="o", ms=10, mfc="#aaa", mec="black", label="cylinder (its colour)"),
        Line2D([], [], color=START_COLOUR, lw=1.5, marker="o", ms=10, mfc="none", label="robot start"),
        Line2D([], [], color=GUESS_COLOUR, lw=1.5, ls="--", marker="o", ms=10, mfc="none", label="initial guess"),
    ]
    colours = sorted({o.colour for o in (*world.rings, *world.cylinders)}
                     | {q.image.split(":", 1)[1] for q in world.posters if q.image.startswith("ring:")})
    for c in colours:
        handles.append(Patch(fc=OBJECT_RGB.get(c, c), ec="black", lw=0.6, label=c))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=True,
              borderaxespad=0.0, title="legend", title_fontsize=9)

    fig.savefig(out_path, dpi=dpi, bbox_inches="tight", pad_inches=0.15)
    return out_path


# ---------------------------------------------------------------------------------------------


def _view_box(world: World, margin: float = 0.4) -> tuple[float, float, float, float]:
    """Axis limits: the known (non-unknown) cells, every object and the robot, plus a margin."""
    grid = world.grid
    known = ~grid.unknown
    if known.any():
        rows = np.nonzero(known.any(axis=1))[0]
        cols = np.nonzero(known.any(axis=0))[0]
        r = np.array([rows[0], rows[0], rows[-1] + 1, rows[-1] + 1], dtype=float)
        c = np.array([cols[0], cols[-1] + 1, cols[0], cols[-1] + 1], dtype=float)
        xs, ys = grid.grid_to_world_continuous(r, c)
        xs, ys = list(xs), list(ys)
    else:
        xmin, xmax, ymin, ymax = grid.extent()
        xs, ys = [xmin, xmax], [ymin, ymax]
    for o in (*world.people, *world.rings, *world.cylinders, *world.posters):
        xs.append(o.at[0])
        ys.append(o.at[1])
    for pose in (world.start, world.initial_guess):
        xs += [pose[0] - ROBOT_RADIUS, pose[0] + ROBOT_RADIUS]
        ys += [pose[1] - ROBOT_RADIUS, pose[1] + ROBOT_RADIUS]
    return min(xs) - margin, max(xs) + margin, min(ys) - margin, max(ys) + margin


def _wall_segment(ax, m, length: float, colour: str, *, lw: float, zorder: int) -> None:
    tx, ty = -m.ny, m.nx
    h = length / 2.0
    ax.plot([m.x - tx * h, m.x + tx * h], [m.y - ty * h, m.y + ty * h], color=colour, lw=lw,
            solid_capstyle="butt", zorder=zorder)


def _normal_arrow(ax, m, length: float, colour: str, *, zorder: int) -> None:
    ax.annotate("", xy=(m.x + m.nx * length, m.y + m.ny * length), xytext=(m.x, m.y),
                arrowprops=dict(arrowstyle="-|>", color=colour, lw=1.4, shrinkA=0, shrinkB=0, mutation_scale=10),
                zorder=zorder)


def _label(ax, m, dist: float, text: str, *, colour: str, box: dict, zorder: int, bold: bool = False,
           fontsize: float = 8.0) -> None:
    """Text placed along the normal, on the room side, aligned away from the wall."""
    x, y = m.x + m.nx * dist, m.y + m.ny * dist
    ha = "left" if m.nx > 0.5 else "right" if m.nx < -0.5 else "center"
    va = "bottom" if m.ny > 0.5 else "top" if m.ny < -0.5 else "center"
    ax.text(x, y, text, ha=ha, va=va, fontsize=fontsize, color=colour, zorder=zorder,
            fontweight="bold" if bold else "normal", bbox=box, clip_on=True, parse_math=False)


def _robot(ax, pose, colour: str, *, dashed: bool, k: float) -> None:
    from matplotlib.patches import Circle

    x, y, yaw = pose
    ls = "--" if dashed else "-"
    from matplotlib.colors import to_rgba

    face = "none" if dashed else to_rgba(colour, 0.22)
    ax.add_patch(Circle((x, y), ROBOT_RADIUS, fc=face, ec=colour, lw=1.6, ls=ls, zorder=9))
    L = max(ROBOT_RADIUS * 1.8, 0.3 * k)
    ax.annotate("", xy=(x + L * math.cos(yaw), y + L * math.sin(yaw)), xytext=(x, y),
                arrowprops=dict(arrowstyle="-|>", color=colour, lw=1.6, ls=ls, shrinkA=0, shrinkB=0,
                                mutation_scale=12), zorder=10)
