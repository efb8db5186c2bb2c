"""Rings: detection on the depth image, position (ring centre, map frame), colour, and the pick
pose beside the wall.

A ring hangs with its plane parallel to the wall, its centre a few centimetres out from the wall
surface. Through its hole the camera sees the wall, which is *farther* than the ring: in depth the
hole is a far blob enclosed by a nearer annulus. A flat picture of a ring has no such hole (the
"hole" has the depth of the card), so it never passes.

The pipeline for one RGB-D pair (``RingDetector.detect``), after the report's section 2.4:

1. Cut far depth (``max_depth``, the original's 2.5 m) and take a 3x3 median (Kinect noise).
2. Blob detection of the hole: the near side of every depth jump larger than
   ``max(min_gap, gap_sigmas * sigma_z)`` is marked (sigma_z: the Kinect axial noise model);
   4-connected regions of the remaining pixels that do not touch the image border are the blob
   candidates (a hole is enclosed by its ring's near edge).
   A hole cut in pieces by a depth jump seen through it (a ring at a post's edge shows the post
   through part of its hole and the room through the rest) is a candidate too, its pieces joined.
3. Filters: the hole's size against the physical hole at the ring's depth, roundness (ellipse
   fill and aspect; a ring seen obliquely is an upright ellipse), the hole seen behind the ring
   by at least ``min_gap`` (rejects flat pictures), and the centre's height above the floor.
   A candidate that gives no ring is counted under its ``Rejection`` (``RingDetector.rejected``).
4. The distance-histogram mask: depths of the pixels around the hole in ``bins`` bins; the
   fullest bin, grown over neighbouring bins holding at least ``hist_keep`` of its count, and
   only in front of the hole's depth, is the ring mask (the report keeps the fullest bin; a ring
   seen at an angle spans several bins, so neighbouring full bins are kept too).
5. Position: the ray through the hole's centroid (the projection of the ring centre: a torus's
   silhouette is centrally symmetric), at the depth of the mask's area-weighted mean depth plus
   the mean depth of a tube's visible half (pi/4 of the tube radius). ``extra['distance']`` is the
   report's plain mean masked distance.
6. Colour: the mean RGB of the mask, labelled by the colour classifier.
7. Pick pose: the wall near the ring (``walls.wall_normal``: nearest wall cell, Hough line), its
   normal taken toward the camera (the side the ring was seen from: a ring on a wall is visible
   only from its own side); the base centre ``pick_distance`` out from the wall surface along the
   normal, aligned with the ring centre along the wall, heading along the wall so that the
   robot's right side (the arm) faces the wall. The pose must have ``clearance`` to every
   non-free cell and lie in the robot's connected free space; otherwise other distances within
   the arm's reach are tried, and failing those the detection has no approach pose.

Frames: pixels ``(u, v)`` = (column, row); optical, base and map frames as in
``perception.camera``; positions in metres, angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import cv2
import numpy as np
from scipy import ndimage

from perception import camera
from perception.walls import FreeSpace, WallParams, wall_normal
from robot_api.messages import CameraInfo, ObjectDetection
from robot_api.geometry import wrap_angle
from robot_api.platform import ROBOT_RADIUS

Pose = tuple[float, float, float]


# ================================================================================ parameters
@dataclass(frozen=True)
class RingParams:
    """Parameters of the ring detector (metres, pixels, radians).

    Attributes:
        max_depth: depth beyond this is cut (the original's 2.5 m: Kinect depth is poor farther).
        min_depth: nearer depth is ignored (the camera's own minimum range is 0.2 m).
        median: median filter size on depth (3 or 5; 0 for none).
        min_gap: smallest depth jump (m) that separates the ring from what is seen through its
            hole; also the least depth the hole must lie behind the ring. The simulator hangs
            rings 8 cm out from the wall (9.5 cm to the tube's front).
        gap_sigmas: the jump must also exceed this many sigma of the Kinect noise at that depth.
        ring_radius, tube_radius: the torus (centre-line radius, tube radius); the hole's
            radius is their difference.
        size_tolerance: the hole's height in pixels may differ from the expected
            ``2 (ring_radius - tube_radius) f / z`` by this fraction.
        edge_spread_margin: the ring's edge around the hole (its interquartile range of depth)
            may span ``2 (ring_radius + tube_radius) sin(tilt)`` plus this (m), the tilt's
            cosine being the hole's width / height; more is a nearer corner beside a farther
            surface (a ring half hidden by a wall's end), not one tube.
        min_aspect, max_aspect: hole width / height (a ring seen at 60 degrees off its axis
            shows a hole about 0.26 as wide as high).
        min_fill: hole area / (pi/4 w h) at least this (an ellipse fills 1).
        min_hole_pixels: smaller holes are ignored (a 2.5 m ring's hole is about 45 px).
        min_height, max_height: the ring centre's height above the floor (rings hang at 0.3 to
            0.5 m).
        bins: bins of the distance histogram (the original used 16 to 24).
        hist_keep: neighbouring bins with at least this fraction of the fullest bin's count are
            kept in the mask.
        min_mask_pixels: fewer ring pixels: no detection.
        pick_distance: base centre to the wall surface (m) at the pick pose; the tine reaches
            0.14 to 0.39 m right of the base centre and the ring centre hangs about 0.08 m out.
        pick_range: other distances from the wall (m) tried when ``pick_distance`` lacks
            clearance (all within the arm's reach).
        robot_radius, clearance_margin: the pick pose needs ``robot_radius + clearance_margin``
            of clearance to every non-free map cell.
        wall: parameters of the wall search (``walls.wall_normal``).
        max_wall_gap: a ring hangs on a wall: a detection whose centre is farther than this (m)
            from the wall behind it is dropped (the opening of a well, a gap between objects).
        annulus_sectors, annulus_missing, annulus_reach: a ring is verified as a ring: its
            surface (depth-continuous from the hole's edge, and nearer by ``min_gap`` than what
            the hole shows) holds pixels in all but ``annulus_missing`` of
            ``annulus_sectors`` angular sectors round the hole, within ``annulus_reach`` times
            the ring's outer radius (in the hole's elliptic coordinates). A slit in a ragged SLAM
            wall or between furniture legs, enclosed by noise, has its near surface on two sides.
        beyond_cut_sigmas: a hole with no depth within the cut shows, beyond it, something farther
            than the ring's edge by this many of the edge's own noise sigmas (and ``min_gap``).
        join_split_holes, min_union_part: the pieces of a hole split by a post's edge seen through
            it are joined (``hole_unions``), each of at least ``min_union_part`` pixels.
        classify: label the mean colour with the colour classifier.
    """

    max_depth: float = 2.5
    min_depth: float = 0.2
    median: int = 3
    min_gap: float = 0.03
    gap_sigmas: float = 3.0
    beyond_cut_sigmas: float = 4.0
    ring_radius: float = 0.07
    tube_radius: float = 0.015
    size_tolerance: float = 0.4
    edge_spread_margin: float = 0.2  # m of edge depth spread (interquartile) beyond a tilted ring's own: a peg, the wall by it
    min_aspect: float = 0.2
    max_aspect: float = 1.3
    min_fill: float = 0.6
    min_hole_pixels: int = 12
    join_split_holes: bool = True
    min_union_part: int = 4
    min_height: float = 0.2
    max_height: float = 0.7
    bins: int = 20
    hist_keep: float = 0.2
    min_mask_pixels: int = 20
    pick_distance: float = 0.42
    pick_range: tuple[float, float] = (0.30, 0.46)
    robot_radius: float = ROBOT_RADIUS
    clearance_margin: float = 0.05
    wall: WallParams = WallParams(search_radius=0.35)
    max_wall_gap: float = 0.2  # m from the ring's centre to the wall behind it; farther is no ring
    annulus_sectors: int = 12
    annulus_missing: int = 2
    annulus_reach: float = 1.5
    classify: bool = True

    def __post_init__(self) -> None:
        if not 16 <= self.bins <= 64:
            raise ValueError(f"bins: expected 16 to 64, got {self.bins}")
        if self.median not in (0, 3, 5):
            raise ValueError(f"median: expected 0, 3 or 5, got {self.median}")


def kinect_sigma(z):
    """Kinect axial depth noise (m) at depth z (m): 0.0012 + 0.0019 (z - 0.4)^2."""
    z = np.asarray(z, dtype=np.float64)
    return 0.0012 + 0.0019 * (z - 0.4) ** 2


@dataclass(frozen=True)
class HoleCandidate:
    """A far blob enclosed by a nearer surface: its label mask bounding box ``(x, y, w, h)`` (px),
    area (px), centroid ``(u, v)`` (px) and the median depth seen through it (m; inf for none);
    ``pixels``: its own pixels before what it encloses was filled (``area`` counts those too)."""

    box: tuple[int, int, int, int]
    area: int
    centroid: tuple[float, float]
    hole_depth: float
    mask: np.ndarray  # bool, over ``box``
    pixels: int = 0


class Rejection(StrEnum):
    """Why a hole candidate gave no ring (``RingDetector.rejected`` counts each), in the order
    the detector checks them."""

    SMALL_HOLE = "small_hole"  # the hole's area is below min_hole_pixels
    ASPECT = "aspect"  # hole width / height outside min_aspect..max_aspect
    NOT_ROUND = "not_round"  # the hole fills less than min_fill of its box's ellipse
    NO_RING_EDGE = "no_ring_edge"  # fewer than 4 near-edge pixels around the hole
    EDGE_DEPTH = "edge_depth"  # the ring's edge depth outside min_depth..max_depth
    EDGE_SPREAD = "edge_spread"  # the edge around the hole spans more depth than a ring at its tilt (an occluding corner)
    FLAT = "flat"  # the hole lies less than min_gap behind the ring (a flat picture)
    NO_RETURN = "no_return"  # no depth in the hole even beyond the cut (a dropout)
    FLAT_BEYOND_CUT = "flat_beyond_cut"  # beyond the cut the hole shows nothing farther than the ring (by its edge's noise)
    HOLE_SIZE = "hole_size"  # the hole's height is off the physical hole's at the edge's depth
    NO_SURFACE = "no_surface"  # no ring surface grows from the hole's edge
    SMALL_MASK = "small_mask"  # fewer than min_mask_pixels in the histogram mask
    NO_ANNULUS = "no_annulus"  # the ring's surface does not go round the hole (a slit between two surfaces)
    HEIGHT = "height"  # the centre's height outside min_height..max_height
    DUPLICATE = "duplicate"  # within a hole radius of a ring whose hole lies deeper
    OFF_WALL = "off_wall"  # no wall within max_wall_gap behind the centre


def annulus_sectors(mask: np.ndarray, offset: tuple[int, int], centre: tuple[float, float],
                    hole_size: tuple[float, float], *, sectors: int = 12, reach: float = 2.0) -> int:
    """How many of ``sectors`` equal angular sectors around a hole hold ring pixels: ``mask``
    (bool, a window whose top-left pixel is ``offset`` = (u0, v0)) in the hole's own elliptic
    coordinates (centre ``(u, v)`` px, width and height ``hole_size`` px), out to ``reach`` times
    the hole's radius. A ring's tube goes all the way round its hole, however obliquely it is
    seen; a slit between two surfaces (a gap in a ragged SLAM wall, between furniture legs) has
    its near surface on two sides only, the slit going on above and below the 'hole'."""
    vv, uu = np.nonzero(mask)
    if len(vv) == 0:
        return 0
    nu = (uu + offset[0] - centre[0]) / max(0.5 * hole_size[0], 0.5)
    nv = (vv + offset[1] - centre[1]) / max(0.5 * hole_size[1], 0.5)
    near = np.hypot(nu, nv) <= reach
    k = np.floor((np.arctan2(nv[near], nu[near]) + math.pi) / (2.0 * math.pi) * sectors).astype(int) % sectors
    return int(len(np.unique(k)))


# ================================================================================ depth steps
def prepare_depth(depth: np.ndarray, *, max_depth: float = 2.5, min_depth: float = 0.2, median: int = 3) -> np.ndarray:
    """Depth (m, NaN = none) with far and near depth cut to NaN and a median filter (NaN-aware:
    a median over pixels with a return; the filter never invents depth where there was none)."""
    z = np.asarray(depth, dtype=np.float32).copy()
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(z) | (z > max_depth) | (z < min_depth)
    if median:
        filled = np.where(bad, np.float32(max_depth * 4.0), z).astype(np.float32)
        med = cv2.medianBlur(filled, median)
        z = np.where(bad | (med > max_depth), z, med)
    z[bad] = np.nan
    return z


def near_edges(z: np.ndarray, *, min_gap: float, gap_sigmas: float) -> np.ndarray:
    """Pixels on the near side of a depth jump: a 4-neighbour is farther by more than
    ``max(min_gap, gap_sigmas * sigma_z)``, or has no return (NaN counts as infinitely far)."""
    far = np.where(np.isfinite(z), z, np.float32(1e3)).astype(np.float32)
    kernel = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], np.uint8)
    mx = cv2.dilate(far, kernel, borderType=cv2.BORDER_REPLICATE)
    thr = np.maximum(min_gap, gap_sigmas * kinect_sigma(np.nan_to_num(z, nan=0.0)) * math.sqrt(2.0))
    with np.errstate(invalid="ignore"):
        return np.isfinite(z) & (mx - z > thr)


def hole_candidates(z: np.ndarray, edges: np.ndarray, *, min_pixels: int = 12) -> list[HoleCandidate]:
    """4-connected regions of non-edge pixels that do not touch the image border (enclosed by a
    near edge): the blob candidates for ring holes. NaN pixels belong to regions too (the wall
    behind a far ring can be out of range)."""
    h, w = z.shape
    inside = (~edges).astype(np.uint8)
    n, labels, stats, cents = cv2.connectedComponentsWithStats(inside, connectivity=4)
    out = []
    for k in range(1, n):
        x, y, bw, bh, area = (int(v) for v in stats[k])
        if area < min_pixels or x == 0 or y == 0 or x + bw >= w or y + bh >= h:
            continue
        if bw > w // 2 or bh > h // 2:
            continue
        m = labels[y:y + bh, x:x + bw] == k
        # fill what the component encloses (noise speckles marked as edges inside the hole)
        filled = ndimage.binary_fill_holes(m)
        zz = z[y:y + bh, x:x + bw][m]  # its own pixels: a ring's tube between its edges is no hole
        fin = zz[np.isfinite(zz)]
        hole_depth = float(np.median(fin)) if fin.size >= max(3, zz.size // 4) else math.inf
        vv, uu = np.nonzero(filled)
        out.append(HoleCandidate((x, y, bw, bh), int(filled.sum()), (float(uu.mean() + x), float(vv.mean() + y)),
                                 hole_depth, filled, area))
    return out


def hole_unions(cands: list[HoleCandidate], shape: tuple[int, int], *, bridge: int = 2,
                max_parts: int = 6) -> list[HoleCandidate]:
    """Holes split by what is seen through them: a ring hung at a post's edge shows the post
    (a peg's length behind the tube) through part of its hole and the room beyond through the
    rest, and the post's own edge, a depth jump inside the hole, cuts it into pieces that are
    each no hole's shape. Candidates that touch across at most ``bridge`` pixels (the jump's
    near-side line), none enclosing another (a ring's tube is a candidate too, enclosing its
    hole), are joined, each connected group of 2 to ``max_parts`` into one candidate: the
    union, the lines between closed, seeing as deep as its nearest part."""
    H, W = shape
    lab = np.zeros(shape, np.int32)
    own = np.zeros(shape, np.int32)
    enclosing = set()
    for i, c in enumerate(cands):
        x, y, bw, bh = c.box
        win = lab[y:y + bh, x:x + bw]
        inside = set(np.unique(win[c.mask])) - {0}
        for k in inside:  # overlapping filled masks: the larger one encloses the other
            enclosing.add(i if c.area > cands[k - 1].area else k - 1)
        win[c.mask] = i + 1
    for i, c in enumerate(cands):
        if i not in enclosing:
            x, y, bw, bh = c.box
            own[y:y + bh, x:x + bw][c.mask] = i + 1
    k = np.ones((3, 3), np.uint8)
    adj: dict[int, set] = {i: set() for i in range(len(cands)) if i not in enclosing}
    for i in adj:
        x, y, bw, bh = cands[i].box
        x0, y0, x1, y1 = max(0, x - bridge), max(0, y - bridge), min(W, x + bw + bridge), min(H, y + bh + bridge)
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        m[y - y0:y - y0 + bh, x - x0:x - x0 + bw] = cands[i].mask
        grown = cv2.dilate(m, k, iterations=bridge).astype(bool)
        adj[i] = {int(t) - 1 for t in np.unique(own[y0:y1, x0:x1][grown])} - {-1, i}
        adj[i] &= set(adj)
    out, seen = [], set()
    for i in adj:
        if i in seen or not adj[i]:
            continue
        group, stack = {i}, [i]
        while stack:
            for j in adj[stack.pop()] - group:
                group.add(j)
                stack.append(j)
        seen |= group
        if len(group) > max_parts:
            continue
        parts = [cands[j] for j in sorted(group)]
        x0 = min(c.box[0] for c in parts) - bridge
        y0 = min(c.box[1] for c in parts) - bridge
        x1 = max(c.box[0] + c.box[2] for c in parts) + bridge
        y1 = max(c.box[1] + c.box[3] for c in parts) + bridge
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        for c in parts:
            x, y, bw, bh = c.box
            m[y - y0:y - y0 + bh, x - x0:x - x0 + bw] |= c.mask.astype(np.uint8)
        m = ndimage.binary_fill_holes(cv2.morphologyEx(m, cv2.MORPH_CLOSE, k, iterations=bridge).astype(bool))
        rows, cols = np.nonzero(m)
        ys, xs = rows.min(), cols.min()
        m = m[ys:rows.max() + 1, xs:cols.max() + 1]
        bx, by = int(x0 + xs), int(y0 + ys)
        if bx <= 0 or by <= 0 or bx + m.shape[1] >= W or by + m.shape[0] >= H:
            continue
        depths = [c.hole_depth for c in parts if math.isfinite(c.hole_depth)]
        vv, uu = np.nonzero(m)
        out.append(HoleCandidate((bx, by, int(m.shape[1]), int(m.shape[0])), int(m.sum()),
                                 (float(uu.mean() + bx), float(vv.mean() + by)),
                                 min(depths) if depths else math.inf, m, int(m.sum())))
    return out


def histogram_mask(values: np.ndarray, *, bins: int, keep: float, below: float) -> np.ndarray:
    """The distance-histogram mask: True for values in the fullest bin and in the neighbouring
    bins (contiguous with it) holding at least ``keep`` of its count; only values < ``below``
    take part."""
    ok = np.isfinite(values) & (values < below)
    out = np.zeros(values.shape, dtype=bool)
    if ok.sum() == 0:
        return out
    v = values[ok]
    lo, hi = float(v.min()), float(v.max())
    if hi - lo < 1e-6:
        out[ok] = True
        return out
    counts, edges = np.histogram(v, bins=bins, range=(lo, hi))
    peak = int(np.argmax(counts))
    a = b = peak
    while a > 0 and counts[a - 1] >= keep * counts[peak]:
        a -= 1
    while b < bins - 1 and counts[b + 1] >= keep * counts[peak]:
        b += 1
    idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, bins - 1)
    sel = (idx >= a) & (idx <= b)
    out.flat[np.flatnonzero(ok.ravel())[sel]] = True
    return out


# ================================================================================ the pick pose
def right_side_heading(normal: tuple[float, float]) -> float:
    """The heading (rad) along a wall whose unit normal (into the room) is ``normal`` such that
    the robot's right side faces the wall: the right vector (sin yaw, -cos yaw) equals -normal."""
    return wrap_angle(math.atan2(-normal[0], normal[1]))


def pick_pose(ring_xy: tuple[float, float], camera_xy: tuple[float, float], robot_xy: tuple[float, float] | None,
              grid, free: FreeSpace, *, params: RingParams | None = None) -> tuple[Pose | None, dict]:
    """The pick pose for a ring at map point ``ring_xy`` seen from ``camera_xy``.

    The wall's normal is taken toward the camera (``walls.wall_normal``); the base centre stands
    ``pick_distance`` from the wall surface along it, level with the ring along the wall, heading
    so that its right side faces the wall. The pose needs ``robot_radius + clearance_margin`` of
    clearance and must lie in the robot's connected free space (the component at ``robot_xy``,
    where given); otherwise the distances of ``pick_range`` are tried nearest to the nominal
    first.

    Returns:
        ``(pose, info)``: the pose ``(x, y, yaw)`` or None, and a dict with ``normal``,
        ``wall_distance`` (ring centre to the wall surface along the normal, m),
        ``clearance`` (m), ``component_ok`` and ``reason`` (None, or why there is no pose).
    """
    p = params or RingParams()
    x, y = float(ring_xy[0]), float(ring_xy[1])
    info: dict = {"normal": None, "wall_distance": None, "clearance": None, "component_ok": None, "reason": None}
    est = wall_normal(grid, x, y, (float(camera_xy[0]), float(camera_xy[1])), params=p.wall)
    side = np.array([camera_xy[0] - x, camera_xy[1] - y])

    def nearest_normal():
        """The direction from the nearest obstacle cell to the ring (None off the map or on it)."""
        r, c = grid.world_to_cell(x, y)
        if not grid.in_bounds(r, c):
            return None
        wx, wy = grid.cell_to_world(int(free.nearest[0, r, c]), int(free.nearest[1, r, c]))
        v = np.array([x - wx, y - wy])
        return None if np.hypot(*v) < 1e-9 else v / np.hypot(*v)

    # the map's wall line, else (no straight wall nearby) the nearest obstacle's direction
    n = np.array(est.normal, dtype=float) if est is not None else nearest_normal()
    if n is None:
        r, c = grid.world_to_cell(x, y)
        info["reason"] = "outside the map" if not grid.in_bounds(r, c) else "no wall near the ring"
        return None, info
    if n @ side < 0:
        n = -n
    d_wall = free.surface_distance(x, y, (-n[0], -n[1]), max_distance=0.5)
    if d_wall is None and est is not None:
        # the line of clutter (a SLAM map's shelf corner, a post) can point past what the ring
        # hangs on (58 degrees off on a depot post): the nearest obstacle's direction instead
        m = nearest_normal()
        if m is not None:
            m = -m if m @ side < 0 else m
            d2 = free.surface_distance(x, y, (-m[0], -m[1]), max_distance=0.5)
            if d2 is not None:
                n, d_wall = m, d2
    info["normal"] = (float(n[0]), float(n[1]))
    if d_wall is None:
        info["reason"] = "no wall behind the ring within 0.5 m"
        return None, info
    info["wall_distance"] = float(d_wall)
    yaw = right_side_heading((n[0], n[1]))
    want = None if robot_xy is None else free.component_near(float(robot_xy[0]), float(robot_xy[1]))
    dists = [p.pick_distance] + sorted(np.arange(p.pick_range[0], p.pick_range[1] + 1e-9, 0.02).tolist(),
                                       key=lambda d: abs(d - p.pick_distance))
    need = p.robot_radius + p.clearance_margin
    best_clear = -1.0
    for d in dists:
        ax, ay = x + n[0] * (d - d_wall), y + n[1] * (d - d_wall)
        clear = free.clearance(ax, ay)
        best_clear = max(best_clear, clear)
        if clear < need:
            continue
        comp_ok = True if not want else free.component(ax, ay) == want
        if not comp_ok:
            continue
        info.update(clearance=float(clear), component_ok=bool(comp_ok), pick_distance=float(d))
        return (float(ax), float(ay), float(yaw)), info
    info["clearance"] = float(best_clear)
    info["reason"] = f"no pick pose with {need:.2f} m clearance in the robot's free space"
    return None, info


# ================================================================================ the detector
class RingDetector:
    """Finds rings in an RGB-D pair and turns them into ``ObjectDetection``s (map frame).

    Args:
        info: the camera's intrinsics and mount.
        grid: the static map (``OccupancyGrid``); None for no pick poses.
        params: detector parameters.
        classifier: a colour classifier with ``classify(rgb) -> (label, fraction)``; None loads
            the bundled one (``perception.colour``) when ``params.classify``.

    ``rejected`` counts, over every frame, the candidates that gave no ring by ``Rejection``;
    ``detected`` the rings returned; ``stats()`` gives both.
    """

    def __init__(self, info: CameraInfo, grid=None, params: RingParams | None = None, *, classifier=None):
        self.info = info
        self.grid = grid
        self.params = params or RingParams()
        self.free = (FreeSpace(grid, robot_radius=self.params.robot_radius, margin=self.params.clearance_margin)
                     if grid is not None else None)
        if classifier is None and self.params.classify:
            from perception.colour import ColourClassifier

            classifier = ColourClassifier.from_samples()
        self.classifier = classifier if self.params.classify else None
        self.rejected: dict[Rejection, int] = {r: 0 for r in Rejection}
        self.detected = 0

    def stats(self) -> dict:
        """Rings detected and candidates rejected by reason (the reasons that never happened left
        out), over every frame so far."""
        return {"detected": self.detected, "rejected": {str(k): v for k, v in self.rejected.items() if v}}

    # -- one frame
    def detect(self, rgb: np.ndarray | None, depth: np.ndarray, pose: Pose, *, stamp: float = 0.0,
               seq: int = 0) -> list[ObjectDetection]:
        """Rings in one RGB-D pair.

        Args:
            rgb: (H, W, 3) uint8 RGB registered to ``depth`` (None: no colour).
            depth: (H, W) depth along the optical axis (m), NaN for no return.
            pose: the base pose estimate (x, y, yaw) in the map frame at the image stamp.
            stamp, seq: copied into the detections.

        Returns:
            one ``ObjectDetection`` (type ``ring``) per ring: ``position`` the ring centre (map,
            m), ``approach`` the pick pose (or None), ``colour_rgb`` the mean masked RGB and
            ``colour_label``; ``extra`` holds ``centroid_uv`` (px), ``box`` (px), ``depth``
            (the centre's optical depth, m), ``distance`` (the plain mean masked distance, m),
            ``hole_gap`` (m), ``mask_pixels``, and the pick pose's ``pick`` info dict.
        """
        p = self.params
        info = self.info
        z = prepare_depth(depth, max_depth=p.max_depth, min_depth=p.min_depth, median=p.median)
        # the ring's surface and its depth come from the unfiltered depth: a median blends the
        # two or three pixels of a far ring's tube with the wall behind it
        raw = prepare_depth(depth, max_depth=p.max_depth, min_depth=p.min_depth, median=0)
        edges = near_edges(z, min_gap=p.min_gap, gap_sigmas=p.gap_sigmas)
        t_map = camera.map_from_optical(info, pose)
        cam_xy = (float(t_map[0, 3]), float(t_map[1, 3]))
        found = []
        # one labelling for both: the holes themselves, and the pieces of split ones
        cands = hole_candidates(z, edges, min_pixels=min(p.min_hole_pixels, p.min_union_part) if p.join_split_holes
                                else p.min_hole_pixels)
        for cand in (c for c in cands if c.pixels >= p.min_hole_pixels):
            det = self._measure(cand, z, raw, edges, rgb, t_map, depth)
            if isinstance(det, Rejection):
                self.rejected[det] += 1
            else:
                found.append(det)
        # a hole cut in pieces by a post's edge seen through it: its pieces joined (hole_unions);
        # a whole ring among them is kept once below (DUPLICATE)
        unions = hole_unions([c for c in cands if c.pixels >= p.min_union_part], z.shape) if p.join_split_holes else []
        for cand in unions:
            det = self._measure(cand, z, raw, edges, rgb, t_map, depth)
            if not isinstance(det, Rejection):
                found.append(det)
        # one ring, one detection: of candidates within a hole radius of each other (in the map),
        # keep the one whose hole lies deepest behind its ring
        found.sort(key=lambda d: -d[1]["hole_gap"])
        kept = []
        for d in found:
            if all(np.linalg.norm(np.subtract(d[0], k[0])) > p.ring_radius - p.tube_radius for k in kept):
                kept.append(d)
            else:
                self.rejected[Rejection.DUPLICATE] += 1
        out = []
        for centre, extra, colour in kept:
            approach = None
            if self.grid is not None:
                approach, extra["pick"] = pick_pose((centre[0], centre[1]), cam_xy, (pose[0], pose[1]), self.grid,
                                                    self.free, params=p)
                gap = extra["pick"]["wall_distance"]
                if gap is None or gap > p.max_wall_gap:  # rings hang on walls: a 'ring' in the open is not one
                    self.rejected[Rejection.OFF_WALL] += 1
                    continue
            label = None
            if colour is not None and self.classifier is not None:
                label, frac = self.classifier.classify(colour)
                extra["colour_votes"] = float(frac)
            zc = extra["depth"]
            out.append(ObjectDetection(
                stamp=stamp, type="ring", position=(float(centre[0]), float(centre[1]), float(centre[2])),
                approach=approach, colour_rgb=colour, colour_label=label, frame_seq=seq,
                quality=float(1.0 / (1.0 + zc * zc)), extra=extra))
        self.detected += len(out)
        return out

    def _ring_surface(self, zz: np.ndarray, allowed: np.ndarray, edges: np.ndarray, hole: np.ndarray,
                      z_edge: float) -> np.ndarray | None:
        """The ring's pixels in a window: a 4-connected flood fill over ``allowed`` pixels whose
        neighbours differ in depth by less than ``min_gap`` (a fraction of it near the camera),
        seeded at the near-edge pixels bordering the hole. None without a seed."""
        p = self.params
        ring_in = cv2.dilate(hole.astype(np.uint8), np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)).astype(bool)
        seeds = np.argwhere(ring_in & ~hole & edges & allowed)
        if len(seeds) == 0:
            return None
        h, w = zz.shape
        mask = np.ones((h + 2, w + 2), np.uint8)
        mask[1:-1, 1:-1][allowed] = 0
        img = np.where(allowed, zz, 0.0).astype(np.float32)
        diff = float(max(0.6 * p.min_gap, p.gap_sigmas * math.sqrt(2.0) * float(kinect_sigma(z_edge))))
        flags = 4 | cv2.FLOODFILL_MASK_ONLY | (2 << 8)
        # seed at several inner-edge pixels (a noisy pixel may be cut off from its neighbours)
        step = max(1, len(seeds) // 8)
        for r, c in seeds[::step]:
            if mask[r + 1, c + 1] == 0:
                cv2.floodFill(img, mask, (int(c), int(r)), 0, diff, diff, flags)
        out = mask[1:-1, 1:-1] == 2
        return out if out.any() else None

    def _check_hole(self, cand: HoleCandidate, z: np.ndarray, edges: np.ndarray, uncut: np.ndarray | None):
        """The filters on the hole itself (step 3): its size, roundness, the ring's near edge
        around it and the depth seen through it. Returns a ``Rejection``, or ``(z_edge,
        hole_full, (x0, y0))``: the ring edge's median depth and the hole's mask in a window
        grown around its box, with the window's top-left pixel.

        ``uncut`` is the depth before the ``max_depth`` cut: a hole with no depth left after the
        cut must show something farther than the ring in it (a wall just beyond the cut, its
        noise straddling it, leaves speckle 'holes' in itself that show the same wall)."""
        p = self.params
        H, W = z.shape
        x, y, bw, bh = cand.box
        if cand.area < p.min_hole_pixels:
            return Rejection.SMALL_HOLE
        aspect = bw / bh
        if not (p.min_aspect <= aspect <= p.max_aspect):
            return Rejection.ASPECT
        if cand.area < p.min_fill * math.pi / 4.0 * bw * bh:
            return Rejection.NOT_ROUND
        # the ring's near edge around the hole: its depth gives the expected hole size
        hole_r = p.ring_radius - p.tube_radius
        grow = max(2, int(round(0.6 * bh)))
        x0, x1 = max(0, x - grow), min(W, x + bw + grow)
        y0, y1 = max(0, y - grow), min(H, y + bh + grow)
        hole_full = np.zeros((y1 - y0, x1 - x0), dtype=bool)
        hole_full[y - y0:y - y0 + bh, x - x0:x - x0 + bw] = cand.mask
        ring_band = cv2.dilate(hole_full.astype(np.uint8), np.ones((3, 3), np.uint8), iterations=2).astype(bool) & ~hole_full
        zb = z[y0:y1, x0:x1]
        eb = edges[y0:y1, x0:x1] & ring_band
        if eb.sum() < 4:
            return Rejection.NO_RING_EDGE
        z_edge = float(np.median(zb[eb]))
        if not (p.min_depth <= z_edge <= p.max_depth):
            return Rejection.EDGE_DEPTH
        # a ring's edge around its hole is the tube, at one depth seen face on and spread over at
        # most its outer diameter times the sine of its tilt (the hole's width / height is about
        # the cosine); a "hole" between a nearer corner and whatever lies behind it (a ring half
        # hidden by a wall's end) has an edge at two depths. Interquartile, with a margin for the
        # peg and the wall beside it that border a real ring's hole (about 10 cm behind the tube)
        lo, hi = np.percentile(zb[eb], (25, 75))
        tilt_sin = math.sqrt(max(0.0, 1.0 - min(1.0, aspect) ** 2))
        if hi - lo > 2.0 * (p.ring_radius + p.tube_radius) * tilt_sin + p.edge_spread_margin:
            return Rejection.EDGE_SPREAD
        if cand.hole_depth - z_edge < p.min_gap:  # a flat picture: what the hole shows is no farther
            return Rejection.FLAT
        if not math.isfinite(cand.hole_depth) and uncut is not None:
            seen = np.asarray(uncut)[y:y + bh, x:x + bw][cand.mask]
            seen = seen[np.isfinite(seen)]
            if seen.size < max(3, cand.mask.sum() // 4):
                # no return in the hole at all, even beyond the cut: a patch of missing depth
                # (a dropout), not a view through a ring (its wall is well within the range)
                return Rejection.NO_RETURN
            # what lies beyond the cut in the hole must be farther than the 'ring' by more than
            # the depth noise on the ring's own edge (robust sigma of the unfiltered depth): a wall at the cut, its
            # noise straddling it, shows itself in its speckle holes a sigma or so beyond
            edge = np.asarray(uncut)[y0:y1, x0:x1][eb]
            edge = edge[np.isfinite(edge)]
            sigma = 1.4826 * float(np.median(np.abs(edge - np.median(edge))))
            if float(np.median(seen)) - z_edge < max(p.min_gap, p.beyond_cut_sigmas * sigma):
                return Rejection.FLAT_BEYOND_CUT
        expect_h = 2.0 * hole_r * self.info.fy / z_edge
        if abs(bh - expect_h) > p.size_tolerance * expect_h + 1.5:
            return Rejection.HOLE_SIZE
        return z_edge, hole_full, (x0, y0)

    def _measure(self, cand: HoleCandidate, z: np.ndarray, raw: np.ndarray, edges: np.ndarray, rgb, t_map,
                 uncut: np.ndarray | None = None):
        """Filters and measurements of one hole candidate: ``(world, extra, colour)``, or the
        ``Rejection`` that says why it is no ring. ``uncut``: see ``_check_hole``."""
        p = self.params
        info = self.info
        H, W = z.shape
        x, y, bw, bh = cand.box
        hole = self._check_hole(cand, z, edges, uncut)
        if isinstance(hole, Rejection):
            return hole
        z_edge, hole_full, (x0, y0) = hole
        hole_r = p.ring_radius - p.tube_radius
        # the region the whole ring covers around the hole: outer radius / hole radius
        outer = (p.ring_radius + p.tube_radius) / hole_r
        cu, cv = cand.centroid
        ru = 0.5 * bw * outer + 2 + (p.tube_radius * 2.0) * info.fx / z_edge
        rv = 0.5 * bh * outer + 2
        u0, u1 = max(0, int(math.floor(cu - ru))), min(W, int(math.ceil(cu + ru)) + 1)
        v0, v1 = max(0, int(math.floor(cv - rv))), min(H, int(math.ceil(cv + rv)) + 1)
        zz = raw[v0:v1, u0:u1].astype(np.float64)
        hole_here = np.zeros(zz.shape, dtype=bool)
        hx0, hy0 = x - u0, y - v0
        sub = hole_full[y - y0:y - y0 + bh, x - x0:x - x0 + bw]
        ys, xs = np.nonzero(sub)
        ys, xs = ys + hy0, xs + hx0
        ok = (ys >= 0) & (ys < zz.shape[0]) & (xs >= 0) & (xs < zz.shape[1])
        hole_here[ys[ok], xs[ok]] = True
        # the ring's surface: flood fill from the hole's inner edge over depth-continuous pixels
        # (a ring is separated from the wall around it by a depth jump), inside an ellipse
        vv, uu = np.mgrid[v0:v1, u0:u1]
        ell = ((uu - cu) / max(ru, 1.0)) ** 2 + ((vv - cv) / max(rv, 1.0)) ** 2 <= 1.0
        surface = self._ring_surface(zz, ell & ~hole_here & np.isfinite(zz), edges[v0:v1, u0:u1] & ~hole_here,
                                     hole_here, z_edge)
        if surface is None:
            return Rejection.NO_SURFACE
        vals = np.where(surface, zz, np.nan)
        below = cand.hole_depth if math.isfinite(cand.hole_depth) else z_edge + 0.5
        mask = histogram_mask(vals, bins=p.bins, keep=p.hist_keep, below=below)
        n = int(mask.sum())
        if n < p.min_mask_pixels:
            return Rejection.SMALL_MASK
        # verified as a ring: its surface, clearly nearer than what the hole shows (beyond the
        # cut: the uncut depth seen through it), goes round the hole
        behind = cand.hole_depth
        if not math.isfinite(behind) and uncut is not None:
            seen = np.asarray(uncut)[y:y + bh, x:x + bw][cand.mask]
            seen = seen[np.isfinite(seen)]
            behind = float(np.median(seen)) if seen.size else math.inf
        gap = max(p.min_gap, p.gap_sigmas * math.sqrt(2.0) * float(kinect_sigma(z_edge)))
        with np.errstate(invalid="ignore"):
            tube = surface & (zz < behind - gap)
        covered = annulus_sectors(tube, (u0, v0), (cu, cv), (bw, bh), sectors=p.annulus_sectors,
                                  reach=outer * p.annulus_reach)
        if covered < p.annulus_sectors - p.annulus_missing:
            return Rejection.NO_ANNULUS
        zm = zz[mask]
        distance = float(zm.mean())  # the report's mean masked distance
        # the ring's vertical diameter lies in its plane through the centre: the tube above and
        # below the hole (the mask's pixels in the centroid's columns) is at the centre's depth,
        # less the mean depth of a tube's visible half (pi/4 of its radius); the whole mask's
        # area-weighted mean depth is nearer than the centre where the ring is seen obliquely
        cols = np.arange(u0, u1)[None, :].repeat(v1 - v0, axis=0)
        band = mask & (np.abs(cols - cu) <= max(1.0, 0.2 * bw))
        if band.sum() >= 4:
            z_ring = float(np.median(zz[band]))
            method = "vertical"
        else:
            w = zm * zm  # pixel footprint on the surface grows with z^2: area-uniform weights
            z_ring = float((w * zm).sum() / w.sum())
            method = "mean"
        z_centre = z_ring + math.pi / 4.0 * p.tube_radius
        ray = camera.back_project(cu, cv, 1.0, info)
        pt = ray * z_centre
        world = camera.transform(pt, t_map)
        if not (p.min_height <= world[2] <= p.max_height):
            return Rejection.HEIGHT
        colour = None
        if rgb is not None:
            c = np.asarray(rgb)[v0:v1, u0:u1][mask].astype(np.float64).mean(axis=0)
            colour = (float(c[0]), float(c[1]), float(c[2]))
        extra = {"centroid_uv": (float(cu), float(cv)), "box": (int(x), int(y), int(bw), int(bh)),
                 "depth": float(pt[2]), "distance": distance,
                 "hole_gap": float(cand.hole_depth - z_edge) if math.isfinite(cand.hole_depth) else math.inf,
                 "mask_pixels": n, "depth_method": method, "annulus_sectors": covered}
        return world, extra, colour
