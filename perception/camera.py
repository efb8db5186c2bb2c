"""The pinhole camera model: intrinsics, back-projection, and the optical -> base -> map chain.

Frames (all right-handed, metres):

- **optical**: the camera's optical frame, x right, y down, z forward along the optical axis.
  Depth images hold z (depth along the optical axis), not the range along the ray.
- **base**: the robot base, x forward, y left, z up, origin on the floor under the base centre.
  The camera sits at ``CameraInfo.mount_xyz`` in this frame, pitched down by ``mount_pitch``.
- **map**: the static map frame, z up. A pose estimate ``(x, y, yaw)`` places the base in it.

Pixels are ``(u, v)`` = (column, row) of integer pixel centres; the principal point follows the
simulator's TinyRenderer convention (``cx = W / 2``, ``cy = H / 2 - 1``, see ``CameraInfo``).
All functions work on numpy arrays of points with shape (..., 3) or pixel arrays of any shape.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from robot_api.messages import CameraInfo

Pose = tuple[float, float, float]


class Intrinsics(NamedTuple):
    """Pinhole intrinsics in pixels: focal lengths and principal point."""

    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def intrinsics(width: int, height: int, fov_v: float, *, row_offset: float = -1.0) -> Intrinsics:
    """Intrinsics of a square-pixel pinhole camera from its image size and vertical field of view.

    Args:
        width, height: image size in pixels.
        fov_v: vertical field of view (rad), edge to edge.
        row_offset: added to ``height / 2`` for cy. The default -1 is pybullet's TinyRenderer,
            which samples integer pixel positions with the rows flipped; use -0.5 for the usual
            pixel-centre convention of a real camera.

    Returns:
        ``Intrinsics(fx, fy, cx, cy)`` with fx = fy = (height / 2) / tan(fov_v / 2) pixels.
    """
    if not (0.0 < fov_v < math.pi):
        raise ValueError(f"fov_v: expected an angle in (0, pi) rad, got {fov_v!r}")
    if width <= 0 or height <= 0:
        raise ValueError(f"image size: expected positive width and height, got {width}x{height}")
    f = (height / 2.0) / math.tan(fov_v / 2.0)
    return Intrinsics(f, f, width / 2.0, height / 2.0 + row_offset)


def _intr(info: CameraInfo | Intrinsics) -> Intrinsics:
    if isinstance(info, Intrinsics):
        return info
    return Intrinsics(info.fx, info.fy, info.cx, info.cy)


def back_project(u, v, depth, info: CameraInfo | Intrinsics) -> np.ndarray:
    """Pixels with depth to points in the optical frame.

    Args:
        u, v: pixel column and row (arrays of one shape, or scalars); may be fractional.
        depth: depth along the optical axis (m) at each pixel, same shape; NaN stays NaN.
        info: the camera's intrinsics (a ``CameraInfo`` or ``Intrinsics``).

    Returns:
        array (..., 3) of optical-frame points ``(x right, y down, z forward)`` in metres.
    """
    k = _intr(info)
    z = np.asarray(depth, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    x = (u - k.cx) * z / k.fx
    y = (v - k.cy) * z / k.fy
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def depth_to_points(depth: np.ndarray, info: CameraInfo | Intrinsics, *, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Every valid pixel of a depth image as an optical-frame point.

    Args:
        depth: (H, W) depth along the optical axis (m), NaN where there is no return.
        info: the camera's intrinsics.
        stride: take every ``stride``-th row and column.

    Returns:
        ``(points, pixels)``: (N, 3) optical-frame points (m) and (N, 2) their ``(row, col)``.
    """
    d = np.asarray(depth)[::stride, ::stride]
    rows, cols = np.nonzero(np.isfinite(d))
    rows_full, cols_full = rows * stride, cols * stride
    pts = back_project(cols_full, rows_full, d[rows, cols], info)
    return pts, np.stack([rows_full, cols_full], axis=1)


def project(points_optical: np.ndarray, info: CameraInfo | Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Optical-frame points to pixel coordinates.

    Returns:
        ``(uv, in_front)``: (..., 2) pixel ``(u, v)`` (NaN behind the camera) and a boolean mask of
        points with z > 0. Whether a pixel lies inside the image is left to the caller.
    """
    k = _intr(info)
    p = np.asarray(points_optical, dtype=np.float64)
    z = p[..., 2]
    front = z > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(front, k.fx * p[..., 0] / z + k.cx, np.nan)
        v = np.where(front, k.fy * p[..., 1] / z + k.cy, np.nan)
    return np.stack([u, v], axis=-1), front


# ------------------------------------------------------------------------------- transforms
def base_from_optical(info: CameraInfo) -> np.ndarray:
    """The 4x4 homogeneous transform of optical-frame points into the base frame.

    The optical axis (z) points along the base's forward axis pitched down by ``mount_pitch``;
    optical x is the base's right (-y); optical y is down, perpendicular to both.
    """
    cp, sp = math.cos(info.mount_pitch), math.sin(info.mount_pitch)
    rot = np.array([[0.0, -sp, cp],
                    [-1.0, 0.0, 0.0],
                    [0.0, -cp, -sp]])
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = info.mount_xyz
    return t


def map_from_base(pose: Pose) -> np.ndarray:
    """The 4x4 homogeneous transform of base-frame points into the map frame for pose (x, y, yaw)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    t[0, 3], t[1, 3] = x, y
    return t


def map_from_optical(info: CameraInfo, pose: Pose) -> np.ndarray:
    """The 4x4 transform of optical-frame points into the map frame (camera -> base -> map)."""
    return map_from_base(pose) @ base_from_optical(info)


def transform(points: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Apply a 4x4 homogeneous transform to points of shape (..., 3)."""
    p = np.asarray(points, dtype=np.float64)
    return p @ t[:3, :3].T + t[:3, 3]


def invert(t: np.ndarray) -> np.ndarray:
    """The inverse of a rigid 4x4 transform."""
    out = np.eye(4)
    rt = t[:3, :3].T
    out[:3, :3] = rt
    out[:3, 3] = -rt @ t[:3, 3]
    return out


def optical_to_map(points_optical: np.ndarray, info: CameraInfo, pose: Pose) -> np.ndarray:
    """Optical-frame points (..., 3) to map-frame points (..., 3) for base pose (x, y, yaw)."""
    return transform(points_optical, map_from_optical(info, pose))


def map_to_optical(points_map: np.ndarray, info: CameraInfo, pose: Pose) -> np.ndarray:
    """Map-frame points (..., 3) to optical-frame points (..., 3) for base pose (x, y, yaw)."""
    return transform(points_map, invert(map_from_optical(info, pose)))


def pixel_to_map(u, v, depth, info: CameraInfo, pose: Pose) -> np.ndarray:
    """Pixels ``(u, v)`` with depth along the optical axis (m) to map-frame points (..., 3)."""
    return optical_to_map(back_project(u, v, depth, info), info, pose)


def project_map_points(points_map: np.ndarray, info: CameraInfo, pose: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Map-frame points to pixels of the camera at base pose (x, y, yaw).

    Returns:
        ``(uv, depth, visible)``: (..., 2) pixel ``(u, v)``, (...) depth along the optical axis (m),
        and a mask of points in front of the camera whose pixel lies inside the image
        (``-0.5 <= u < W - 0.5`` and likewise for v).
    """
    p = map_to_optical(points_map, info, pose)
    uv, front = project(p, info)
    with np.errstate(invalid="ignore"):
        inside = (front & (uv[..., 0] >= -0.5) & (uv[..., 0] < info.width - 0.5)
                  & (uv[..., 1] >= -0.5) & (uv[..., 1] < info.height - 0.5))
    return uv, p[..., 2], inside


def ray_directions_map(u, v, info: CameraInfo, pose: Pose) -> np.ndarray:
    """Unit direction (..., 3) in the map frame of the ray through pixel ``(u, v)``."""
    d = back_project(u, v, np.ones_like(np.asarray(u, dtype=float)), info)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return d @ map_from_optical(info, pose)[:3, :3].T
