"""Faces: wall normals on synthetic and real maps, depth and identity on pasted faces, and a
rendered scene against ground truth."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from navigation.grid import OccupancyGrid
from perception import camera
from perception.faces import FaceDetector, FaceParams, WallParams, approach_pose, nearest_wall_cell, wall_normal
from robot_api.messages import CameraInfo, GalleryEntry

MAPS = Path(__file__).resolve().parents[2].parent / "shared" / "maps"


def angle_deg(a, b):
    return math.degrees(math.acos(np.clip(np.dot(a, b) / (np.hypot(*a) * np.hypot(*b)), -1.0, 1.0)))


def grid_with(draw, size=60, res=0.05):
    img = np.zeros((size, size), np.uint8)
    draw(img)
    data = np.where(img > 0, 100, 0).astype(np.int8)
    return OccupancyGrid(data, res, (0.0, 0.0, 0.0))


def test_bfs_finds_the_nearest_wall_cell_within_reach():
    occ = np.zeros((20, 20), bool)
    occ[:, 15:] = True
    assert nearest_wall_cell(occ, (10, 11), max_cells=5) == (10, 15)
    assert nearest_wall_cell(occ, (10, 5), max_cells=5) is None
    assert nearest_wall_cell(occ, (10, 16), max_cells=5) == (10, 16)


def test_straight_wall_normal_points_to_the_robot():
    g = grid_with(lambda im: im.__setitem__((slice(None), slice(40, 43)), 1))  # wall at x = 2.0 m
    for side, want in (((0.5, 1.5), (-1.0, 0.0)),):
        est = wall_normal(g, 1.98, 1.5, side)
        assert est is not None and angle_deg(est.normal, want) < 1.0
    approach = approach_pose((1.98, 1.5), est.normal, distance=0.5)
    assert approach == pytest.approx((1.48, 1.5, 0.0), abs=1e-9)


@pytest.mark.parametrize("deg", [12.0, 33.0, 57.0, 78.0])
def test_rotated_wall_normal(deg):
    a = math.radians(deg)
    res, size = 0.05, 80
    c = size / 2
    d = np.array([math.cos(a), math.sin(a)])  # wall direction in the world (x right, y up)
    p0, p1 = (c - 40 * d[0], c + 40 * d[1]), (c + 40 * d[0], c - 40 * d[1])  # image (col, row): rows flip y
    g = grid_with(lambda im: cv2.line(im, (int(round(p0[0])), int(round(p0[1]))), (int(round(p1[0])), int(round(p1[1]))), 1, 2),
                  size=size, res=res)
    centre = np.array(g.cell_to_world(size // 2, size // 2))
    n_true = np.array([-d[1], d[0]])
    robot = centre + 1.0 * n_true
    est = wall_normal(g, *(centre + 0.03 * n_true), robot)
    assert est is not None
    assert angle_deg(est.normal, n_true) < 3.0


def test_pillar_normal_is_radial():
    g = grid_with(lambda im: cv2.circle(im, (30, 30), 3, 1, -1))
    cx, cy = g.cell_to_world(30, 30)
    for ang in (0.3, 2.0, -2.5):
        n = np.array([math.cos(ang), math.sin(ang)])
        x, y = cx + 0.2 * n[0], cy + 0.2 * n[1]
        est = wall_normal(g, x, y, (cx + 1.5 * n[0], cy + 1.5 * n[1]))
        assert est.method == "pillar" and angle_deg(est.normal, n) < 10.0


@pytest.mark.skipif(not (MAPS / "turtlebot3_world.yaml").exists(), reason="shared maps not present")
def test_real_slam_map_walls_get_correct_normals():
    from sim.placement import WallField, wall_mount  # ground truth: where the simulator hangs faces

    g = OccupancyGrid.from_map_server(MAPS / "turtlebot3_world.yaml")
    field = WallField.from_grid(g)
    rng = np.random.default_rng(0)
    free = np.argwhere(g.free & (field.dist > 1.5) & (field.dist < 4))
    errs = []
    for k in rng.choice(len(free), 150, replace=False):
        m = wall_mount(g, g.cell_to_world(*free[k]), field)
        x, y = m.x + rng.normal(0, 0.02), m.y + rng.normal(0, 0.02)  # a noisy face position
        est = wall_normal(g, x, y, (m.x + 1.0 * m.nx, m.y + 1.0 * m.ny))
        errs.append(180.0 if est is None else angle_deg(est.normal, (m.nx, m.ny)))
    errs = np.array(errs)
    assert np.median(errs) <= 5.0  # issue 3's acceptance figure
    assert np.percentile(errs, 75) <= 15.0  # the tail is round pillars (see the report)


# ----------------------------------------------------------------------------- pasted faces
def lfw():
    from skimage.data import lfw_subset

    return np.clip(np.rint(lfw_subset() * 255), 0, 255).astype(np.uint8)


def test_pasted_face_position_and_identity():
    faces = lfw()
    info = CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.10, 0.0, 0.35))
    # a wall 1.5 m ahead (x = 1.6 in the map; robot at the origin facing +x), face 0.3 m wide
    z = 1.5
    size = int(round(info.fy * 0.30 / z))
    img = np.full((240, 320, 3), 120, np.uint8)
    cu, cv = 180, 100
    big = cv2.resize(faces[11], (size, size), interpolation=cv2.INTER_CUBIC)
    img[cv - size // 2:cv - size // 2 + size, cu - size // 2:cu - size // 2 + size] = big[..., None]
    depth = np.full((240, 320), z, np.float32)
    occ = np.zeros((60, 60), np.int8)
    occ[:, 32:36] = 100  # wall cells from x = 1.6 m
    grid = OccupancyGrid(occ, 0.05, (0.0, -1.5, 0.0))
    gallery = [GalleryEntry(n, faces[i], "woman") for n, i in (("anna", 40), ("berta", 11), ("cilka", 3))]
    det = FaceDetector(info, grid, gallery)
    (d,) = det.detect(img, depth, (0.0, 0.0, 0.0))
    want = camera.pixel_to_map(cu - 0.5 if size % 2 == 0 else cu, cv - 0.5 if size % 2 == 0 else cv, z, info, (0, 0, 0))
    assert np.linalg.norm(np.array(d.position) - want) < 0.02
    assert d.identity == "berta" and d.identity_score > 0.9
    assert d.extra["scores"]["anna"] < 0.8
    assert angle_deg(d.extra["normal"], (-1.0, 0.0)) < 1.0
    assert d.approach[2] == pytest.approx(0.0, abs=0.02)
    # a stranger is unknown
    det2 = FaceDetector(info, grid, [gallery[0], gallery[2]])
    (d2,) = det2.detect(img, depth, (0.0, 0.0, 0.0))
    assert d2.identity == "unknown"


# ----------------------------------------------------------------------------- the banded search
def _pasted(z, *, cu=180, cv=None, face=11):
    """A grey wall at optical depth z with LFW face ``face`` pasted as a 0.3 m picture centred at
    height 0.35 m (row ``cv`` when given), as the camera at 0.35 m sees it."""
    info = CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.10, 0.0, 0.35))
    size = int(round(info.fy * 0.30 / z))
    cv = int(round(info.cy)) if cv is None else cv
    img = np.full((240, 320), 120, np.uint8)
    big = cv2.resize(lfw()[face], (size, size), interpolation=cv2.INTER_CUBIC)
    r0, c0 = cv - size // 2, cu - size // 2
    rs, cs = slice(max(r0, 0), min(r0 + size, 240)), slice(max(c0, 0), min(c0 + size, 320))
    img[rs, cs] = big[rs.start - r0:rs.stop - r0, cs.start - c0:cs.stop - c0]
    return info, img, np.full((240, 320), z, np.float32)


@pytest.mark.parametrize("z", [0.6, 1.0, 1.5, 2.2])
def test_banded_search_finds_what_the_full_search_finds(z):
    info, img, depth = _pasted(z)
    det = FaceDetector(info, None)
    full = det.boxes(img)
    banded = det.boxes(img, depth)
    assert len(full) == 1 and len(banded) == 1
    (x, y, w, h), (fx, fy, fw, fh) = np.asarray(banded[0], float), np.asarray(full[0], float)
    # the same face: centres within a tenth of its size, sizes within 15% (other pyramid scales)
    assert math.hypot(x + w / 2 - fx - fw / 2, y + h / 2 - fy - fh / 2) <= max(2.0, 0.1 * fw)
    assert abs(w / fw - 1.0) <= 0.15


def test_banded_search_skips_bare_walls_and_out_of_band_depth():
    info, img, depth = _pasted(1.2)
    det = FaceDetector(info, None)
    bare = np.full_like(img, 120)
    assert det._band_regions(bare, depth) == []  # no texture: nothing to search
    regions = det._band_regions(img, depth)
    assert regions and sum(s.size for s, *_ in regions) < 0.25 * img.size
    assert len(det.boxes(img, np.full_like(depth, np.nan))) == 0  # no depth: no picture on a wall


# ----------------------------------------------------------------------------- the gallery search
def _entry(name, face):
    return GalleryEntry(name, lfw()[face], "woman")


@pytest.mark.parametrize("z", [0.7, 1.2, 1.8])
def test_a_gallery_face_the_cascade_misses_is_found_by_the_gallery_search(z):
    # LFW face 30: no frontalface cascade finds it at any size (a woman who could never be met)
    info, img, depth = _pasted(z, face=30)
    plain = FaceDetector(info, None, [_entry("eva", 30), _entry("ana", 11)],
                         params=FaceParams(gallery_search=None))
    assert len(plain.boxes(img, depth)) == 0
    det = FaceDetector(info, None, [_entry("eva", 30), _entry("ana", 11)])
    (box,) = det.boxes(img, depth)
    x, y, w, h = box
    size = info.fy * 0.30 / z
    # the box sits on the picture (centre within a tenth of its size), the cascade's box size
    assert math.hypot(x + w / 2 - 180, y + h / 2 - info.cy) <= 0.1 * size
    assert 0.7 * size <= w <= 1.15 * size


def test_the_gallery_search_finds_no_stranger_and_leaves_cascade_faces_alone():
    info, img, depth = _pasted(1.2, face=30)
    # a stranger the cascade misses stays unseen: the search looks only for the gallery's faces
    assert len(FaceDetector(info, None, [_entry("ana", 11), _entry("dora", 44)]).boxes(img, depth)) == 0
    # a face the cascade finds gets the cascade's box, with or without the search
    info, img, depth = _pasted(1.2, face=11)
    on = FaceDetector(info, None, [_entry("ana", 11)]).boxes(img, depth)
    off = FaceDetector(info, None, [_entry("ana", 11)], params=FaceParams(gallery_search=None)).boxes(img, depth)
    assert np.array_equal(np.asarray(on), np.asarray(off)) and len(on) == 1
