"""Cylinders (the wishing wells): a point cloud from depth, planes removed by RANSAC, vertical
cylinders fitted as circles on the floor plane, colour, and an approach pose clear of walls.

The pipeline for one RGB-D pair (``CylinderDetector.detect``), after the report's section 2.5:

1. Point cloud: the depth image (every ``stride``-th pixel, depth up to ``max_depth``) is
   back-projected (``perception.camera``) into the base frame (z up), points above
   ``max_height`` dropped.
2. Voxel grid: one point (the mean) per ``voxel`` cube (1 cm), remembering one pixel of each.
3. Plane removal: RANSAC planes (``plane_threshold`` 3 cm) are removed while the best plane has
   at least ``min_plane_inliers`` inliers. A plane must also be wide (``min_plane_extent``
   along its horizontal in-plane direction): a wall or the floor is, a well's front (a chord
   of at most its diameter) is not, so a well seen up close is never removed as a plane.
4. Cylinder fit: the remaining points above the floor are projected onto the floor plane
   (the wells stand upright); circle RANSAC (circumcircles of random triples, radius within
   ``radius_range``) scored on a subsample, then a geometric least-squares refinement
   (Gauss-Newton) on the inliers. Several wells per frame: the inliers are removed and the fit
   repeated.
5. Checks: the points around the circle mostly on it (not a box's face or corner), radius, residual, the inliers' height span, the visible arc facing the camera,
   and (with a map) the centre in free space.
6. Colour: the mean RGB of the inliers' pixels, labelled by the colour classifier.
7. Approach pose: ``approach_distance`` from the centre on the line toward the robot, facing
   the well. Where that point lacks ``robot_radius + clearance_margin`` of clearance in the
   map, it is pushed along the map's distance-field gradient (away from the nearest wall) and
   put back on the circle around the well, until clear; failing that the circle is swept.

Frames: base (x forward, y left, z up, on the floor) and map (z up); metres, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from perception import camera
from perception.walls import FreeSpace
from robot_api.messages import CameraInfo, ObjectDetection
from robot_api.geometry import wrap_angle
from robot_api.platform import ROBOT_RADIUS

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class CylinderParams:
    """Parameters of the cylinder detector (metres unless said).

    Attributes:
        stride: take every ``stride``-th pixel row and column of the depth image (2 at 320x240
            gives about the voxel size at 1 m).
        max_depth: farther depth is ignored.
        max_height: points above this height (base frame) are ignored (wells are 0.4 m high).
        voxel: voxel grid edge (the original used 1 cm).
        plane_threshold: RANSAC plane inlier distance (the original used 0.03 m).
        min_plane_inliers: planes are removed while the best one has at least this many voxels
            (the original used 500 on a denser cloud).
        min_plane_extent: a plane is removed only if its inliers span this much horizontally.
        max_planes: at most this many planes are removed.
        plane_hypotheses: RANSAC hypotheses per plane.
        score_points: hypotheses are scored on a random subsample of this many points.
        floor_cut: points below this height are not used for the circle fit.
        radius_range: accepted well radii (the original used 0.11 to 0.13 m; ours are 0.12).
        circle_threshold: circle RANSAC inlier distance from the circle.
        circle_hypotheses: circle RANSAC hypotheses per well.
        min_cylinder_points: fewer inlier voxels: no well.
        max_residual: the refined circle's RMS residual must not exceed this.
        min_height_span: the inliers must span at least this height.
        max_wells: at most this many wells per frame.
        max_misses: the circle search stops after this many rejected circles.
        shape_band, support_tolerance, min_support: of the points within ``shape_band`` of the
            circle's camera side (inside or out, removed planes' included) and those just beside
            its silhouette at its depth, at least ``min_support`` must be within
            ``support_tolerance`` of the circle (``CylinderDetector._support``; measured: wells
            0.85 at the least under heavy depth noise, boxes 0.78 at the most). A well is round all over; a box's
            face matches a circle of a well's radius over its middle 11 cm only and goes on
            straight beyond it (the blocked_path fault's cardboard boxes were wells without it).
        approach_distance: the approach pose's distance from the centre (the original: 0.5 m).
        robot_radius, clearance_margin: the approach pose needs their sum of clearance.
        push_step, push_iterations: how the approach point is pushed off walls.
        classify: label the mean colour with the colour classifier.
    """

    stride: int = 2
    max_depth: float = 3.0
    max_height: float = 0.7
    voxel: float = 0.01
    plane_threshold: float = 0.03
    min_plane_inliers: int = 300
    min_plane_extent: float = 0.4
    max_planes: int = 5
    plane_hypotheses: int = 64
    score_points: int = 400
    floor_cut: float = 0.03
    radius_range: tuple[float, float] = (0.10, 0.14)
    circle_threshold: float = 0.012
    circle_hypotheses: int = 64
    min_cylinder_points: int = 40
    max_residual: float = 0.012
    min_height_span: float = 0.12
    max_wells: int = 4
    max_misses: int = 2
    shape_band: float = 0.08
    support_tolerance: float = 0.025
    min_support: float = 0.8
    approach_distance: float = 0.5
    robot_radius: float = ROBOT_RADIUS
    clearance_margin: float = 0.05
    push_step: float = 0.03
    push_iterations: int = 30
    classify: bool = True


# ================================================================================ point cloud
def voxel_downsample(points: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """One point per ``size`` cube: the mean of the points in it.

    Returns:
        ``(means, first)``: (M, 3) voxel means and (M,) the index of one input point per voxel.
    """
    if len(points) == 0:
        return points.reshape(0, 3), np.zeros(0, dtype=int)
    pt = np.ascontiguousarray(np.asarray(points, dtype=np.float64).T)  # (3, N): contiguous rows are fast
    q = np.floor(pt * (1.0 / size)).astype(np.int64)
    q -= q.min(axis=1)[:, None]
    dims = q.max(axis=1) + 1
    key = (q[0] * dims[1] + q[1]) * dims[2] + q[2]
    order = np.argsort(key)
    ks = key[order]
    new_voxel = np.empty(len(ks), dtype=bool)
    new_voxel[0] = True
    np.not_equal(ks[1:], ks[:-1], out=new_voxel[1:])
    group = np.cumsum(new_voxel) - 1
    cnt = np.bincount(group).astype(np.float64)
    means = np.empty((len(cnt), 3))
    for k in range(3):
        means[:, k] = np.bincount(group, weights=pt[k][order]) / cnt
    return means, order[new_voxel]


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares plane of points: unit normal n and offset d with n . p = d."""
    c = points.mean(axis=0)
    q = points - c
    _, v = np.linalg.eigh(q.T @ q)  # the 3x3 scatter's least eigenvector (an SVD of the N x 3 costs more)
    n = v[:, 0]
    return n, float(n @ c)


def ransac_plane(points: np.ndarray, rng: np.random.Generator, *, threshold: float, hypotheses: int,
                 score_points: int) -> tuple[np.ndarray, float, np.ndarray] | None:
    """The best RANSAC plane: hypotheses from random triples, scored on a random subsample,
    the best one refitted on its inliers (least squares) and its inliers recomputed.

    Returns:
        ``(normal, d, inliers)`` with ``inliers`` a boolean mask over ``points``, or None.
    """
    n = len(points)
    if n < 3:
        return None
    tri = rng.integers(0, n, size=(hypotheses, 3))
    a, b, c = points[tri[:, 0]], points[tri[:, 1]], points[tri[:, 2]]
    nrm = np.cross(b - a, c - a)
    ln = np.linalg.norm(nrm, axis=1)
    ok = ln > 1e-9
    if not ok.any():
        return None
    nrm = nrm[ok] / ln[ok, None]
    d = np.einsum("ij,ij->i", nrm, a[ok])
    sub = points if n <= score_points else points[rng.integers(0, n, size=score_points)]
    score = (np.abs(sub @ nrm.T - d) < threshold).sum(axis=0)
    k = int(np.argmax(score))
    normal, off = nrm[k], float(d[k])
    inl = np.abs(points @ normal - off) < threshold
    if inl.sum() >= 3:
        normal, off = fit_plane(points[inl])
        inl = np.abs(points @ normal - off) < threshold
    return normal, off, inl


def plane_extent(points: np.ndarray, normal: np.ndarray) -> float:
    """The horizontal span (m, 2nd to 98th percentile) of points along a plane's horizontal
    in-plane direction (any horizontal direction for a horizontal plane: the larger span)."""
    h = np.array([-normal[1], normal[0], 0.0])
    if np.linalg.norm(h) < 0.2:  # a horizontal plane: both horizontal axes
        lo, hi = np.percentile(points[:, :2], [2.0, 98.0], axis=0)
        return float(np.max(hi - lo))
    h /= np.linalg.norm(h)
    lo, hi = np.percentile(points @ h, [2.0, 98.0])
    return float(hi - lo)


def remove_planes(points: np.ndarray, rng: np.random.Generator, params: CylinderParams | None = None) -> tuple[np.ndarray, list]:
    """Remove RANSAC planes while the best has ``min_plane_inliers`` and is wide enough.

    Returns:
        ``(keep, planes)``: a boolean mask of the points left and the removed planes as
        ``(normal, d, count)``.
    """
    p = params or CylinderParams()
    keep = np.ones(len(points), dtype=bool)
    planes = []
    for _ in range(p.max_planes):
        idx = np.flatnonzero(keep)
        if len(idx) < p.min_plane_inliers:
            break
        res = ransac_plane(points[idx], rng, threshold=p.plane_threshold, hypotheses=p.plane_hypotheses,
                           score_points=p.score_points)
        if res is None:
            break
        normal, off, inl = res
        cnt = int(inl.sum())
        if cnt < p.min_plane_inliers:
            break
        if plane_extent(points[idx[inl]], normal) < p.min_plane_extent:
            break
        keep[idx[inl]] = False
        planes.append((normal, off, cnt))
    return keep, planes


# ================================================================================ circles
def circumcircles(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Circumcentres (K, 2) and radii (K,) of triangles (K, 2) x 3; NaN for collinear ones."""
    ax, ay = a[:, 0], a[:, 1]
    bx, by = b[:, 0], b[:, 1]
    cx, cy = c[:, 0], c[:, 1]
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    with np.errstate(divide="ignore", invalid="ignore"):
        a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
        ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
        uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    centres = np.stack([ux, uy], axis=1)
    r = np.hypot(ax - ux, ay - uy)
    bad = np.abs(d) < 1e-12
    centres[bad] = np.nan
    r[bad] = np.nan
    return centres, r


def refine_circle(xy: np.ndarray, centre: np.ndarray, radius: float, *, iterations: int = 6) -> tuple[np.ndarray, float, float]:
    """Geometric least-squares circle (Gauss-Newton on the distances to the circle, normal
    equations), from an initial centre and radius.

    Returns:
        ``(centre, radius, rms)``: the refined centre (2,), radius and RMS residual (m).
    """
    x = np.asarray(xy, dtype=np.float64)
    c = np.asarray(centre, dtype=np.float64).copy()
    r = float(radius)
    for _ in range(iterations):
        dx, dy = x[:, 0] - c[0], x[:, 1] - c[1]
        dist = np.maximum(np.sqrt(dx * dx + dy * dy), 1e-9)
        ux, uy = dx / dist, dy / dist
        res = dist - r
        # J = [-ux, -uy, -1]; solve (J^T J) step = -J^T res
        jtj = np.array([[ux @ ux, ux @ uy, ux.sum()], [ux @ uy, uy @ uy, uy.sum()], [ux.sum(), uy.sum(), float(len(x))]])
        jtr = -np.array([ux @ res, uy @ res, res.sum()])
        try:
            step = np.linalg.solve(jtj, -jtr)
        except np.linalg.LinAlgError:
            break
        c += step[:2]
        r += float(step[2])
        if np.abs(step).max() < 1e-6:
            break
    d = np.hypot(x[:, 0] - c[0], x[:, 1] - c[1]) - r
    return c, r, float(np.sqrt(np.mean(d * d)))


def ransac_circle(xy: np.ndarray, rng: np.random.Generator, *, radius_range: tuple[float, float], threshold: float,
                  hypotheses: int, score_points: int, min_inliers: int = 3) -> tuple[np.ndarray, float, np.ndarray] | None:
    """The best circle of the given radius range by RANSAC, refined by least squares.

    Returns:
        ``(centre, radius, inliers)`` (inliers: boolean mask over ``xy``), or None (also where
        the best hypothesis' score, scaled from the subsample, promises fewer than
        ``min_inliers``).
    """
    n = len(xy)
    if n < 3:
        return None
    tri = rng.integers(0, n, size=(hypotheses, 3))
    centres, r = circumcircles(xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]])
    lo, hi = radius_range
    ok = np.isfinite(r) & (r >= lo) & (r <= hi)
    if not ok.any():
        return None
    centres, r = centres[ok], r[ok]
    sub = xy if n <= score_points else xy[rng.integers(0, n, size=score_points)]
    dist = np.hypot(sub[:, None, 0] - centres[None, :, 0], sub[:, None, 1] - centres[None, :, 1])
    score = (np.abs(dist - r[None, :]) < threshold).sum(axis=0)
    k = int(np.argmax(score))
    if score[k] * n / len(sub) < 0.7 * min_inliers:
        return None
    c, rad = centres[k], float(r[k])
    inl = np.abs(np.hypot(*(xy - c).T) - rad) < threshold
    if inl.sum() < 3:
        return None
    c, rad, _ = refine_circle(xy[inl], c, rad, iterations=4)
    inl = np.abs(np.hypot(*(xy - c).T) - rad) < threshold
    if inl.sum() >= 3:
        c, rad, _ = refine_circle(xy[inl], c, rad, iterations=3)
    return c, rad, inl


# ================================================================================ approach
def approach_pose(centre: tuple[float, float], robot_xy: tuple[float, float], free: FreeSpace | None, *,
                  params: CylinderParams | None = None) -> tuple[Pose | None, dict]:
    """The approach pose ``approach_distance`` from a well's centre toward the robot, facing it,
    pushed clear of walls.

    With a map (``free``): the point needs ``robot_radius + clearance_margin`` of clearance and
    must lie in the robot's connected free space. A point lacking clearance is moved by
    ``push_step`` along the distance field's gradient (away from the nearest obstacle cell) and
    put back on the circle around the well, up to ``push_iterations`` times; failing that, the
    circle is swept in 5 degree steps from the robot's side outward.

    Returns:
        ``(pose, info)``: ``(x, y, yaw)`` or None, and ``{"clearance", "pushed", "reason"}``.
    """
    p = params or CylinderParams()
    c = np.asarray(centre, dtype=float)
    v = np.asarray(robot_xy, dtype=float) - c
    if np.hypot(*v) < 1e-9:
        v = np.array([1.0, 0.0])
    u = v / np.hypot(*v)
    info = {"clearance": None, "pushed": 0, "reason": None}

    def pose_at(q):
        return (float(q[0]), float(q[1]), float(wrap_angle(math.atan2(c[1] - q[1], c[0] - q[0]))))

    q = c + p.approach_distance * u
    if free is None:
        return pose_at(q), info
    need = p.robot_radius + p.clearance_margin
    want = free.component_near(float(robot_xy[0]), float(robot_xy[1]))

    def good(pt) -> float | None:
        cl = free.clearance(float(pt[0]), float(pt[1]))
        if cl < need:
            return None
        if want and free.component(float(pt[0]), float(pt[1])) != want:
            return None
        return cl

    g = free.grid
    for it in range(p.push_iterations + 1):
        cl = good(q)
        if cl is not None:
            info.update(clearance=float(cl), pushed=it)
            return pose_at(q), info
        r, col = g.world_to_cell(float(q[0]), float(q[1]))
        if not g.in_bounds(r, col):
            break
        wx, wy = g.cell_to_world(int(free.nearest[0, r, col]), int(free.nearest[1, r, col]))
        away = q - np.array([wx, wy])
        if np.hypot(*away) < 1e-9:
            break
        q = q + p.push_step * away / np.hypot(*away)
        d = q - c
        q = c + p.approach_distance * d / max(np.hypot(*d), 1e-9)
    base = math.atan2(u[1], u[0])
    for k in range(1, 37):
        for sgn in (1, -1):
            a = base + sgn * math.radians(5.0 * k)
            q = c + p.approach_distance * np.array([math.cos(a), math.sin(a)])
            cl = good(q)
            if cl is not None:
                info.update(clearance=float(cl), pushed=-1)
                return pose_at(q), info
    info["reason"] = f"no point {p.approach_distance:.2f} m from the well with {need:.2f} m clearance"
    return None, info


# ================================================================================ the detector
class CylinderDetector:
    """Finds upright cylinders (wells) in depth and turns them into ``ObjectDetection``s.

    Args:
        info: the camera's intrinsics and mount.
        grid: the static map (``OccupancyGrid``); None for no map checks and unpushed approach
            poses.
        params: detector parameters.
        rng: the random generator of the RANSAC samples (default: seeded with 0, so that the
            same frame gives the same detections).
        classifier: a colour classifier with ``classify(rgb) -> (label, fraction)``; None loads
            the bundled one when ``params.classify``.
    """

    def __init__(self, info: CameraInfo, grid=None, params: CylinderParams | None = None, *,
                 rng: np.random.Generator | None = None, classifier=None):
        self.info = info
        self.grid = grid
        self.params = params or CylinderParams()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.free = (FreeSpace(grid, robot_radius=self.params.robot_radius, margin=self.params.clearance_margin)
                     if grid is not None else None)
        if classifier is None and self.params.classify:
            from perception.colour import ColourClassifier

            classifier = ColourClassifier.from_samples()
        self.classifier = classifier if self.params.classify else None
        self._t_base = camera.base_from_optical(info)

    def _rays(self, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Base-frame ray directions (per unit optical depth) of the strided pixel grid, cached."""
        key = (shape, self.params.stride)
        if getattr(self, "_ray_key", None) != key:
            s = self.params.stride
            rows, cols = np.mgrid[0:shape[0]:s, 0:shape[1]:s]
            d = camera.back_project(cols, rows, np.ones(rows.shape), self.info)
            self._ray_cache = (d @ self._t_base[:3, :3].T, np.stack([rows, cols], axis=-1))
            self._ray_key = key
        return self._ray_cache

    def point_cloud(self, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Voxelized base-frame points (M, 3) of a depth image and one pixel ``(row, col)`` each.

        Pixels are taken every ``stride`` rows and columns, back-projected along their rays
        (``perception.camera``: optical -> base), depth beyond ``max_depth`` and points above
        ``max_height`` dropped, then one mean point per ``voxel`` cube."""
        p = self.params
        d = np.asarray(depth, dtype=np.float32)
        rays, pix = self._rays(d.shape)
        z = d[::p.stride, ::p.stride]
        t = self._t_base[:3, 3]
        with np.errstate(invalid="ignore"):  # depth in range and the point no higher than max_height
            ok = (np.isfinite(z) & (z <= p.max_depth)) & (rays[..., 2] * z + t[2] <= p.max_height)
        idx = np.flatnonzero(ok)
        zz = z.ravel()[idx].astype(np.float64)
        pts = rays.reshape(-1, 3)[idx] * zz[:, None] + t
        pix = pix.reshape(-1, 2)[idx]
        vox, first = voxel_downsample(pts, p.voxel)
        return vox, pix[first]

    def fit(self, points: np.ndarray) -> list[dict]:
        """Wells in a base-frame point cloud: planes removed, circles fitted and checked.

        Returns:
            one dict per well: ``centre`` (2,) and ``radius`` (base frame, m), ``rms`` (m),
            ``inliers`` (indices into ``points``), ``top`` (m), ``planes`` (removed planes), ``support`` (the inliers' share of the points
            around the circle).
        """
        p = self.params
        keep, planes = remove_planes(points, self.rng, p)
        cand = np.flatnonzero(keep & (points[:, 2] > p.floor_cut))
        around = points[points[:, 2] > p.floor_cut, :2]  # planes' points too: a box's face is one
        cam = np.asarray(self.info.mount_xyz[:2], dtype=float)
        out = []
        misses = 0
        for _ in range(p.max_wells + p.max_misses):
            if len(out) >= p.max_wells or misses >= p.max_misses or len(cand) < p.min_cylinder_points:
                break
            xy = points[cand, :2]
            res = ransac_circle(xy, self.rng, radius_range=p.radius_range, threshold=p.circle_threshold,
                                hypotheses=p.circle_hypotheses, score_points=p.score_points,
                                min_inliers=p.min_cylinder_points)
            if res is None:
                break
            c, r, inl = res
            idx = cand[inl]
            if len(idx) < p.min_cylinder_points:
                break
            support = self._support(around, c, r, cam)
            cand = cand[~inl]
            ok = self._check(points[idx], c, r, cam) if support >= p.min_support else None
            if ok is None:
                misses += 1
                continue
            rms, top = ok
            out.append({"centre": c, "radius": float(r), "rms": rms, "inliers": idx, "top": top, "planes": planes,
                        "support": support})
        return out

    def _support(self, xy: np.ndarray, c: np.ndarray, r: float, cam: np.ndarray) -> float:
        """The share of the points near the circle's camera side (within ``shape_band`` of it,
        removed planes' points included) that lie on it (within ``support_tolerance``). A well is
        round all over its visible side and has free floor beside its silhouette; a box's face
        meets a well-sized circle over 11 cm and goes on straight, and a circle through the
        remnants of its faces (once the faces were removed as planes) has the faces beside it."""
        p = self.params
        rel = xy - c
        to_cam = (cam - c) / max(1e-9, float(np.hypot(*(cam - c))))
        d = np.hypot(rel[:, 0], rel[:, 1]) - r
        near = (np.abs(d) < p.shape_band) & (rel @ to_cam > 0.0)
        on = int((near & (np.abs(d) < p.support_tolerance)).sum())
        # beside the silhouette, at the well's own depth: a well has free floor there
        along = -(rel @ to_cam)  # toward the far side, from the centre
        side = np.abs(rel[:, 0] * to_cam[1] - rel[:, 1] * to_cam[0])
        beside = (side > r + p.support_tolerance) & (side < r + p.shape_band + 0.04) & (along > -r - 0.05) & (along < 0.05)
        n = int(near.sum()) + int(beside.sum())
        return float(on) / n if n else 0.0

    def _check(self, pts: np.ndarray, c: np.ndarray, r: float, cam: np.ndarray):
        p = self.params
        if not (p.radius_range[0] <= r <= p.radius_range[1]):
            return None
        rms = float(np.sqrt(np.mean((np.hypot(*(pts[:, :2] - c).T) - r) ** 2)))
        if rms > p.max_residual:
            return None
        z = pts[:, 2]
        z_lo, z_hi = np.percentile(z, 2), np.percentile(z, 98)
        if z_hi - z_lo < p.min_height_span:
            return None
        # the visible arc faces the camera: the inliers' mean direction from the centre
        dirs = pts[:, :2] - c
        mean_dir = dirs.mean(axis=0)
        to_cam = cam - c
        if np.hypot(*mean_dir) < 0.3 * r or mean_dir @ to_cam <= 0.5 * np.hypot(*mean_dir) * np.hypot(*to_cam):
            return None
        return rms, float(z_hi)

    def detect(self, rgb: np.ndarray | None, depth: np.ndarray, pose: Pose, *, stamp: float = 0.0,
               seq: int = 0) -> list[ObjectDetection]:
        """Wells in one RGB-D pair.

        Args:
            rgb: (H, W, 3) uint8 RGB registered to ``depth`` (None: no colour).
            depth: (H, W) depth along the optical axis (m), NaN for no return.
            pose: the base pose estimate (x, y, yaw) in the map frame at the image stamp.
            stamp, seq: copied into the detections.

        Returns:
            one ``ObjectDetection`` (type ``cylinder``) per well: ``position`` the axis at half
            the visible height (map, m), ``approach`` (x, y, yaw) or None, ``colour_rgb``,
            ``colour_label``; ``extra`` holds ``radius``, ``rms``, ``support``, ``points`` (inlier voxels),
            ``top`` (m), ``range`` (base centre to axis, m) and ``approach_info``.
        """
        p = self.params
        pts, pix = self.point_cloud(depth)
        wells = self.fit(pts)
        t_map = camera.map_from_base(pose)
        out = []
        for w in wells:
            cb = np.array([w["centre"][0], w["centre"][1], 0.0])
            cm = camera.transform(cb, t_map)
            if self.free is not None:
                # a well stands in free space: its centre at least a radius from every wall
                if self.free.clearance(float(cm[0]), float(cm[1])) < w["radius"] - 0.03:
                    continue
            approach, a_info = approach_pose((float(cm[0]), float(cm[1])), (pose[0], pose[1]), self.free, params=p)
            colour, label = None, None
            if rgb is not None:
                rr, cc = pix[w["inliers"], 0], pix[w["inliers"], 1]
                m = np.asarray(rgb)[rr, cc].astype(np.float64).mean(axis=0)
                colour = (float(m[0]), float(m[1]), float(m[2]))
                if self.classifier is not None:
                    label, _ = self.classifier.classify(colour)
            rng_m = float(np.hypot(*w["centre"]))
            out.append(ObjectDetection(
                stamp=stamp, type="cylinder", position=(float(cm[0]), float(cm[1]), 0.5 * w["top"]),
                approach=approach, colour_rgb=colour, colour_label=label, frame_seq=seq,
                quality=float(len(w["inliers"]) / (1.0 + rng_m * rng_m)),
                extra={"radius": w["radius"], "rms": w["rms"], "support": w["support"], "points": int(len(w["inliers"])), "top": w["top"],
                       "range": rng_m, "approach_info": a_info}))
        return out
