"""Meshes and textures the simulator builds: a torus, a textured quad, picture images."""

from __future__ import annotations

import math

import numpy as np

from robot_api.messages import COLOURS

#: Nominal RGB (0..1) of the six object colours as painted in the simulator.
PAINT: dict[str, tuple[float, float, float]] = {
    "black": (0.06, 0.06, 0.06),
    "white": (0.95, 0.95, 0.95),
    "red": (0.85, 0.08, 0.08),
    "green": (0.10, 0.70, 0.15),
    "blue": (0.10, 0.20, 0.85),
    "yellow": (0.95, 0.85, 0.10),
}
assert set(PAINT) == set(COLOURS)


def torus_mesh(major: float, minor: float, *, n_major: int = 48, n_minor: int = 16):
    """A torus around the local x axis (the ring lies in the y-z plane).

    Returns:
        (vertices, normals, indices): lists for pybullet's createVisualShape(GEOM_MESH).
    """
    verts, norms = [], []
    for i in range(n_major):
        u = 2 * math.pi * i / n_major
        cu, su = math.cos(u), math.sin(u)
        for j in range(n_minor):
            v = 2 * math.pi * j / n_minor
            cv, sv = math.cos(v), math.sin(v)
            # centre line in y-z; tube offset radial (in y-z) and along x
            r = major + minor * cv
            verts.append((minor * sv, r * cu, r * su))
            norms.append((sv, cv * cu, cv * su))
    idx = []
    for i in range(n_major):
        for j in range(n_minor):
            a = i * n_minor + j
            b = ((i + 1) % n_major) * n_minor + j
            c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
            d = i * n_minor + (j + 1) % n_minor
            idx += [a, b, c, a, c, d]
    return verts, norms, idx


def quad_mesh(width: float, height: float):
    """A picture quad in the local y-z plane facing +x; uv (0, 0) at the picture's top-left
    as seen from the front (checked by rendering: see tests/sim/test_scene.py). Returns (vertices, normals, uvs, indices)."""
    w, h = width / 2.0, height / 2.0
    # seen from +x looking at -x, the viewer's right is local -y
    verts = [(0.0, w, h), (0.0, -w, h), (0.0, -w, -h), (0.0, w, -h)]
    norms = [(1.0, 0.0, 0.0)] * 4
    uvs = [(1.0, 1.0), (0.0, 1.0), (0.0, 0.0), (1.0, 0.0)]  # measured: TinyRenderer flips both axes
    idx = [0, 1, 2, 0, 2, 3]  # counter-clockwise seen from +x (TinyRenderer culls back faces)
    return verts, norms, uvs, idx


def upscale_grey(img: np.ndarray, size: int = 200) -> np.ndarray:
    """Upscale a small grey image smoothly (bicubic) to size x size RGB uint8."""
    import cv2

    big = cv2.resize(img, (size, size), interpolation=cv2.INTER_CUBIC)
    return np.repeat(big[..., None], 3, axis=2)


def ring_picture(colour: str, size: int = 200) -> np.ndarray:
    """A flat picture of a ring: a coloured annulus on a white card (RGB uint8)."""
    import cv2

    img = np.full((size, size, 3), 240, dtype=np.uint8)
    rgb = tuple(int(round(255 * c)) for c in PAINT[colour])
    cv2.circle(img, (size // 2, size // 2), int(size * 0.35), rgb, thickness=int(size * 0.09), lineType=cv2.LINE_AA)
    return img


def ring_collision_boxes(major: float, minor: float, n: int = 16):
    """Boxes approximating a torus around the local x axis: (half_extents, positions, orientations)."""
    from sim._bullet import pb

    halves, pos, orn = [], [], []
    seg = 2 * math.pi * major / n * 0.55
    for i in range(n):
        u = 2 * math.pi * (i + 0.5) / n
        pos.append((0.0, major * math.cos(u), major * math.sin(u)))
        # box long axis along the tangent (-sin u, cos u) in y-z: rotate about x by u
        orn.append(pb.getQuaternionFromEuler((u, 0.0, 0.0)))
        halves.append((minor, minor, seg))
    return halves, pos, orn
