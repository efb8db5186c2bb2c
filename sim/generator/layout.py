"""The arena of a generated world: a walled rectangle with internal walls (``random_layout``),
drawn into an occupancy grid with staircased walls like a SLAM map (``rasterise``), and the free
space a disc robot has in it (``robot_space``; ``layout_ok``: one connected space, no narrow
passages to sizeable regions)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from navigation.grid import OccupancyGrid, grey_to_occupancy
from robot_api.platform import ROBOT_RADIUS
from sim.generator.params import GeneratorParams, HardParams


@dataclass(frozen=True)
class Layout:
    """An arena in its own frame: interior [0, width] x [0, height], walls as rectangles.

    ``walls`` are axis-aligned rectangles ``(x0, y0, x1, y1)`` in the arena frame; the arena frame
    maps to the world by a rotation ``rotation`` about the interior's centre, which lands on the
    world origin.
    """

    width: float
    height: float
    thickness: float
    rotation: float
    walls: tuple[tuple[float, float, float, float], ...]
    kind: str = "custom"
    posts: tuple[tuple[float, float, float, bool], ...] = ()  # (x, y, radius, square) free-standing posts

    def to_world(self, x, y):
        """Arena-frame point(s) to world (map frame) point(s)."""
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        dx = np.asarray(x, dtype=float) - self.width / 2
        dy = np.asarray(y, dtype=float) - self.height / 2
        return c * dx - s * dy, s * dx + c * dy


def outer_walls(width: float, height: float, t: float) -> list[tuple[float, float, float, float]]:
    return [(-t, -t, width + t, 0.0), (-t, height, width + t, height + t), (-t, 0.0, 0.0, height),
            (width, 0.0, width + t, height)]


def segment(x0: float, y0: float, x1: float, y1: float, t: float, *, overlap: float = 0.03):
    """An axis-aligned wall of thickness t along the centre line (x0, y0)-(x1, y1), extended by
    ``overlap`` at both ends so that it joins the wall it starts from."""
    if abs(y1 - y0) < 1e-9:  # horizontal
        xa, xb = sorted((x0, x1))
        return (xa - overlap, y0 - t / 2, xb + overlap, y0 + t / 2)
    ya, yb = sorted((y0, y1))
    return (x0 - t / 2, ya - overlap, x0 + t / 2, yb + overlap)


def spur(side: int, u: float, length: float, W: float, H: float, t: float):
    """A wall from outer side ``side`` (0 bottom, 1 right, 2 top, 3 left) at position u along it."""
    if side == 0:
        return segment(u, 0.0, u, length, t)
    if side == 2:
        return segment(u, H, u, H - length, t)
    if side == 3:
        return segment(0.0, u, length, u, t)
    return segment(W, u, W - length, u, t)


def parallel(side: int, depth: float, a: float, b: float, W: float, H: float, t: float, overlap: float = 0.0):
    """A wall parallel to outer side ``side`` at distance ``depth`` from it, from a to b along it."""
    if side == 0:
        return segment(a, depth, b, depth, t, overlap=overlap)
    if side == 2:
        return segment(a, H - depth, b, H - depth, t, overlap=overlap)
    if side == 3:
        return segment(depth, a, depth, b, t, overlap=overlap)
    return segment(W - depth, a, W - depth, b, t, overlap=overlap)


def random_layout(rng: np.random.Generator, params: GeneratorParams = GeneratorParams()) -> Layout:
    """A random arena: size, wall thickness, rotation and internal walls."""
    W = float(rng.uniform(params.arena_min, params.arena_max))
    H = float(rng.uniform(params.arena_min, params.arena_max))
    t = float(rng.uniform(*params.wall_thickness))
    rot = float(rng.uniform(-params.max_rotation, params.max_rotation)) if rng.random() < params.rotation_probability else 0.0
    kind = str(rng.choice(["spurs", "room", "corridor", "tee"]))
    along = lambda side: W if side in (0, 2) else H  # noqa: E731  length of a side
    across = lambda side: H if side in (0, 2) else W  # noqa: E731  distance to the opposite side
    walls = []
    if kind == "spurs":
        for _ in range(int(rng.integers(2, 4))):
            side = int(rng.integers(4))
            u = float(rng.uniform(1.2, along(side) - 1.2))
            walls.append(spur(side, u, float(rng.uniform(1.2, min(2.4, 0.5 * across(side)))), W, H, t))
    elif kind == "room":
        side = int(rng.integers(4))
        depth = float(rng.uniform(1.6, 2.2))
        L = along(side)
        door = float(rng.uniform(1.0, 1.3))
        if rng.random() < 0.5:  # door at one end
            if rng.random() < 0.5:
                walls.append(parallel(side, depth, -0.03, L - door, W, H, t))
            else:
                walls.append(parallel(side, depth, door, L + 0.03, W, H, t))
        else:  # door in the middle
            p = float(rng.uniform(1.2, L - 1.2 - door))
            walls.append(parallel(side, depth, -0.03, p, W, H, t))
            walls.append(parallel(side, depth, p + door, L + 0.03, W, H, t))
        if rng.random() < 0.7:  # a spur on the far side of the room wall
            opp = (side + 2) % 4
            room_left = across(side) - depth
            walls.append(spur(opp, float(rng.uniform(1.2, along(opp) - 1.2)),
                               float(rng.uniform(0.9, max(1.0, room_left - 1.4))), W, H, t))
    elif kind == "corridor":
        side = int(rng.integers(4))
        depth = float(rng.uniform(1.2, 1.7))
        L = along(side)
        a = float(rng.uniform(1.0, 1.6))
        b = float(rng.uniform(L - 1.6, L - 1.0))
        walls.append(parallel(side, depth, a, b, W, H, t))
        if rng.random() < 0.7:
            opp = (side + 2) % 4
            walls.append(spur(opp, float(rng.uniform(1.2, along(opp) - 1.2)),
                               float(rng.uniform(0.9, max(1.0, across(side) - depth - 1.4))), W, H, t))
    else:  # tee: a spur with a crossbar at its tip, and another spur
        side = int(rng.integers(4))
        u = float(rng.uniform(2.0, along(side) - 2.0))
        length = float(rng.uniform(1.3, min(2.2, 0.5 * across(side))))
        walls.append(spur(side, u, length, W, H, t))
        half = float(rng.uniform(0.5, 0.8))
        walls.append(parallel(side, length, u - half, u + half, W, H, t))
        opp = (side + 2) % 4
        walls.append(spur(opp, float(rng.uniform(1.2, along(opp) - 1.2)),
                           float(rng.uniform(0.9, max(1.0, across(side) - length - 1.5))), W, H, t))
    return Layout(W, H, t, rot, tuple(outer_walls(W, H, t) + walls), kind)


def _rect_distance(x: float, y: float, rect) -> float:
    x0, y0, x1, y1 = rect
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def add_posts(rng: np.random.Generator, layout: Layout, hard: HardParams = HardParams()) -> Layout:
    """The layout with free-standing posts (round pillars and square posts, ``hard.posts`` of
    them) in open floor, each ``hard.post_clearance`` clear of every wall and other post."""
    posts = []
    want = int(rng.integers(hard.posts[0], hard.posts[1] + 1))
    for _ in range(60 * want):
        if len(posts) == want:
            break
        r = float(rng.uniform(*hard.post_radius))
        square = bool(rng.random() < hard.square_probability)
        x = float(rng.uniform(0.6, layout.width - 0.6))
        y = float(rng.uniform(0.6, layout.height - 0.6))
        reach = r * (math.sqrt(2.0) if square else 1.0) + hard.post_clearance
        if any(_rect_distance(x, y, w) < reach for w in layout.walls):
            continue
        if any(math.hypot(x - px, y - py) < reach + pr + hard.post_clearance for px, py, pr, _ in posts):
            continue
        posts.append((round(x, 3), round(y, 3), round(r, 3), square))
    return Layout(layout.width, layout.height, layout.thickness, layout.rotation, layout.walls,
                  layout.kind + "+posts", tuple(posts))


def rasterise(layout: Layout, params: GeneratorParams = GeneratorParams()) -> OccupancyGrid:
    """Draw a layout into an occupancy grid (map_server image values: 0 wall, 254 free, 205 unknown).

    The grid's origin has yaw 0 (like a SLAM map): the layout's rotation is in the raster itself.
    """
    res = params.resolution
    W, H, t, rot = layout.width, layout.height, layout.thickness, layout.rotation
    c, s = abs(math.cos(rot)), abs(math.sin(rot))
    ex = (c * (W + 2 * t) + s * (H + 2 * t)) / 2 + params.margin
    ey = (s * (W + 2 * t) + c * (H + 2 * t)) / 2 + params.margin
    half_c, half_r = int(math.ceil(ex / res)), int(math.ceil(ey / res))
    cols, rows = 2 * half_c, 2 * half_r
    origin = (float(f"{-half_c * res:.6g}"), float(f"{-half_r * res:.6g}"), 0.0)
    img = np.full((rows, cols), 205, dtype=np.uint8)
    shift = 8

    def poly(x0, y0, x1, y1):
        xs, ys = layout.to_world(np.array([x0, x1, x1, x0]), np.array([y0, y0, y1, y1]))
        col = (xs - origin[0]) / res - 0.5  # OpenCV pixel centres are integers
        row = rows - (ys - origin[1]) / res - 0.5
        return np.round(np.stack([col, row], axis=1) * (1 << shift)).astype(np.int32)

    cv2.fillPoly(img, [poly(0.0, 0.0, W, H)], 254, lineType=cv2.LINE_8, shift=shift)
    cv2.fillPoly(img, [poly(*w) for w in layout.walls], 0, lineType=cv2.LINE_8, shift=shift)
    for px, py, pr, square in layout.posts:
        if square:  # a square post, edges along the layout's axes
            cv2.fillPoly(img, [poly(px - pr, py - pr, px + pr, py + pr)], 0, lineType=cv2.LINE_8, shift=shift)
        else:  # a round pillar
            wx, wy = layout.to_world(px, py)
            centre = (int(round(((float(wx) - origin[0]) / res - 0.5) * (1 << shift))),
                      int(round((rows - (float(wy) - origin[1]) / res - 0.5) * (1 << shift))))
            cv2.circle(img, centre, int(round(pr / res * (1 << shift))), 0, thickness=-1, lineType=cv2.LINE_8,
                       shift=shift)
    data = grey_to_occupancy(img)
    return OccupancyGrid(data=data, resolution=res, origin=origin, source="<generated>")


# ---------------------------------------------------------------------------------------- free space


def robot_space(grid: OccupancyGrid, cylinders=(), *, clearance: float = ROBOT_RADIUS + 0.05,
                base: np.ndarray | None = None) -> np.ndarray:
    """Cells where the centre of a disc robot keeps ``clearance`` (m) from every non-free cell and
    from every cylinder ``(x, y, radius)``: the free space eroded by the robot. ``base``: that
    space without the cylinders when the caller has it (a large map: one distance transform)."""
    res = grid.resolution
    if base is None:
        dist = ndimage.distance_transform_edt(grid.free)  # cells, centre to the nearest non-free centre
        ok = (dist - 0.5) * res >= clearance
    else:
        ok = base.copy()
    for x, y, r in cylinders:  # each cylinder only in the window it can reach
        r0, c0 = grid.world_to_cell(x, y)
        k = int(math.ceil((r + clearance) / res)) + 2
        rlo, rhi = max(r0 - k, 0), min(r0 + k + 1, grid.rows)
        clo, chi = max(c0 - k, 0), min(c0 + k + 1, grid.cols)
        if rlo >= rhi or clo >= chi:
            continue
        rr, cc = np.mgrid[rlo:rhi, clo:chi]
        xs, ys = grid.cell_to_world(rr, cc)
        ok[rlo:rhi, clo:chi] &= np.hypot(xs - x, ys - y) - r >= clearance
    return ok


def components(space: np.ndarray) -> tuple[np.ndarray, int]:
    """The connected components of a robot space: labels and their count."""
    return ndimage.label(space)


def label_at(grid: OccupancyGrid, labels: np.ndarray, x: float, y: float) -> int:
    """The component label at a world point (0: outside the grid or not in the space)."""
    r, c = grid.world_to_cell(x, y)
    if not grid.in_bounds(r, c):
        return 0
    return int(labels[r, c])


def layout_ok(grid: OccupancyGrid, params: GeneratorParams = GeneratorParams()) -> bool:
    """One connected robot space, and no sizeable region behind a passage narrower than 2 x comfort."""
    _, n = components(robot_space(grid, clearance=params.robot_clearance))
    if n != 1:
        return False
    labels, n = components(robot_space(grid, clearance=params.comfort_radius))
    if n == 0:
        return False
    sizes = np.bincount(labels.ravel())[1:]
    return sizes.max() >= 0.97 * sizes.sum()
