"""The world in pybullet: faces render as their gallery picture (not mirrored), walls are merged,
driving into a wall stops at it, the bundled and real maps build."""

from __future__ import annotations

import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from navigation.grid import OccupancyGrid
from sim._bullet import connect, pb
from sim.simulator import Simulation
from sim.walls import build_walls, merge_rectangles
from sim.world import gallery_faces
from simworlds import box_rows, box_world

MAPS = Path(__file__).resolve().parents[2].parent / "shared" / "maps"


def place(sim, x, y, yaw):
    r = sim.robot
    pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                       physicsClientId=sim.client)


def best_ncc(grey, ref):
    best = -1.0
    for s in range(40, min(grey.shape) - 1, 2):
        t = cv2.resize(ref, (s, s), interpolation=cv2.INTER_CUBIC)
        best = max(best, float(cv2.matchTemplate(grey, t, cv2.TM_CCOEFF_NORMED).max()))
    return best


def test_rendered_face_matches_its_gallery_picture_not_the_mirror(tmp_path):
    world = box_world(tmp_path)
    faces = gallery_faces()
    with Simulation(world, seed=0, noise="none") as sim:
        place(sim, 3.2, 1.5, 0.0)  # gargamel (face 3) on the east wall, 0.7 m ahead
        sim.robot.set_camera_rate(5)
        sim.step(0.1)
        rgb = next(i for i in sim.robot.read_images() if i.data.ndim == 3)
    grey = cv2.cvtColor(rgb.data, cv2.COLOR_RGB2GRAY)
    ref = faces[3]
    direct, mirror, flipped = best_ncc(grey, ref), best_ncc(grey, ref[:, ::-1]), best_ncc(grey, ref[::-1])
    assert direct > 0.95
    assert direct > mirror + 0.2 and direct > flipped + 0.2
    det = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_alt.xml").detectMultiScale(grey, 1.2, 3)
    assert len(det) == 1  # and the Haar cascade finds it


def test_merge_rectangles_covers_exactly_the_mask():
    rng = np.random.default_rng(0)
    mask = rng.random((40, 50)) < 0.3
    mask[5:20, 10:30] = True
    rects = merge_rectangles(mask)
    cover = np.zeros(mask.shape, dtype=int)
    for r0, c0, r1, c1 in rects:
        cover[r0:r1, c0:c1] += 1
    assert np.array_equal(cover, mask.astype(int))  # disjoint and complete
    assert len(rects) < mask.sum()


def test_walls_stop_the_robot_without_tunnelling(tmp_path):
    world = box_world(tmp_path)
    with Simulation(world, seed=0, noise="none") as sim:
        place(sim, 3.0, 1.5, 0.0)
        sim.robot.cmd_vel(0.5, 0.0)  # into the east wall (surface x = 3.9)
        xs = []
        for _ in range(40):
            sim.step(0.1)
            xs.append(sim.truth.robot_pose()[0])
        assert sim.truth.contacts >= 1
        events = sim.truth.contact_events  # each onset named: the wall, where it touched, where the base was
        assert len(events) == sim.truth.contacts and "contact with a wall at (3.9" in events[0][1]
    radius = sim.config.robot.radius
    assert max(xs) < 3.9 - radius + 0.005  # never through the wall's surface
    assert xs[-1] > 3.9 - radius - 0.01  # pressed against it
    assert abs(xs[-1] - xs[-10]) < 0.002  # and stopped there


def test_willow_garage_walls_build_fast_with_few_bodies():
    if not (MAPS / "willow_garage.yaml").exists():
        pytest.skip("../shared/maps is not present")
    grid = OccupancyGrid.from_map_server(MAPS / "willow_garage.yaml")
    client = connect(pb.DIRECT)
    try:
        t0 = time.perf_counter()
        bodies = build_walls(client, grid, height=0.5)
        elapsed = time.perf_counter() - t0  # printed, not asserted (benchmarks measure speed)
        assert len(bodies) < 5000
        assert pb.getNumBodies(physicsClientId=client) == len(bodies)
        # every occupied cell is solid: ray casts down onto a sample of occupied cells hit a wall
        rr, cc = np.nonzero(grid.occupied)
        idx = np.random.default_rng(0).choice(len(rr), 500, replace=False)
        xs, ys = grid.cell_to_world(rr[idx], cc[idx])
        hits = pb.rayTestBatch([(x, y, 1.0) for x, y in zip(xs, ys)], [(x, y, 0.1) for x, y in zip(xs, ys)],
                               physicsClientId=client)
        assert all(h[0] in set(bodies) for h in hits)
        print(f"willow_garage: {len(bodies)} wall bodies in {elapsed:.2f} s")
    finally:
        pb.disconnect(physicsClientId=client)


@pytest.mark.parametrize("height", [0.3, 0.5])
@pytest.mark.parametrize("dist", [0.5, 2.5])
def test_camera_sees_whole_rings_and_faces_from_half_a_metre_to_two_and_a_half(tmp_path, height, dist):
    """Rings hang at 0.3-0.5 m and faces at 0.35 m; both must be wholly in view 0.5-2.5 m away.
    The object's pixels are where a render with it differs from a render of the same view without it."""
    grid = {"resolution": 0.05, "origin": [0.0, 0.0, 0.0], "rows": box_rows(4.0, 4.0)}
    garg = {"name": "gargamel", "face": 3, "at": {"x": 2.8, "y": 0.3}, "role": "gargamel",
            "prefers": {"hair_length": "long", "hair_colour": "dark"}}
    garg_away = dict(garg, at={"x": 2.0, "y": 3.7})  # on the north wall, behind the camera
    ring = {"colour": "red", "at": {"x": 2.0, "y": 0.3}, "height": height}
    full = box_world(tmp_path / "a", grid=grid, rings=[ring], people=[garg], cylinders=[], posters=[])
    empty = box_world(tmp_path / "b", grid=grid, rings=[], people=[garg_away], cylinders=[], posters=[])

    def view(world, x, y):
        with Simulation(world, seed=0, noise="none") as sim:
            place(sim, x, y, -math.pi / 2)  # facing the south wall
            sim.robot.set_camera_rate(5)
            sim.step(0.1)
            return next(i for i in sim.robot.read_images() if i.data.ndim == 3).data.astype(int), sim

    with Simulation(full, seed=0, noise="none") as sim:
        targets = [(sim.truth.rings()[0]["position"], 2 * (0.07 + 0.015)), (sim.truth.faces()[0]["position"], 0.30)]
        cam_x, fy = sim.config.robot.camera.mount_xyz[0], sim.robot.camera_info().fy
    for (tx, ty, _), size in targets:
        a, _ = view(full, tx, ty + dist + cam_x)
        b, _ = view(empty, tx, ty + dist + cam_x)
        mask = np.abs(a - b).max(axis=2) > 10
        half = int(size * fy / dist)  # only the columns around the target, straight ahead
        cx = a.shape[1] // 2
        mask[:, : cx - half] = False
        mask[:, cx + half:] = False
        rows = np.flatnonzero(mask.any(axis=1))
        assert len(rows) > 0
        assert rows.min() > 0 and rows.max() < a.shape[0] - 1  # not cut by the image border
        assert rows.max() - rows.min() + 1 == pytest.approx(size * fy / dist, rel=0.2)
