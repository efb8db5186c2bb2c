"""The laser scanner cast on the true geometry at the laser's height, instead of pybullet rays.

The scan plane is horizontal (z = ``height``); every beam is a ray in that plane. What it can hit
is the cross-section of the scene's collision geometry with the plane:

- **Walls** are the occupied cells of the map extruded from the floor to the wall height
  (``sim/walls.py`` builds exactly those boxes, merged into rectangles), so a beam walks the grid
  cell by cell (an exact traversal, Amanatides & Woo) and stops where it enters the first
  occupied cell.
- **Every other body** with a collision shape (wells, rings, the robot's own tine, the boxes of
  the ``blocked_path`` fault, coins, and anything added later) is sliced by the plane shape by
  shape, in its current pose: a box gives a convex polygon (the plane's intersection with its
  12 edges), a vertical cylinder or a sphere gives a circle. Bodies appear and disappear
  (``refresh``); static ones (mass 0) are sliced once per pose, moving ones every scan, after a
  bounding-sphere test.
- A shape whose cross-section is not modelled (a tilted cylinder, a mesh, a capsule) cutting the
  plane makes ``fractions`` return None for that scan, and the caller falls back to pybullet's
  ``rayTestBatch`` (a tumbling coin in the plane, in practice).

The answer is pybullet's: the hit fraction along the segment from the beam's start to its end
(1.0 where nothing is hit). A beam that starts inside a shape (the robot pressed against a wall)
is blocked at once (fraction 0); pybullet answers 0 or misses that shape, depending on the depth. ``tests/sim/test_laser.py`` checks the model
against ``rayTestBatch`` from random poses on the default world and on real ROS maps.

Coordinates: map frame (m); the grid's own frame follows ``navigation.grid`` (map_server
semantics: cell ``(row, col)``, row 0 at the largest y, origin yaw honoured).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from navigation.grid import OccupancyGrid  # (importing navigation also points numba's cache, see navigation/__init__)

ELLIPSE_TOLERANCE = 1e-4  # m: a nearly upright cylinder's section counts as a circle within this
_BOX, _CYLINDER, _SPHERE = 3, 4, 2  # pybullet GEOM_* codes (GEOM_SPHERE = 2, GEOM_BOX = 3, GEOM_CYLINDER = 4)
_EDGES = np.array([(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)],
                  dtype=np.int64)
_SIGNS = np.array([(sx, sy, sz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)


# ----------------------------------------------------------------------------- compiled kernels
@njit(cache=True)
def _cast_grid(sx, sy, dx, dy, length, occ, ox, oy, oc, os_, res, out):
    """For each beam (start ``(sx, sy)``, unit direction ``(dx, dy)``, ``length`` m), the distance
    (m) to where it enters the first occupied cell of ``occ`` (uint8, 1 = wall; 0 where it starts
    in one); ``inf`` where none within ``length``. Writes ``out``."""
    rows, cols = occ.shape
    for k in range(sx.shape[0]):
        out[k] = np.inf
        px, py = sx[k] - ox, sy[k] - oy
        u0 = (oc * px + os_ * py) / res
        v0 = (-os_ * px + oc * py) / res
        du = (oc * dx[k] + os_ * dy[k]) / res
        dv = (-os_ * dx[k] + oc * dy[k]) / res
        # clip [0, length] to the grid's box [0, cols] x [0, rows]
        t_lo, t_hi = 0.0, length
        if du != 0.0:
            ta, tb = (0.0 - u0) / du, (cols - u0) / du
            if ta > tb:
                ta, tb = tb, ta
            t_lo, t_hi = max(t_lo, ta), min(t_hi, tb)
        elif u0 < 0.0 or u0 >= cols:
            continue
        if dv != 0.0:
            ta, tb = (0.0 - v0) / dv, (rows - v0) / dv
            if ta > tb:
                ta, tb = tb, ta
            t_lo, t_hi = max(t_lo, ta), min(t_hi, tb)
        elif v0 < 0.0 or v0 >= rows:
            continue
        if t_lo > t_hi:
            continue
        uu, vv = u0 + t_lo * du, v0 + t_lo * dv
        i = min(max(int(math.floor(uu)), 0), cols - 1)
        j = min(max(int(math.floor(vv)), 0), rows - 1)
        step_i = 1 if du > 0.0 else -1
        step_j = 1 if dv > 0.0 else -1
        t_next_u = ((i + 1 if du > 0.0 else i) - u0) / du if du != 0.0 else np.inf
        t_next_v = ((j + 1 if dv > 0.0 else j) - v0) / dv if dv != 0.0 else np.inf
        t = t_lo
        while True:
            if occ[rows - 1 - j, i]:
                out[k] = t
                break
            if t_next_u < t_next_v:
                t = t_next_u
                i += step_i
                if i < 0 or i >= cols:
                    break
                t_next_u = ((i + 1 if du > 0.0 else i) - u0) / du
            else:
                t = t_next_v
                j += step_j
                if j < 0 or j >= rows:
                    break
                t_next_v = ((j + 1 if dv > 0.0 else j) - v0) / dv
            if t > t_hi:
                break


@njit(cache=True, inline="always")
def _cast_polygon(px, py, ex, ey, verts, offsets, bounds, p, best, lim):
    """One beam against convex polygon ``p`` (Cyrus-Beck clipping): the new ``(best, lim)``."""
    # bounding circle: skip polygons the beam cannot reach
    cx, cy, r = bounds[p, 0] - px, bounds[p, 1] - py, bounds[p, 2]
    along = cx * ex + cy * ey
    if along + r < 0.0 or along - r > lim:
        return best, lim
    perp = cx * ey - cy * ex
    if perp > r or perp < -r:
        return best, lim
    t_in, t_out = -np.inf, np.inf
    a, b = offsets[p], offsets[p + 1]
    hit = True
    for q in range(a, b):
        q1 = q + 1 if q + 1 < b else a
        vx, vy = verts[q, 0], verts[q, 1]
        nx, ny = verts[q1, 1] - vy, -(verts[q1, 0] - vx)  # outward normal (CCW polygon)
        num = nx * (vx - px) + ny * (vy - py)
        den = nx * ex + ny * ey
        if den == 0.0:
            if num < 0.0:
                hit = False
                break
        elif den < 0.0:
            tt = num / den
            if tt > t_in:
                t_in = tt
        else:
            tt = num / den
            if tt < t_out:
                t_out = tt
        if t_in > t_out:
            hit = False
            break
    if hit and t_in <= t_out and t_out >= 0.0:
        tt = max(t_in, 0.0)
        if tt < lim:
            best = tt
            lim = tt
    return best, lim


@njit(cache=True)
def _cast_shapes(sx, sy, dx, dy, length, verts, offsets, bounds, groups, group_polys, circles, out):
    """Lower ``out`` (distances, m) to the nearest hit on convex polygons (``verts[offsets[p]:
    offsets[p + 1]]``, counter-clockwise, bounding circles ``bounds[p] = (cx, cy, r)``), gathered in
    groups (polygons ``group_polys[g, 0]`` to ``group_polys[g, 1]`` within the circle ``groups[g]``),
    and circles ``(cx, cy, r)``, within ``length``. A beam starting inside a shape hits it at 0."""
    for k in range(sx.shape[0]):
        px, py, ex, ey = sx[k], sy[k], dx[k], dy[k]
        best = out[k]
        lim = min(best, length)
        for g in range(groups.shape[0]):
            cx, cy, r = groups[g, 0] - px, groups[g, 1] - py, groups[g, 2]
            along = cx * ex + cy * ey
            if along + r < 0.0 or along - r > lim:
                continue
            perp = cx * ey - cy * ex
            if perp > r or perp < -r:
                continue
            for p in range(group_polys[g, 0], group_polys[g, 1]):
                best, lim = _cast_polygon(px, py, ex, ey, verts, offsets, bounds, p, best, lim)
        for c in range(circles.shape[0]):
            cx, cy, r = px - circles[c, 0], py - circles[c, 1], circles[c, 2]
            cc = cx * cx + cy * cy - r * r
            if cc < 0.0:  # starts inside
                best = 0.0
                lim = 0.0
                continue
            b2 = cx * ex + cy * ey
            disc = b2 * b2 - cc
            if disc < 0.0:
                continue
            tt = -b2 - math.sqrt(disc)
            if tt >= 0.0 and tt < lim:
                best = tt
                lim = tt
        out[k] = best


def _warm_up() -> None:
    """Compile (or load from numba's cache) both kernels now, not at the first scan."""
    one = np.zeros(1)
    out = np.empty(1)
    _cast_grid(one, one, one + 1.0, one, 1.0, np.zeros((1, 1), np.uint8), 0.0, 0.0, 1.0, 0.0, 1.0, out)
    _cast_shapes(one, one, one + 1.0, one, 1.0, *_EMPTY, np.zeros((0, 3)), out)


def _quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def slice_boxes(centres: np.ndarray, rots: np.ndarray, halves: np.ndarray, height: float) -> list[np.ndarray]:
    """Cross-sections of boxes with the plane z = ``height``: one counter-clockwise convex polygon
    ``(n, 2)`` per box the plane cuts (boxes merely touching it give none).

    Args:
        centres: ``(S, 3)`` box centres (m); rots: ``(S, 3, 3)`` box-to-world rotations;
        halves: ``(S, 3)`` half extents (m).
    """
    reach = (np.abs(rots[:, 2, :]) * halves).sum(axis=1)  # half the box's extent along z
    cut = np.abs(height - centres[:, 2]) < reach
    out = []
    for s in np.flatnonzero(cut):
        corners = centres[s] + (_SIGNS * halves[s]) @ rots[s].T  # (8, 3)
        z = corners[:, 2] - height
        za, zb = z[_EDGES[:, 0]], z[_EDGES[:, 1]]
        cross = (za < 0) != (zb < 0)
        if not cross.any():
            continue
        a, b = corners[_EDGES[cross, 0]], corners[_EDGES[cross, 1]]
        f = (za[cross] / (za[cross] - zb[cross]))[:, None]
        pts = (a + f * (b - a))[:, :2]
        c = pts.mean(axis=0)
        order = np.argsort(np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0]), kind="stable")
        poly = pts[order]
        # drop repeated points (an edge through a corner of the plane section)
        keep = np.ones(len(poly), dtype=bool)
        keep[1:] = np.hypot(*(np.diff(poly, axis=0).T)) > 1e-12
        if keep[-1] and len(poly) > 1 and np.hypot(*(poly[-1] - poly[0])) <= 1e-12:
            keep[-1] = False
        poly = poly[keep]
        if len(poly) >= 3:
            out.append(poly)
    return out


def _pack(polys: list[np.ndarray]):
    """Polygons as the kernel's arrays: ``(verts (V, 2), counts (P,), bounds (P, 3), groups (G, 3),
    group_polys (G, 2))``; ``bounds`` are the polygons' bounding circles ``(cx, cy, r)``, and the
    polygons make one group (G = 1) inside the circle ``groups[0]``."""
    if not polys:
        return _EMPTY
    counts = np.array([len(p) for p in polys], dtype=np.int64)
    verts = np.concatenate(polys)
    bounds = np.empty((len(polys), 3))
    for k, p in enumerate(polys):
        ctr = p.mean(axis=0)
        bounds[k, :2] = ctr
        bounds[k, 2] = np.sqrt(((p - ctr) ** 2).sum(axis=1)).max() * (1 + 1e-9) + 1e-12
    ctr = bounds[:, :2].mean(axis=0)
    r = (np.hypot(bounds[:, 0] - ctr[0], bounds[:, 1] - ctr[1]) + bounds[:, 2]).max() * (1 + 1e-9) + 1e-12
    return verts, counts, bounds, np.array([[ctr[0], ctr[1], r]]), np.array([[0, len(polys)]], dtype=np.int64)


def _concat(packs):
    """Polygon packs of several bodies as one (the groups' polygon indices shifted)."""
    packs = [p for p in packs if len(p[1])]
    if not packs:
        return _EMPTY
    if len(packs) == 1:
        return packs[0]
    shift = np.cumsum([0] + [len(p[1]) for p in packs[:-1]])
    return (np.concatenate([p[0] for p in packs]), np.concatenate([p[1] for p in packs]),
            np.concatenate([p[2] for p in packs]), np.concatenate([p[3] for p in packs]),
            np.concatenate([p[4] + k for p, k in zip(packs, shift)]))


_EMPTY = (np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3)),
          np.zeros((0, 2), dtype=np.int64))


class _Part:
    """The collision shapes of one link of one body, in the link's (inertial) frame."""

    def __init__(self, body: int, link: int, shapes):
        self.body, self.link = body, link
        self.boxes_pos, self.boxes_rot, self.boxes_half = [], [], []
        self.cylinders: list[tuple[np.ndarray, np.ndarray, float, float]] = []  # pos, rot, radius, half height
        self.spheres: list[tuple[np.ndarray, float]] = []
        self.other: list[tuple[np.ndarray, float]] = []  # unmodelled: pos, bounding radius
        reach = 0.0
        for sh in shapes:
            geom, dims, lp, lo = sh[2], sh[3], np.array(sh[5], float), sh[6]
            rot = _quat_matrix(lo)
            if geom == _BOX:
                half = np.array(dims, float) / 2
                self.boxes_pos.append(lp)
                self.boxes_rot.append(rot)
                self.boxes_half.append(half)
                reach = max(reach, float(np.linalg.norm(lp) + np.linalg.norm(half)))
            elif geom == _CYLINDER:
                h, r = float(dims[0]), float(dims[1])
                self.cylinders.append((lp, rot, r, h / 2))
                reach = max(reach, float(np.linalg.norm(lp) + math.hypot(r, h / 2)))
            elif geom == _SPHERE:
                r = float(dims[0])
                self.spheres.append((lp, r))
                reach = max(reach, float(np.linalg.norm(lp) + r))
            else:
                rad = max(float(v) for v in dims) if len(dims) else 1.0
                rad = rad if rad > 0 else 1.0
                self.other.append((lp, rad))
                reach = max(reach, float(np.linalg.norm(lp) + rad))
        self.reach = reach
        if self.boxes_pos:
            self.boxes_pos = np.array(self.boxes_pos)
            self.boxes_rot = np.array(self.boxes_rot)
            self.boxes_half = np.array(self.boxes_half)

    def section(self, pos, orn, height: float):
        """``(polygons, circles, unmodelled)`` of this part's cross-section in pose ``(pos, orn)``."""
        dz = height - pos[2]
        if dz > self.reach or dz < -self.reach:
            return (), (), False
        x, y, z, w = orn
        row2 = (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y))  # world z of the local axes
        polys, circles = (), []
        if len(self.boxes_pos):
            zc = pos[2] + self.boxes_pos @ np.asarray(row2)
            reach = (np.abs(np.asarray(row2) @ self.boxes_rot) * self.boxes_half).sum(axis=1)
            if (np.abs(height - zc) < reach).any():
                rl = _quat_matrix(orn)
                centres = np.asarray(pos, float) + self.boxes_pos @ rl.T
                polys = slice_boxes(centres, rl @ self.boxes_rot, self.boxes_half, height)
        for lp, rot, r, hh in self.cylinders:
            cz = pos[2] + row2[0] * lp[0] + row2[1] * lp[1] + row2[2] * lp[2]
            az = row2[0] * rot[0, 2] + row2[1] * rot[1, 2] + row2[2] * rot[2, 2]
            side = math.sqrt(max(0.0, 1 - az * az))
            if abs(height - cz) >= abs(az) * hh + side * r:
                continue
            # an upright cylinder cuts the plane in a circle; one tilted by a few milliradians (the
            # robot's base rocking) in an ellipse within ELLIPSE_TOLERANCE of the circle through
            # the axis point; anything else (a tumbling coin), or a cut through a cap, is not modelled
            if abs(height - cz) + side * r >= abs(az) * hh or r * (1 / abs(az) - 1) > ELLIPSE_TOLERANCE:
                return (), (), True
            rl = _quat_matrix(orn)
            c = np.asarray(pos, float) + rl @ lp
            axis = rl @ rot[:, 2]
            c = c + axis * ((height - c[2]) / axis[2])
            circles.append((float(c[0]), float(c[1]), r))
        for lp, r in self.spheres:
            c = np.asarray(pos, float) + _quat_matrix(orn) @ lp
            d = height - c[2]
            if abs(d) < r:
                circles.append((float(c[0]), float(c[1]), math.sqrt(r * r - d * d)))
        for lp, rad in self.other:
            cz = pos[2] + row2[0] * lp[0] + row2[1] * lp[1] + row2[2] * lp[2]
            if abs(height - cz) < rad:
                return (), (), True
        return polys, circles, False


class PlaneLaser:
    """Beams in the horizontal plane z = ``height`` against the scene's true geometry.

    Args:
        client: the pybullet client.
        height: the scan plane's height (m).
        grid: the map (``navigation.grid.OccupancyGrid``) the walls were built from.
        wall_height: the walls' height (m); walls lower than the plane are not seen.
        wall_bodies: the wall bodies' ids (they are cast on the grid, not sliced).
    """

    def __init__(self, client: int, *, height: float, grid: OccupancyGrid, wall_height: float, wall_bodies):
        from sim._bullet import pb

        self._pb = pb
        self._client = client
        self.height = float(height)
        self._walls = set(int(b) for b in wall_bodies)
        self._occ = np.ascontiguousarray(grid.occupied if wall_height > self.height else np.zeros(grid.shape, bool),
                                         dtype=np.uint8)
        ox, oy, oyaw = grid.origin
        self._grid = (float(ox), float(oy), math.cos(oyaw), math.sin(oyaw), float(grid.resolution))
        self._parts: dict[int, list[_Part]] = {}  # body -> parts
        self._static: dict[int, bool] = {}
        self._static_pack = None  # the static bodies' (polygon pack, circles), sliced once
        self._signature = None
        self.fallbacks = 0  # scans handed back to rayTestBatch (unmodelled shape in the plane)
        self.refresh()
        _warm_up()

    # ------------------------------------------------------------------ bodies
    def refresh(self, signature=None) -> None:
        """Pick up bodies that appeared or went away. ``signature``: anything that changes when the
        set of bodies does (None: re-read pybullet's body list now)."""
        pb, c = self._pb, self._client
        n = pb.getNumBodies(physicsClientId=c)
        sig = (n, signature)
        if sig == self._signature:
            return
        self._signature = sig
        self._static_pack = None  # sliced again (a removed body's id may come back as another body)
        ids = {pb.getBodyUniqueId(i, physicsClientId=c) for i in range(n)} - self._walls
        for gone in set(self._parts) - ids:
            del self._parts[gone]
            self._static.pop(gone, None)
        for b in sorted(ids - set(self._parts)):
            self._register(b)

    def _register(self, body: int) -> None:
        pb, c = self._pb, self._client
        parts = []
        massless = pb.getDynamicsInfo(body, -1, physicsClientId=c)[0] == 0.0
        for link in range(-1, pb.getNumJoints(body, physicsClientId=c)):
            shapes = pb.getCollisionShapeData(body, link, physicsClientId=c)
            if link >= 0:
                massless = massless and pb.getDynamicsInfo(body, link, physicsClientId=c)[0] == 0.0
                massless = massless and pb.getJointInfo(body, link, physicsClientId=c)[2] == pb.JOINT_FIXED
            if shapes:
                parts.append(_Part(body, link, shapes))
        self._parts[body] = parts
        self._static[body] = massless

    def _link_pose(self, body: int, link: int):
        pb, c = self._pb, self._client
        if link < 0:
            return pb.getBasePositionAndOrientation(body, physicsClientId=c)
        ls = pb.getLinkState(body, link, computeForwardKinematics=1, physicsClientId=c)
        return ls[0], ls[1]

    def _body_section(self, body: int):
        """``(polygon pack, circles)`` of one body now, or None where it is not modelled."""
        polys, circles = [], []
        for part in self._parts[body]:
            pos, orn = self._link_pose(body, part.link)
            p, ci, unmodelled = part.section(pos, orn, self.height)
            if unmodelled:
                return None
            polys += p
            circles += ci
        return _pack(polys), circles

    def sections(self):
        """The current cross-section of every body but the walls: ``(polygon pack, circles (C, 3))``
        (see ``_pack``), or None where an unmodelled shape cuts the plane. Static bodies (mass 0,
        fixed links) are sliced once after each ``refresh`` that saw the bodies change."""
        if self._static_pack is None:
            packs, circles = [], []
            for body, parts in self._parts.items():
                if parts and self._static[body]:
                    sec = self._body_section(body)
                    if sec is None:
                        return None  # (not cached: tried again next scan)
                    packs.append(sec[0])
                    circles += sec[1]
            self._static_pack = (_concat(packs), circles)
        packs, circles = [], []
        for body, parts in self._parts.items():
            if parts and not self._static[body]:
                sec = self._body_section(body)
                if sec is None:
                    return None
                if len(sec[0][1]):
                    packs.append(sec[0])
                circles += sec[1]
        spack, scircles = self._static_pack
        pack = _concat([spack, *packs]) if packs else spack
        return pack, np.array(scircles + circles, dtype=np.float64).reshape(-1, 3)

    # ------------------------------------------------------------------ casting
    def distances(self, starts: np.ndarray, dirs: np.ndarray, length: float) -> np.ndarray | None:
        """Distances (m) from each beam's start along its unit direction to the first hit, ``inf``
        where none within ``length``; None where the scan needs pybullet (see the module).

        Args:
            starts: ``(N, 2)`` beam starts in the map frame (m); dirs: ``(N, 2)`` unit directions.
        """
        sec = self.sections()
        if sec is None:
            self.fallbacks += 1
            return None
        (verts, counts, bounds, groups, group_polys), circ = sec
        sx = np.ascontiguousarray(starts[:, 0], dtype=np.float64)
        sy = np.ascontiguousarray(starts[:, 1], dtype=np.float64)
        dx = np.ascontiguousarray(dirs[:, 0], dtype=np.float64)
        dy = np.ascontiguousarray(dirs[:, 1], dtype=np.float64)
        out = np.empty(len(sx))
        ox, oy, oc, os_, res = self._grid
        _cast_grid(sx, sy, dx, dy, float(length), self._occ, ox, oy, oc, os_, res, out)
        if len(counts) or len(circ):
            offsets = np.zeros(len(counts) + 1, dtype=np.int64)
            np.cumsum(counts, out=offsets[1:])
            _cast_shapes(sx, sy, dx, dy, float(length), verts, offsets, bounds, groups, group_polys, circ, out)
        return out

    def fractions(self, starts: np.ndarray, dirs: np.ndarray, length: float) -> np.ndarray | None:
        """Like pybullet's ``rayTestBatch`` hit fractions along ``start -> start + length * dir``
        (1.0 where nothing is hit), or None where the scan needs pybullet."""
        d = self.distances(starts, dirs, length)
        if d is None:
            return None
        return np.where(d < length, d / length, 1.0)
