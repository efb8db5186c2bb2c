"""Walls from an occupancy grid: occupied cells merged into few boxes, boxes grouped into bodies.

A 1165x945 SLAM map has ~100k occupied cells; one body per cell would make pybullet's
broadphase and TinyRenderer crawl. Cells are merged greedily into maximal rectangles (runs along
rows, then runs of identical spans down the columns), and the rectangles are grouped into
compound bodies by spatial tile so each body's bounding box stays tight.
"""

from __future__ import annotations

import numpy as np


def merge_rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of a boolean mask with disjoint axis-aligned rectangles.

    Returns:
        A list of ``(row0, col0, row1, col1)`` half-open cell ranges; their union is the mask.
    """
    mask = np.asarray(mask, dtype=bool)
    rows, cols = mask.shape
    rects: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}  # (c0, c1) -> start row
    padded = np.zeros((rows, cols + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    edges = np.diff(padded, axis=1)
    for r in range(rows + 1):
        if r < rows:
            starts = np.flatnonzero(edges[r] == 1)
            ends = np.flatnonzero(edges[r] == -1)
            runs = set(zip(starts.tolist(), ends.tolist()))
        else:
            runs = set()
        for span in list(open_runs):
            if span not in runs:
                rects.append((open_runs.pop(span), span[0], r, span[1]))
        for span in runs:
            if span not in open_runs:
                open_runs[span] = r
    return rects


def group_rectangles(rects, *, tile_cells: int, max_per_body: int = 16) -> list[list[tuple[int, int, int, int]]]:
    """Group rectangles into bodies by the tile of their centre (tile_cells x tile_cells).

    pybullet keeps at most 16 children in one compound shape (MAX_COMPOUND_COLLISION_SHAPES) and
    silently drops the rest, so a body holds at most ``max_per_body`` = 16 rectangles.
    """
    groups: dict[tuple[int, int], list] = {}
    for rc in rects:
        r0, c0, r1, c1 = rc
        key = (((r0 + r1) // 2) // tile_cells, ((c0 + c1) // 2) // tile_cells)
        groups.setdefault(key, []).append(rc)
    out = []
    for key in sorted(groups):
        g = groups[key]
        for i in range(0, len(g), max_per_body):
            out.append(g[i:i + max_per_body])
    return out


def build_walls(client, grid, *, height: float, colour=(0.82, 0.80, 0.76, 1.0), tile_m: float = 1.0) -> list[int]:
    """Create the wall bodies in a pybullet client; returns their body ids.

    Each body is a static compound of boxes (collision and visual), extruded from z = 0 to
    ``height``. Cell (row, col) spans exactly its square in the map frame, rotated origins included.
    """
    import math

    from sim._bullet import pb

    rects = merge_rectangles(grid.occupied)
    tile = max(1, int(round(tile_m / grid.resolution)))
    res = grid.resolution
    yaw = grid.origin[2]
    quat = pb.getQuaternionFromEuler((0.0, 0.0, yaw))
    bodies = []
    for group in group_rectangles(rects, tile_cells=tile):
        # body frame: the group's first rectangle centre; boxes placed relative to it
        centres = []
        halves = []
        for r0, c0, r1, c1 in group:
            cx, cy = grid.grid_to_world_continuous((r0 + r1) / 2.0, (c0 + c1) / 2.0)
            centres.append((float(cx), float(cy)))
            halves.append(((c1 - c0) * res / 2.0, (r1 - r0) * res / 2.0, height / 2.0))
        bx, by = centres[0]
        c, s = math.cos(-yaw), math.sin(-yaw)
        local = [(c * (x - bx) - s * (y - by), s * (x - bx) + c * (y - by), 0.0) for x, y in centres]
        n = len(group)
        col = pb.createCollisionShapeArray([pb.GEOM_BOX] * n, halfExtents=halves, collisionFramePositions=local,
                                           physicsClientId=client)
        vis = pb.createVisualShapeArray([pb.GEOM_BOX] * n, halfExtents=halves, visualFramePositions=local,
                                        physicsClientId=client)
        body = pb.createMultiBody(0.0, col, vis, basePosition=(bx, by, height / 2.0), baseOrientation=quat,
                                  physicsClientId=client)
        pb.changeVisualShape(body, -1, rgbaColor=colour, physicsClientId=client)
        bodies.append(body)
    return bodies
