"""Camera model: intrinsics, back-projection round trips, the optical -> base -> map chain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception import camera
from robot_api.messages import CameraInfo


def info(pitch=0.0):
    return CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.10, 0.0, 0.35), pitch)


def test_intrinsics_match_camera_info():
    ci = info()
    k = camera.intrinsics(320, 240, math.radians(60))
    assert k == pytest.approx((ci.fx, ci.fy, ci.cx, ci.cy))
    assert k.fy == pytest.approx(120 / math.tan(math.radians(30)))
    assert np.allclose(k.K, ci.K)
    assert camera.intrinsics(640, 480, 1.0, row_offset=-0.5).cy == 239.5
    with pytest.raises(ValueError):
        camera.intrinsics(320, 240, 0.0)


def test_principal_point_back_projects_onto_the_optical_axis():
    ci = info()
    p = camera.back_project(ci.cx, ci.cy, 2.0, ci)
    assert p == pytest.approx([0.0, 0.0, 2.0])
    # straight ahead of the base, at the camera's height
    m = camera.optical_to_map(p, ci, (1.0, 2.0, math.pi / 2))
    assert m == pytest.approx([1.0, 2.0 + 0.1 + 2.0, 0.35])


def test_matches_an_independent_back_projection():
    ci = info()
    rng = np.random.default_rng(0)
    u, v = rng.uniform(0, 320, 50), rng.uniform(0, 240, 50)
    z = rng.uniform(0.3, 4.0, 50)
    pose = (0.7, -1.2, 2.5)
    got = camera.pixel_to_map(u, v, z, ci, pose)
    xo, yo = (u - ci.cx) * z / ci.fx, (v - ci.cy) * z / ci.fy
    bx, by, bz = z + 0.10, -xo, -yo + 0.35
    c, s = math.cos(pose[2]), math.sin(pose[2])
    want = np.stack([pose[0] + c * bx - s * by, pose[1] + s * bx + c * by, bz], axis=1)
    assert np.allclose(got, want, atol=1e-12)


@pytest.mark.parametrize("pitch", [0.0, 0.2, -0.1])
def test_round_trip_map_to_pixels_and_back(pitch):
    ci = info(pitch)
    pose = (-0.4, 0.9, -2.0)
    rng = np.random.default_rng(1)
    u, v = rng.integers(0, 320, 100), rng.integers(0, 240, 100)
    z = rng.uniform(0.2, 5.0, 100)
    pts = camera.pixel_to_map(u, v, z, ci, pose)
    uv, depth, visible = camera.project_map_points(pts, ci, pose)
    assert visible.all()
    assert np.allclose(uv, np.stack([u, v], axis=1), atol=1e-9)
    assert np.allclose(depth, z, atol=1e-12)


def test_pitch_down_sees_the_floor_ahead():
    ci = info(math.radians(20))
    # the principal ray hits the floor (z = 0) at 0.35 / tan(20 deg) ahead of the camera
    d = camera.ray_directions_map(ci.cx, ci.cy, ci, (0.0, 0.0, 0.0))
    t = 0.35 / -d[2]
    hit = np.array([0.10, 0.0, 0.35]) + t * d
    assert hit == pytest.approx([0.10 + 0.35 / math.tan(math.radians(20)), 0.0, 0.0], abs=1e-9)


def test_transforms_invert_and_points_behind_are_not_visible():
    ci = info(0.1)
    t = camera.map_from_optical(ci, (1.0, 2.0, 0.3))
    assert np.allclose(camera.invert(t) @ t, np.eye(4))
    uv, depth, vis = camera.project_map_points(np.array([[-5.0, 2.0, 0.35]]), ci, (1.0, 2.0, 0.0))
    assert not vis[0] and depth[0] < 0


def test_depth_to_points_skips_nan():
    ci = info()
    d = np.full((240, 320), 2.0, dtype=np.float32)
    d[:10] = np.nan
    pts, pix = camera.depth_to_points(d, ci, stride=4)
    assert len(pts) == len(pix) == (240 - 12) // 4 * 80
    assert np.allclose(pts[:, 2], 2.0)
