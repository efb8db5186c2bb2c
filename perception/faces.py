"""Faces: detection (Haar cascade), position (depth), orientation (static map), approach pose and
identity (normalized cross-correlation against the gallery).

The pipeline for one RGB-D pair (``detect_faces``):

1. ``cv2.CascadeClassifier.detectMultiScale`` on the grey RGB image (``FaceParams``), searched
   per depth band: only textured regions whose depth lies in the band and whose surface lies at
   picture heights, only at the box sizes a picture at that depth has, shrunk so that the
   smallest of them spans ``min_window`` px (``FaceDetector.boxes``). The full search over the
   whole image cost 14-24 ms per 320x240 frame, most of it on bare walls and floor. A region
   where the cascade finds nothing is searched for the gallery's faces themselves (normalized
   cross-correlation at the picture size its depth gives, ``gallery_search``): the cascade
   misses a few faces whatever its settings (LFW subset faces 13 and 30: no frontalface cascade
   finds them, so a woman could never be met), and the story needs only gallery people.
2. Depth: the valid depth pixels of the inner part of the box are back-projected; after a
   median/MAD outlier cut, a plane is fitted to them (the picture hangs flat on a wall) and the
   ray through the face centre is intersected with it. With too few points or a degenerate plane
   the median depth along the ray is used.
3. Identity: the picture region (its expected size from depth, ``picture_size``) is resampled so
   that a face spans the gallery's 25 px, foreshortened by the viewing angle, and every gallery
   face is matched by normalized cross-correlation over a few scales around it. The best score is
   the identity score (``unknown`` below ``identity_threshold``); where it is high, the match
   location also re-centres the face (the Haar box sits a few centimetres off the picture centre).
4. Orientation: ``perception.walls.wall_normal`` on the static map (nearest wall cell by
   breadth-first search, ``cv2.HoughLinesP`` on the wall boundary cells around it, the nearest
   line, refined by a total-least-squares fit of the boundary cells along it, the normal that
   points to the robot).
5. Approach pose: ``approach_distance`` out along the normal, facing the face
   (``perception.walls.approach_pose``).

Frames: pixels ``(u, v)``; positions in the map frame (m); see ``perception.camera``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from perception import camera
from perception.walls import WallParams, approach_pose, wall_normal
from robot_api.messages import CameraInfo, GalleryEntry, ObjectDetection

UNKNOWN = "unknown"


@dataclass(frozen=True)
class FaceParams:
    """Parameters of the face detector.

    Defaults were measured on 91 renders of 12 LFW faces at 0.6 to 2.6 m and up to 45 degrees
    off the wall normal (320x240, default noise): frontalface_alt with scale 1.1 and 3 neighbours
    found 91/91; scale 1.2 found 85/91; 5 neighbours lost up to 15. On the same renders the
    gallery match scored 0.65 to 0.99 (median 0.91) for the true person and at most 0.77 for any
    other gallery face: 0.8 accepts 90% of single detections with no wrong identity accepted
    (the robustifier votes over many detections; ``unknown`` casts no vote).

    Attributes:
        cascade: Haar cascade file name in ``cv2.data.haarcascades`` or a path.
        scale_factor: detectMultiScale's image pyramid step.
        min_neighbors: detectMultiScale's minimum overlapping detections.
        min_size, max_size: face box size limits (px); None for no upper limit.
        depth_bands: with a depth image the cascade searches each depth band (m, overlapping)
            separately: only the image region whose depth lies in the band and whose surface lies
            within ``height_range``, only at the box sizes a picture at that depth can have, on the
            region shrunk so that the smallest such box spans ``min_window`` px. A full-image
            search over all scales cost 14-24 ms per 320x240 frame; the banded one a few ms.
        box_fraction: the Haar box edge as a fraction of the picture's image size
            ``fy * picture_size / depth`` (measured 0.85-0.97 on our renders).
        height_range: heights (m above the floor) a face picture's surface can have (the
            arena hangs 0.3 m pictures with their centres at 0.35 m).
        min_window: the smallest box (px) searched after shrinking (the cascade's window is 20).
        roi_stride: depth pixels sampled every ``roi_stride`` rows and columns for the regions.
        roi_depth_margin: a band's region takes depths up to this fraction beyond the band (an
            oblique picture spans several depths).
        roi_box_margin, roi_margin_depth: the region is padded by this fraction of the band's
            largest box (taken at no nearer than ``roi_margin_depth`` m): the Haar box can reach
            past the picture, above the top of the wall.
        texture_std: grid cells whose grey standard deviation is below this hold no face (a
            bare wall or floor; the renderer's noise is 2 grey levels).
        blob_fraction: a region's textured blob must be this fraction of the smallest picture
            of its band wide and high (thinner blobs are wall edges and the like).
        inner_box: fraction of the box (centred) whose depth pixels are used.
        min_depth_pixels: fewer valid depth pixels than this: no detection.
        max_depth: faces farther than this (m) are ignored (depth noise, small boxes).
        picture_size: edge of a face picture on the wall (m); sets the expected image size.
        identity_threshold: best normalized cross-correlation below this gives ``unknown``.
        gallery_search: in a region where the cascade found nothing, a gallery face matching at
            least this well (normalized cross-correlation at the picture sizes the region's depths
            give, frontal and foreshortened) is a detection; None turns the search off.
        gallery_squeeze: widths (fractions of the height) the gallery search matches at.
        gallery_scales: picture sizes the gallery search matches at, relative to the one the
            region's median depth gives.
        recentre_threshold: identity score from which the match location re-centres the face.
        scales: relative picture sizes searched around the expected one.
        approach_distance: how far (m) from the face the approach pose stands.
        plane_agreement: the face's normal is the wall's from the static map (steady on a
            straight wall) where the picture's own plane, fitted to its depth pixels, agrees with
            it within this angle (rad); where they disagree (a round pillar, whose lines in the
            map are chords at any angle; a post; a ragged SLAM wall) or the map has no wall there,
            the picture's plane is the normal. Measured on renders of a face on a round pillar of
            0.6 m (default noise, 0.8 to 2.4 m, up to 40 degrees off): the map's line was 21.8
            degrees off, the depth plane at most 1.4.
        plane_max_depth: the picture's plane overrules the map only from nearer than this (m):
            farther, depth noise (which grows with the square of the distance) tilts the fit.
        wall: parameters of ``wall_normal``.
    """

    cascade: str = "haarcascade_frontalface_alt.xml"
    scale_factor: float = 1.05  # 1.1 missed off-axis faces (a smiling face 16 deg off-axis at 1.3 m)
    min_neighbors: int = 3
    min_size: tuple[int, int] = (20, 20)
    max_size: tuple[int, int] | None = None
    depth_bands: tuple[tuple[float, float], ...] = ((0.2, 1.1), (1.0, 1.9), (1.8, 3.0))
    box_fraction: tuple[float, float] = (0.7, 1.15)
    height_range: tuple[float, float] = (0.08, 0.7)
    min_window: float = 24.0
    roi_stride: int = 4
    roi_depth_margin: float = 0.2
    roi_box_margin: float = 0.25
    roi_margin_depth: float = 0.5
    texture_std: float = 4.0
    blob_fraction: float = 0.4
    inner_box: float = 0.5
    min_depth_pixels: int = 12
    max_depth: float = 3.0
    picture_size: float = 0.30
    identity_threshold: float = 0.8
    gallery_search: float | None = 0.86
    gallery_squeeze: tuple[float, ...] = (1.0, 0.8, 0.62)
    gallery_scales: tuple[float, ...] = (0.9, 1.0, 1.1)
    recentre_threshold: float = 0.6
    scales: tuple[float, ...] = (0.88, 0.94, 1.0, 1.06, 1.12)
    approach_distance: float = 0.5
    plane_agreement: float = math.radians(12.0)
    plane_max_depth: float = 2.5
    wall: WallParams = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.wall is None:
            object.__setattr__(self, "wall", WallParams())


# ================================================================================ depth
def surface_point(depth: np.ndarray, box: tuple[int, int, int, int], centre_uv: tuple[float, float],
                  info: CameraInfo, *, inner: float = 0.5, min_pixels: int = 12) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The optical-frame point where the ray through ``centre_uv`` meets the surface in ``box``.

    Args:
        depth: (H, W) depth along the optical axis (m), NaN for no return.
        box: ``(x, y, w, h)`` pixel box (column, row of the top-left corner, width, height).
        centre_uv: the pixel ``(u, v)`` whose ray is intersected.
        info: camera intrinsics.
        inner: fraction of the box (centred) whose depth pixels are used.
        min_pixels: fewer valid pixels: None.

    Returns:
        ``(point, plane_normal)``: the optical-frame point (m) and the fitted plane's unit normal
        (optical frame, toward the camera), or None for the normal where the median depth was
        used instead of a plane; None where the box has too few valid depth pixels.
    """
    x, y, w, h = box
    mw, mh = w * (1 - inner) / 2, h * (1 - inner) / 2
    r0, r1 = int(round(y + mh)), int(round(y + h - mh))
    c0, c1 = int(round(x + mw)), int(round(x + w - mw))
    H, W = depth.shape
    r0, r1, c0, c1 = max(r0, 0), min(r1, H), max(c0, 0), min(c1, W)
    patch = depth[r0:r1, c0:c1].astype(np.float64)
    vv, uu = np.nonzero(np.isfinite(patch))
    if len(vv) < min_pixels:
        return None
    z = patch[vv, uu]
    med = float(np.median(z))
    mad = float(np.median(np.abs(z - med)))
    keep = np.abs(z - med) <= max(3.0 * 1.4826 * mad, 0.02)
    ray = camera.back_project(centre_uv[0], centre_uv[1], 1.0, info)
    pts = camera.back_project(uu[keep] + c0, vv[keep] + r0, z[keep], info)
    if len(pts) >= max(min_pixels, 6):
        c = pts.mean(axis=0)
        _, s, vt = np.linalg.svd(pts - c, full_matrices=False)
        n = vt[2]
        denom = float(n @ ray)
        if s[1] > 1e-6 and abs(denom) > 0.2 * np.linalg.norm(ray):
            t = float(n @ c) / denom
            if t > 0:
                if float(n @ ray) > 0:  # toward the camera along the ray to the point, not the
                    n = -n              # optical axis (a wall nearly along it, at the image's edge)
                return ray * t, n
    return ray * med, None


def face_normal(wall, depth_normal, depth: float, params: FaceParams) -> tuple[float, float] | None:
    """The unit normal (map frame, toward the robot) of a face picture: the static map's wall
    normal ``wall`` (a ``perception.walls.WallEstimate`` or None) where the picture's own plane
    ``depth_normal`` (map frame, from its depth pixels, or None) agrees within
    ``params.plane_agreement``; the picture's plane where they disagree or there is no wall
    (a flat picture on a round pillar or a post: the map's nearest line is a chord), when seen
    from nearer than ``params.plane_max_depth`` m and the plane stands upright."""
    plane = None
    if depth_normal is not None and depth <= params.plane_max_depth:
        hn = np.asarray(depth_normal[:2], dtype=float)
        if np.hypot(*hn) > 0.8:  # an upright plane (a picture on a wall), not the floor
            plane = hn / np.hypot(*hn)
    if wall is None:
        return None if plane is None else (float(plane[0]), float(plane[1]))
    if plane is None or wall.method != "pillar" and float(np.dot(plane, wall.normal)) >= math.cos(params.plane_agreement):
        return wall.normal
    return (float(plane[0]), float(plane[1]))


# ================================================================================ identity
def match_gallery(grey: np.ndarray, centre_uv: tuple[float, float], size_px: float, squeeze: float,
                  gallery: Sequence[GalleryEntry], *, scales: Sequence[float] = (0.88, 0.94, 1.0, 1.06, 1.12)):
    """Match every gallery face against the picture around ``centre_uv``.

    The region around the expected picture (``size_px`` high, ``size_px * squeeze`` wide) is
    resampled so that, at each relative scale, the picture would span the gallery face's own size
    (25 px); each gallery face is matched there by ``cv2.matchTemplate`` (TM_CCOEFF_NORMED).

    Returns:
        ``(scores, best_index, best_uv)``: the best score per gallery entry, the index of the best
        entry (None for an empty gallery), and the image pixel of the best match's centre.
    """
    if not gallery:
        return np.zeros(0), None, centre_uv
    th, tw = gallery[0].face.shape[:2]
    templates = [np.asarray(g.face, dtype=np.uint8) for g in gallery]
    H, W = grey.shape
    scores = np.full(len(gallery), -1.0)
    best = (-2.0, None, centre_uv)
    for s in scales:
        sy = th / (size_px * s)  # image px -> template px (vertical)
        sx = tw / (size_px * s * max(squeeze, 0.3))
        hw, hh = 0.9 * size_px * s * max(squeeze, 0.3), 0.9 * size_px * s
        x0, x1 = int(math.floor(centre_uv[0] - hw)), int(math.ceil(centre_uv[0] + hw)) + 1
        y0, y1 = int(math.floor(centre_uv[1] - hh)), int(math.ceil(centre_uv[1] + hh)) + 1
        x0c, x1c, y0c, y1c = max(x0, 0), min(x1, W), max(y0, 0), min(y1, H)
        if x1c - x0c < 4 or y1c - y0c < 4:
            continue
        roi = grey[y0c:y1c, x0c:x1c]
        out_w, out_h = int(round(roi.shape[1] * sx)), int(round(roi.shape[0] * sy))
        if out_w < tw or out_h < th:
            continue
        small = cv2.resize(roi, (out_w, out_h), interpolation=cv2.INTER_AREA)
        for i, t in enumerate(templates):
            res = cv2.matchTemplate(small, t, cv2.TM_CCOEFF_NORMED)
            _, mx, _, loc = cv2.minMaxLoc(res)
            if mx > scores[i]:
                scores[i] = mx
            if mx > best[0]:
                # template centre in small-image px -> image px
                cu = x0c + (loc[0] + (tw - 1) / 2.0 + 0.5) / sx - 0.5
                cv = y0c + (loc[1] + (th - 1) / 2.0 + 0.5) / sy - 0.5
                best = (mx, i, (cu, cv))
    return scores, best[1], best[2]


def _dedupe_boxes(boxes, *, iou: float = 0.4) -> np.ndarray:
    """Boxes ``(x, y, w, h)`` with those overlapping an earlier one by more than ``iou`` dropped."""
    keep: list = []
    for b in boxes:
        x, y, w, h = b
        dup = False
        for k in keep:
            ix = max(0.0, min(x + w, k[0] + k[2]) - max(x, k[0]))
            iy = max(0.0, min(y + h, k[1] + k[3]) - max(y, k[1]))
            inter = ix * iy
            if inter > iou * (w * h + k[2] * k[3] - inter):
                dup = True
                break
        if not dup:
            keep.append(b)
    return np.asarray(keep, dtype=float).reshape(-1, 4)


# ================================================================================ the detector
class FaceDetector:
    """Finds faces in an RGB-D pair and turns them into ``ObjectDetection``s (map frame).

    Args:
        info: the camera's intrinsics and mount.
        grid: the static map (``OccupancyGrid``).
        gallery: the known people.
        params: detector parameters.
    """

    def __init__(self, info: CameraInfo, grid, gallery: Sequence[GalleryEntry] = (), params: FaceParams | None = None):
        self.info = info
        self.grid = grid
        self.gallery = tuple(gallery)
        self.params = params or FaceParams()
        path = self.params.cascade
        if not path.startswith("/"):
            path = cv2.data.haarcascades + path
        self._cascade = cv2.CascadeClassifier(path)
        if self._cascade.empty():
            raise ValueError(f"cascade: cannot load {path}")

    def boxes(self, grey: np.ndarray, depth: np.ndarray | None = None) -> np.ndarray:
        """Haar cascade boxes ``(x, y, w, h)`` (px) in a grey uint8 image, shape (N, 4).

        Without ``depth`` the whole image is searched at every scale from ``min_size``; with the
        registered depth image, each of ``depth_bands`` is searched on its own region and scales
        (see ``FaceParams``) and overlapping boxes of neighbouring bands are merged."""
        p = self.params
        if depth is None:
            return self._cascade_boxes(grey, tuple(p.min_size), None if p.max_size is None else tuple(p.max_size))
        found = []
        for sub, (x0, y0), f, lo, hi, z in self._band_regions(grey, depth):
            here = self._cascade_boxes(sub, lo, hi)
            if not len(here) and p.gallery_search is not None and self.gallery and z is not None:
                here = self._gallery_boxes(sub, self.info.fy * p.picture_size / z / f)
            for x, y, w, h in here:
                found.append((x0 + x * f, y0 + y * f, w * f, h * f))
        return _dedupe_boxes(found)

    def _gallery_boxes(self, sub: np.ndarray, size: float) -> list:
        """Boxes (the size the cascade would give) where a gallery face matches in ``sub`` at
        least ``gallery_search`` (TM_CCOEFF_NORMED); the picture is ``size`` px of ``sub`` high
        (from the region's depth), searched at ``gallery_scales`` of it and each of
        ``gallery_squeeze`` (foreshortened widths)."""
        p = self.params
        th, tw = self.gallery[0].face.shape[:2]
        templates = [np.asarray(g.face, dtype=np.uint8) for g in self.gallery]
        best = None
        for k in p.gallery_scales:
            for sq in p.gallery_squeeze:
                sy, sx = th / (size * k), tw / (size * k * sq)
                out_w, out_h = int(round(sub.shape[1] * sx)), int(round(sub.shape[0] * sy))
                if out_w < tw or out_h < th or sy > 1.5:  # a picture far smaller than the template: no
                    continue
                small = cv2.resize(sub, (out_w, out_h), interpolation=cv2.INTER_AREA)
                for t in templates:
                    _, mx, _, loc = cv2.minMaxLoc(cv2.matchTemplate(small, t, cv2.TM_CCOEFF_NORMED))
                    if mx >= p.gallery_search and (best is None or mx > best[0]):
                        best = (mx, (loc[0] + tw / 2.0) / sx, (loc[1] + th / 2.0) / sy, size * k)
        if best is None:
            return []
        _, cu, cv, pic = best
        b = 0.5 * (p.box_fraction[0] + p.box_fraction[1]) * pic
        return [(cu - b / 2.0, cv - b / 2.0, b, b)]

    def _cascade_boxes(self, grey: np.ndarray, min_size, max_size) -> np.ndarray:
        p = self.params
        kw = {"scaleFactor": p.scale_factor, "minNeighbors": p.min_neighbors, "minSize": tuple(min_size)}
        if max_size is not None:
            kw["maxSize"] = tuple(max_size)
        det = self._cascade.detectMultiScale(grey, **kw)
        return np.asarray(det, dtype=int).reshape(-1, 4)

    def _heights(self, shape: tuple[int, int]) -> np.ndarray:
        """Base-frame height per unit optical depth of the strided pixel grid (cached)."""
        key = (shape, self.params.roi_stride)
        if getattr(self, "_height_key", None) != key:
            s = self.params.roi_stride
            rows, cols = np.mgrid[s // 2:shape[0]:s, s // 2:shape[1]:s]
            rays = camera.back_project(cols, rows, np.ones(rows.shape), self.info)
            self._height_rays = rays @ camera.base_from_optical(self.info)[2, :3]
            self._height_key = key
        return self._height_rays

    def _band_regions(self, grey: np.ndarray, depth: np.ndarray):
        """The regions the cascade searches: ``(sub_image, (x0, y0), shrink, min_size, max_size,
        median depth or None)``.

        On a grid of ``roi_stride`` px cells: cells with depth and a surface within
        ``height_range``; textured cells (grey standard deviation in the cell at least
        ``texture_std``: a bare wall or floor holds no face); per depth band, the textured cells
        in the band are closed (holes in a face) and opened with a square of the smallest
        picture the band can hold (thin lines such as wall edges go), and each connected blob,
        padded, is one region, searched at the box sizes of the blob's own depths (all of them: a
        face at one end of a long blob must not fall outside; widened by ``roi_depth_margin``,
        within the band's), shrunk to ``min_window``."""
        p = self.params
        s = p.roi_stride
        H, W = grey.shape
        gh, gw = H // s, W // s
        z = np.asarray(depth)[s // 2::s, s // 2::s][:gh, :gw]
        hz = self._heights(depth.shape)[:gh, :gw]
        g = grey[:gh * s, :gw * s].astype(np.float32)
        mean = cv2.resize(g, (gw, gh), interpolation=cv2.INTER_AREA)
        mean2 = cv2.resize(g * g, (gw, gh), interpolation=cv2.INTER_AREA)
        textured = (mean2 - mean * mean) >= p.texture_std ** 2
        with np.errstate(invalid="ignore"):
            h = hz * z + self.info.mount_xyz[2]
            ok = np.isfinite(z) & (h >= p.height_range[0]) & (h <= p.height_range[1]) & textured
        pic = self.info.fy * p.picture_size
        out = []
        for d0, d1 in p.depth_bands:
            with np.errstate(invalid="ignore"):  # a picture seen obliquely spans a range of depths
                m = ok & (z >= d0 * (1.0 - p.roi_depth_margin)) & (z <= d1 * (1.0 + p.roi_depth_margin))
            if not m.any():
                continue
            lo_px = max(float(p.min_size[0]), p.box_fraction[0] * pic / d1)
            hi_px = p.box_fraction[1] * pic / max(d0, 1e-3)
            if p.max_size is not None:
                hi_px = min(hi_px, float(p.max_size[0]))
            if hi_px < lo_px:
                continue
            k = max(1, int(p.blob_fraction * pic / d1 / s))
            kc = max(3, k | 1)
            m8 = cv2.morphologyEx(m.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((kc, kc), np.uint8))
            if k > 1:
                m8 = cv2.morphologyEx(m8, cv2.MORPH_OPEN, np.ones((k, k), np.uint8))
            n, labels, stats, _ = cv2.connectedComponentsWithStats(m8, connectivity=8)
            # the box may reach past the picture (and past the top of the wall): a margin around
            pad = s + int(math.ceil(p.roi_box_margin * p.box_fraction[1] * pic / max(d0, p.roi_margin_depth)))
            f = max(1.0, lo_px / p.min_window)  # the band's resolution: a face at a blob's far end is not shrunk below it
            for i, (x, y, w, hh, _area) in enumerate(stats[1:n], start=1):
                # the blob's own depths narrow the band's box sizes (fewer pyramid levels): a
                # picture spans only the depths of its stretch of wall (percentiles cut a face at
                # the near end of a long oblique blob: Gargamel went unseen in one world)
                zb = z[(labels == i) & m]
                zmed = float(np.median(zb)) if len(zb) else None
                if zmed is not None and (hh * s < 0.6 * pic / zmed or w * s < 0.4 * pic / zmed):
                    zmed = None  # too small a blob for a whole picture: no gallery search there
                if len(zb):
                    zlo, zhi = float(zb.min()), float(zb.max())
                    b_lo = max(lo_px, p.box_fraction[0] * pic / (zhi * (1.0 + p.roi_depth_margin)))
                    b_hi = min(hi_px, p.box_fraction[1] * pic / max(zlo * (1.0 - p.roi_depth_margin), 1e-3))
                    if b_hi < b_lo:
                        b_lo, b_hi = lo_px, hi_px
                else:
                    b_lo, b_hi = lo_px, hi_px
                r0, r1 = max(0, y * s - pad), min(H, (y + hh) * s + pad)
                c0, c1 = max(0, x * s - pad), min(W, (x + w) * s + pad)
                sub = grey[r0:r1, c0:c1]
                fx = 1.0
                if f > 1.05:
                    sub = cv2.resize(sub, (max(1, int(round(sub.shape[1] / f))), max(1, int(round(sub.shape[0] / f)))),
                                     interpolation=cv2.INTER_AREA)
                    fx = (c1 - c0) / sub.shape[1]
                lo = int(max(20, math.floor(b_lo / fx)))
                hi = int(math.ceil(b_hi / fx))
                if min(sub.shape) < lo:
                    continue
                out.append((sub, (c0, r0), fx, (lo, lo), (hi, hi), zmed))
        return out

    def detect(self, rgb: np.ndarray, depth: np.ndarray, pose: tuple[float, float, float], *,
               stamp: float = 0.0, seq: int = 0) -> list[ObjectDetection]:
        """Faces in one RGB-D pair.

        Args:
            rgb: (H, W, 3) uint8 RGB image.
            depth: (H, W) float depth along the optical axis (m), NaN for no return, registered
                to ``rgb`` (same camera, paired by stamp).
            pose: the base pose estimate (x, y, yaw) in the map frame at the image stamp.
            stamp, seq: copied into the detections.

        Returns:
            one ``ObjectDetection`` (type ``face``) per face with a valid depth; ``extra`` holds
            ``box`` (px), ``normal`` (map, unit, toward the robot; None without a wall),
            ``depth_normal`` (the fitted picture plane's normal in the map frame, or None),
            ``wall_method``, ``depth`` (m along the optical axis) and ``scores`` (per gallery name).
        """
        p = self.params
        info = self.info
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        t_map = camera.map_from_optical(info, pose)
        out = []
        for x, y, w, h in self.boxes(grey, depth):
            box = (int(round(x)), int(round(y)), int(round(w)), int(round(h)))
            centre = (x + w / 2.0 - 0.5, y + h / 2.0 - 0.5)
            sp = surface_point(depth, box, centre, info, inner=p.inner_box, min_pixels=p.min_depth_pixels)
            if sp is None:
                continue
            pt, plane_n = sp
            if not (0.0 < pt[2] <= p.max_depth):
                continue
            world = camera.transform(pt, t_map)
            cam_xy = t_map[:2, 3]
            wall = wall_normal(self.grid, world[0], world[1], (cam_xy[0], cam_xy[1]), params=p.wall)
            # foreshortening of the picture's width: cos of the angle between view ray and normal
            squeeze = 1.0
            depth_normal = None
            if plane_n is not None:
                depth_normal = t_map[:3, :3] @ plane_n
            view = world[:2] - cam_xy
            # the picture's normal as the detection will give it (``face_normal``: the picture's
            # own plane where the map's line disagrees, on a pillar or a post), else the plane's
            nrm = face_normal(wall, depth_normal, float(pt[2]), p)
            if nrm is None and depth_normal is not None:
                nrm = depth_normal[:2]
            if nrm is not None and np.hypot(*view) > 0:
                squeeze = float(np.clip(abs(np.dot(view, nrm)) / (np.hypot(*view) * max(np.hypot(*nrm), 1e-9)), 0.3, 1.0))
            size_px = info.fy * p.picture_size / pt[2]
            scores, best, best_uv = match_gallery(grey, centre, size_px, squeeze, self.gallery, scales=p.scales)
            score = float(scores[best]) if best is not None else 0.0
            identity = self.gallery[best].name if best is not None and score >= p.identity_threshold else UNKNOWN
            if best is not None and score >= p.recentre_threshold:
                sp2 = surface_point(depth, box, best_uv, info, inner=p.inner_box, min_pixels=p.min_depth_pixels)
                if sp2 is not None:
                    pt = sp2[0]
                    world = camera.transform(pt, t_map)
                    centre = best_uv
                    if wall is not None:
                        wall = wall_normal(self.grid, world[0], world[1], (cam_xy[0], cam_xy[1]), params=p.wall) or wall
            normal = face_normal(wall, depth_normal, float(pt[2]), p)
            approach = (approach_pose((world[0], world[1]), normal, distance=p.approach_distance)
                        if normal is not None else None)
            half = size_px / 2
            cu, cv = centre
            crop = rgb[max(0, int(cv - half)):int(cv + half) + 1, max(0, int(cu - half * squeeze)):int(cu + half * squeeze) + 1].copy()
            out.append(ObjectDetection(
                stamp=stamp, type="face", position=(float(world[0]), float(world[1]), float(world[2])),
                approach=approach, identity=identity, identity_score=score, image=crop, frame_seq=seq,
                quality=score if best is not None else 0.0,
                extra={"box": box, "centre_uv": (float(cu), float(cv)), "normal": normal,
                       "depth_normal": None if depth_normal is None else tuple(float(v) for v in depth_normal),
                       "wall_method": None if wall is None else wall.method, "depth": float(pt[2]),
                       "scores": {g.name: float(s) for g, s in zip(self.gallery, scores)}}))
        return out
