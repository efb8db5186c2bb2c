"""Cylinders: voxels, plane removal and circle fits on synthetic point clouds with noise, approach
poses pushed off walls, and a rendered well against ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.grid import OccupancyGrid
from perception.cylinders import (CylinderDetector, CylinderParams, approach_pose, ransac_circle,
                                  refine_circle, remove_planes, voxel_downsample)
from perception.walls import FreeSpace
from robot_api.messages import CameraInfo

INFO = CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.10, 0.0, 0.35))


def scene_cloud(rng, *, centre=(1.2, 0.1), radius=0.12, height=0.4, noise=0.004, wall_x=2.5):
    """A base-frame cloud as the camera at (0.1, 0, 0.35) would see it: floor, a wall at x = wall_x
    and the camera-facing half of an upright cylinder."""
    floor = np.column_stack([rng.uniform(0.4, wall_x, 6000), rng.uniform(-1.2, 1.2, 6000), np.zeros(6000)])
    wall = np.column_stack([np.full(3000, wall_x), rng.uniform(-1.2, 1.2, 3000), rng.uniform(0.0, 0.5, 3000)])
    cx, cy = centre
    base = math.atan2(-cy, 0.1 - cx)  # toward the camera
    a = base + rng.uniform(-1.3, 1.3, 1500)
    cyl = np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a), rng.uniform(0.0, height, 1500)])
    pts = np.vstack([floor, wall, cyl])
    pts += noise * rng.standard_normal(pts.shape)
    return pts, len(floor) + len(wall)


def test_voxel_downsample_means_one_point_per_cube():
    pts = np.array([[0.001, 0.001, 0.001], [0.009, 0.009, 0.009], [0.015, 0.0, 0.0], [0.5, 0.5, 0.5]])
    means, first = voxel_downsample(pts, 0.01)
    assert len(means) == 3
    assert any(np.allclose(m, [0.005, 0.005, 0.005]) for m in means)
    assert sorted(first.tolist()) in ([0, 2, 3], [1, 2, 3])


def test_refine_circle_recovers_centre_and_radius_from_a_noisy_arc():
    rng = np.random.default_rng(0)
    a = rng.uniform(0.3, 2.2, 400)
    xy = np.column_stack([1.0 + 0.12 * np.cos(a), -0.5 + 0.12 * np.sin(a)]) + 0.003 * rng.standard_normal((400, 2))
    c, r, rms = refine_circle(xy, np.array([1.05, -0.45]), 0.1)
    assert np.hypot(*(c - [1.0, -0.5])) < 0.005
    assert r == pytest.approx(0.12, abs=0.004)
    assert rms < 0.005


def test_planes_are_removed_and_the_cylinder_kept():
    rng = np.random.default_rng(1)
    pts, n_planes = scene_cloud(rng)
    keep, planes = remove_planes(pts, np.random.default_rng(2))
    assert len(planes) == 2
    assert keep[:n_planes].mean() < 0.05  # floor and wall gone
    assert keep[n_planes:][pts[n_planes:, 2] > 0.04].mean() > 0.95  # the cylinder stays


def test_a_cylinder_seen_up_close_is_not_removed_as_a_plane():
    rng = np.random.default_rng(3)
    a = rng.uniform(math.pi - 1.2, math.pi + 1.2, 4000)  # many points: more than min_plane_inliers
    pts = np.column_stack([0.6 + 0.12 * np.cos(a), 0.12 * np.sin(a), rng.uniform(0, 0.4, 4000)])
    keep, planes = remove_planes(pts, np.random.default_rng(0))
    assert planes == [] and keep.all()


def test_circle_ransac_with_outliers_and_radius_limits():
    rng = np.random.default_rng(4)
    a = rng.uniform(-1.3, 1.3, 300) + math.pi
    arc = np.column_stack([2.0 + 0.12 * np.cos(a), 0.3 + 0.12 * np.sin(a)]) + 0.004 * rng.standard_normal((300, 2))
    clutter = rng.uniform([1.0, -0.7], [3.0, 1.3], (300, 2))
    xy = np.vstack([arc, clutter])
    res = ransac_circle(xy, np.random.default_rng(0), radius_range=(0.10, 0.14), threshold=0.012,
                        hypotheses=64, score_points=400)
    assert res is not None
    c, r, inl = res
    assert np.hypot(*(c - [2.0, 0.3])) < 0.01 and r == pytest.approx(0.12, abs=0.005)
    assert inl[:300].mean() > 0.95
    big = np.column_stack([2.0 + 0.25 * np.cos(a), 0.3 + 0.25 * np.sin(a)])
    res = ransac_circle(big, np.random.default_rng(0), radius_range=(0.10, 0.14), threshold=0.012,
                        hypotheses=64, score_points=400, min_inliers=40)
    assert res is None


@pytest.mark.parametrize("centre", [(1.2, 0.1), (2.0, -0.4), (0.7, 0.3)])
def test_fit_finds_the_well_in_a_noisy_scene(centre):
    rng = np.random.default_rng(5)
    pts, _ = scene_cloud(rng, centre=centre, noise=0.0012 + 0.0019 * (centre[0] - 0.4) ** 2)
    vox, _ = voxel_downsample(pts, 0.01)
    det = CylinderDetector(INFO, None, rng=np.random.default_rng(0), classifier=None,
                           params=CylinderParams(classify=False))
    wells = det.fit(vox)
    assert len(wells) == 1
    assert np.hypot(*(wells[0]["centre"] - np.array(centre))) < 0.01
    assert wells[0]["radius"] == pytest.approx(0.12, abs=0.01)


def test_wall_alone_gives_no_well():
    rng = np.random.default_rng(6)
    wall = np.column_stack([np.full(800, 1.5), rng.uniform(-0.2, 0.0, 800), rng.uniform(0, 0.5, 800)])
    det = CylinderDetector(INFO, None, rng=np.random.default_rng(0), params=CylinderParams(classify=False))
    assert det.fit(wall + 0.003 * rng.standard_normal(wall.shape)) == []


def _room(res=0.05):
    data = np.zeros((60, 80), np.int8)  # 4 m x 3 m
    data[:2, :] = data[-2:, :] = 100
    data[:, :2] = data[:, -2:] = 100
    return OccupancyGrid(data, res, (0.0, 0.0, 0.0))


def test_approach_pose_toward_the_robot_and_pushed_off_walls():
    g = _room()
    free = FreeSpace(g)
    # open floor: 0.5 m toward the robot, facing the well
    pose, info = approach_pose((2.0, 1.5), (3.0, 1.5), free)
    assert pose == pytest.approx((2.5, 1.5, math.pi), abs=1e-9) and info["pushed"] == 0
    # a well 0.6 m from the south wall (y = 0.1), robot seen from the wall side: the point
    # toward the robot (0.2 m from the wall) is pushed round the well until clear
    pose, info = approach_pose((2.0, 0.7), (2.05, 0.3), free)
    assert pose is not None
    assert math.hypot(pose[0] - 2.0, pose[1] - 0.7) == pytest.approx(0.5, abs=1e-6)
    assert free.clearance(pose[0], pose[1]) >= 0.23
    assert math.cos(pose[2] - math.atan2(0.7 - pose[1], 2.0 - pose[0])) == pytest.approx(1.0)


# ----------------------------------------------------------------------------- rendered scene
def test_rendered_well_within_3cm_with_colour_and_clear_approach(tmp_path):
    from sim.simulator import Simulation
    from simworlds import box_world, camera_frame, place_robot

    world = box_world(tmp_path)
    with Simulation(world, seed=0, noise="default") as sim:
        det = CylinderDetector(sim.robot.camera_info(), world.grid)
        free = FreeSpace(world.grid)
        well = sim.truth.wells()[0]
        c = np.array(well["position"][:2])
        errs = []
        for dist, ang in [(0.6, 0.0), (0.9, 1.0), (1.2, 2.0), (1.5, 3.0), (2.0, -2.8), (2.2, 2.6)]:
            x, y = c + dist * np.array([math.cos(ang), math.sin(ang)])
            place_robot(sim, x, y, ang + math.pi)
            rgb, depth = camera_frame(sim)
            dets = det.detect(rgb.data, depth.data, sim.truth.robot_pose())
            assert len(dets) == 1, (dist, ang)
            d = dets[0]
            errs.append(math.hypot(d.position[0] - c[0], d.position[1] - c[1]))
            assert d.colour_label == well["colour"]
            assert d.extra["radius"] == pytest.approx(0.12, abs=0.01)
            ax, ay, _ = d.approach
            assert free.clearance(ax, ay) >= 0.23
        assert max(errs) <= 0.03


def test_rendered_cardboard_boxes_are_not_wells(tmp_path):
    """The blocked_path fault's boxes (0.3 to 0.46 m) matched a well's circle over the middle of
    a face or around a corner: a false well on open floor (fresh seed 3004 under --faults
    moderate put the coin into one). Around a round well the points lie on its circle; around a
    box they go on straight."""
    from sim._bullet import pb
    from sim.simulator import Simulation
    from simworlds import box_world, camera_frame, place_robot

    world = box_world(tmp_path)
    with Simulation(world, seed=0, noise="default") as sim:
        det = CylinderDetector(sim.robot.camera_info(), world.grid)
        well = np.array(sim.truth.wells()[0]["position"][:2])

        def look_at(target, dist, ang):
            x, y = target + dist * np.array([math.cos(ang), math.sin(ang)])
            place_robot(sim, x, y, ang + math.pi)
            rgb, depth = camera_frame(sim)
            return det.detect(rgb.data, depth.data, sim.truth.robot_pose())

        centre = np.array([1.6, 1.9])
        views = [(d, a) for d in (0.7, 1.0, 1.4, 1.8) for a in np.linspace(-math.pi, math.pi, 6, endpoint=False)]
        for half, yaw in ((0.15, 0.4), (0.19, 0.785), (0.23, 0.0)):
            body = sim.add_box(centre, half, yaw)
            false = [(d, round(a, 2), round(w.extra["support"], 2)) for d, a in views for w in look_at(centre, d, a)
                     if math.hypot(w.position[0] - centre[0], w.position[1] - centre[1]) < 0.4]
            pb.removeBody(body, physicsClientId=sim.client)
            sim.scene.boxes.remove(body)
            assert false == [], (2 * half, yaw)
        # the well itself is still found, from the views the first rendered test uses
        found = [look_at(well, d, a) for d, a in ((0.6, 0.0), (1.2, 2.0), (2.0, -2.8))]
        assert all(len(f) == 1 and f[0].extra["support"] >= 0.8 for f in found)
