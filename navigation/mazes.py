"""Synthetic test and benchmark maps."""

from __future__ import annotations

import numpy as np

from navigation.grid import FREE, OCCUPIED, OccupancyGrid


def s_maze(*, resolution: float = 0.05) -> OccupancyGrid:
    """The S-maze of the planner benchmark: 200 x 200 cells, a one-cell border and walls at
    x = 50 (y 0-150), x = 100 (y 50-200) and x = 150 (y 0-150), in cells with y up; the map
    origin is (0, 0), so cell (x, y) has its centre at ((x + 0.5) * res, (y + 0.5) * res).
    The benchmark plans from cell (10, 10) to cell (190, 190)."""
    n = 200
    occ = np.zeros((n, n), dtype=bool)  # indexed [y, x], y up
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[0:150, 50] = True
    occ[50:200, 100] = True
    occ[0:150, 150] = True
    data = np.where(occ[::-1], OCCUPIED, FREE).astype(np.int8)  # row 0 is the largest y
    return OccupancyGrid(data=data, resolution=resolution, origin=(0.0, 0.0, 0.0), source="<s-maze>")


def s_maze_task(*, resolution: float = 0.05) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Start and goal poses (map frame) of the S-maze benchmark: cells (10, 10) and (190, 190)."""
    c = lambda i: (i + 0.5) * resolution  # noqa: E731
    return (c(10), c(10), np.pi / 2), (c(190), c(190), 0.0)
