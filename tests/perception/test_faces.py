"""Faces: depth and identity on pasted faces, the banded cascade search and the gallery search
(wall normals: ``test_walls.py``; rendered scenes: ``test_scenes.py``)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from navigation.grid import OccupancyGrid
from perception import camera
from perception.faces import FaceDetector, FaceParams
from robot_api.messages import CameraInfo, GalleryEntry


def angle_deg(a, b):
    return math.degrees(math.acos(np.clip(np.dot(a, b) / (np.hypot(*a) * np.hypot(*b)), -1.0, 1.0)))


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


def test_the_picture_plane_normal_faces_the_camera_along_the_ray_at_the_image_edge():
    """A picture on a wall nearly along the optical axis, seen at the image's edge (the default
    world's ana from 1.4 m, 31 degrees off the axis): its normal toward the camera has a small
    positive optical z. Taken toward the optical axis instead, it pointed into the wall, the face
    was approached from behind the wall and she never heard the robot."""
    from perception.faces import surface_point

    info = CameraInfo(320, 240, math.radians(75), 0.05, 12.0, 5.0, (0.10, 0.0, 0.35))
    # optical frame: x right, y down, z forward; the wall plane x = 0.55 + 0.08 z, a picture on
    # its camera side (normal toward the camera: -x, a little +z)
    normal = np.array([-1.0, 0.0, 0.08]) / math.hypot(1.0, 0.08)
    fx = info.fx
    cx, cy = info.width / 2 - 0.5, info.height / 2 - 0.5
    rows, cols = np.mgrid[0:info.height, 0:info.width]
    dx, dy = (cols - cx) / fx, (rows - cy) / fx
    # ray (dx, dy, 1) * z meets x = 0.55 + 0.08 z where z (dx - 0.08) = 0.55
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(dx > 0.09, 0.55 / (dx - 0.08), np.nan)
    u = int(round(cx + fx * (0.08 + 0.55 / 1.0)))  # the column where the wall is 1 m deep
    box = (u - 12, int(cy) - 12, 24, 24)
    point, n = surface_point(z.astype(np.float32), box, (u, cy), info)
    ray = point / np.linalg.norm(point)
    assert n is not None and float(n @ ray) < 0
    assert float(n @ normal) > math.cos(math.radians(5))
