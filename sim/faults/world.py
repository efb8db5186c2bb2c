"""World faults (``GROUPS['world']``): blocked_path, boxes that appear ahead of the robot."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Box:
    body: int
    x: float
    y: float
    half: float
    until: float


class WorldFaults:
    """The world faults: boxes put in the robot's way and taken away again.

    A part of ``FaultInjector`` (``sim/faults/injector.py``): the per-fault state (``self.s``, the
    episodes, queues and the rest, set up in its ``__init__``), ``inject``, ``_i`` and the free
    places are there.
    """

    def _blocked_path(self, robot, t: float) -> None:
        from sim._bullet import pb

        c = self.sim.client
        ep = self._episodes["blocked_path"]
        if ep.update(t) is not None:
            self._box_wanted, self._box_next_try = True, t
        for b in list(self._boxes):
            if t >= b.until:
                pb.removeBody(b.body, physicsClientId=c)
                self._boxes.remove(b)
                self.sim.scene.boxes.remove(b.body)
                robot._obstacles.discard(b.body)
                self.inject(t, "blocked_path", f"box at ({b.x:.2f}, {b.y:.2f}) gone", count=False)
        if ep.current is None:
            self._box_wanted = False
        if not self._box_wanted or t < self._box_next_try:
            return
        self._box_next_try = t + 1.0  # no place now: try again in a second
        rng = self.s["blocked_path"].rng
        half = float(rng.uniform(0.15, 0.25))
        x, y, yaw = robot._true_pose()
        region = self._robot_region(robot)
        w = self.sim.world
        mounts = [w.wall_mount(p.at) for p in (*w.people, *w.rings, *w.posters)]
        for _ in range(12):
            dist = float(rng.uniform(1.0, 2.0))
            lat = float(rng.uniform(-0.3, 0.3))
            bx = x + dist * math.cos(yaw) - lat * math.sin(yaw)
            by = y + dist * math.sin(yaw) + lat * math.cos(yaw)
            if not region or not self._place_ok(robot, bx, by, half * math.sqrt(2), region=region, margin=0.05):
                continue
            if any(math.hypot(bx - m.x, by - m.y) < 0.8 + half for m in mounts):
                continue
            if not self._line_free(robot, x, y, bx, by, half):
                continue
            body = self.sim.add_box((bx, by), half, yaw)
            robot._obstacles.add(body)
            until = ep.current[1]
            self._boxes.append(Box(body, bx, by, half, until))
            self._box_wanted = False
            self.inject(t, "blocked_path", f"box {2 * half:.2f} m at ({bx:.2f}, {by:.2f}), {dist:.2f} m ahead, "
                                           f"until {until:.1f} s")
            return

    def _line_free(self, robot, x0: float, y0: float, x1: float, y1: float, half: float) -> bool:
        g = self.sim.world.grid
        dist, _ = self._region(robot)
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / (g.resolution / 2)))
        for s in np.linspace(0.0, 1.0, n):
            r, c = g.world_to_cell(x0 + s * (x1 - x0), y0 + s * (y1 - y0))
            if not g.in_bounds(r, c) or dist[r, c] < 0.0:
                return False
        for w in self.sim.scene.wells:  # the segment must not pass through a well
            dx, dy = x1 - x0, y1 - y0
            L2 = dx * dx + dy * dy
            s = max(0.0, min(1.0, ((w.x - x0) * dx + (w.y - y0) * dy) / L2)) if L2 > 0 else 0.0
            if math.hypot(x0 + s * dx - w.x, y0 + s * dy - w.y) < w.radius + half:
                return False
        return True
