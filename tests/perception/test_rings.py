"""Rings: synthetic rings drawn into depth images (known centres), flat pictures, filters, the
histogram mask, pick poses on either side of thin walls, and rendered scenes against ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.grid import OccupancyGrid
from perception.rings import Rejection, RingDetector, RingParams, histogram_mask, pick_pose, right_side_heading
from perception.walls import FreeSpace
from robot_api.messages import CameraInfo
from simworlds import camera_frame, place_robot

INFO = CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.10, 0.0, 0.35))
R, TUBE = 0.07, 0.015


def room_grid(wall_x: float = 3.0, thick: int = 2, res: float = 0.05) -> OccupancyGrid:
    """Free space from x = -1 to wall_x (m), a wall `thick` cells thick beyond, y in [-2, 2]."""
    cols = int(round((wall_x + 1.0) / res)) + thick
    rows = int(round(4.0 / res))
    data = np.zeros((rows, cols), np.int8)
    data[:, -thick:] = 100
    return OccupancyGrid(data, res, (-1.0, -2.0, 0.0))


def draw_ring(wall_depth: float, centre_yz: tuple[float, float], *, standoff: float = 0.08, flat: bool = False,
              rng=None, sigma: float = 0.0):
    """Depth and RGB of a camera at the origin (base pose (0, 0, 0)) facing a wall at optical depth
    `wall_depth`, with a ring (torus, plane parallel to the wall) `standoff` in front of it whose
    centre is at map (y, z) = centre_yz. `flat`: the ring is only painted (a picture)."""
    h, w = INFO.height, INFO.width
    v, u = np.mgrid[0:h, 0:w].astype(float)
    zr = wall_depth - standoff
    # the ray through each pixel at the ring's plane: map y = -x_opt, z = 0.35 - y_opt
    yy = -(u - INFO.cx) * zr / INFO.fx
    zz = 0.35 - (v - INFO.cy) * zr / INFO.fy
    rho = np.hypot(yy - centre_yz[0], zz - centre_yz[1])
    on = np.abs(rho - R) < TUBE
    depth = np.full((h, w), wall_depth, np.float64)
    if not flat:
        depth[on] = zr - np.sqrt(TUBE ** 2 - (rho[on] - R) ** 2)
    if sigma and rng is not None:
        depth = depth + sigma * rng.standard_normal(depth.shape)
    rgb = np.full((h, w, 3), 170, np.uint8)
    rgb[on] = (30, 160, 40)
    centre_map = np.array([INFO.mount_xyz[0] + zr, centre_yz[0], centre_yz[1]])
    return rgb, depth.astype(np.float32), centre_map


def detector(grid=None, **kw):
    return RingDetector(INFO, grid, RingParams(**kw), classifier=None) if kw else RingDetector(INFO, grid)


@pytest.mark.parametrize("wall_depth,centre", [(0.8, (0.0, 0.4)), (1.5, (0.2, 0.45)), (2.3, (-0.3, 0.35))])
def test_drawn_ring_is_found_at_its_centre(wall_depth, centre):
    rng = np.random.default_rng(1)
    rgb, depth, want = draw_ring(wall_depth, centre, rng=rng, sigma=0.0012 + 0.0019 * (wall_depth - 0.4) ** 2)
    dets = detector().detect(rgb, depth, (0.0, 0.0, 0.0))
    assert len(dets) == 1
    d = dets[0]
    assert np.linalg.norm(np.array(d.position) - want) < 0.01
    assert d.colour_label == "green"
    assert d.colour_rgb == pytest.approx((30, 160, 40), abs=3)
    assert d.extra["hole_gap"] > 0.05


def test_flat_ring_picture_is_rejected():
    rgb, depth, _ = draw_ring(1.2, (0.0, 0.4), flat=True)
    assert detector().detect(rgb, depth, (0.0, 0.0, 0.0)) == []


def test_ring_below_the_height_limit_is_rejected():
    rgb, depth, _ = draw_ring(1.0, (0.0, 0.35), rng=np.random.default_rng(0), sigma=0.002)
    assert len(detector().detect(rgb, depth, (0.0, 0.0, 0.0))) == 1
    assert detector(min_height=0.5).detect(rgb, depth, (0.0, 0.0, 0.0)) == []


def test_far_ring_is_cut():
    rgb, depth, _ = draw_ring(2.9, (0.0, 0.4))
    assert detector().detect(rgb, depth, (0.0, 0.0, 0.0)) == []
    assert len(detector(max_depth=3.5).detect(rgb, depth, (0.0, 0.0, 0.0))) == 1


@pytest.mark.parametrize("seed", range(4))
def test_a_bare_wall_at_the_depth_cut_gives_no_ring(seed):
    # Kinect noise straddling max_depth leaves speckle 'holes' of cut pixels in the wall; what
    # lies beyond the cut in them is the same wall, no farther (found on a generated world)
    rng = np.random.default_rng(seed)
    depth = np.full((INFO.height, INFO.width), 2.505) + (0.0012 + 0.0019 * 2.1 ** 2) * rng.standard_normal(
        (INFO.height, INFO.width))
    rgb = np.full((INFO.height, INFO.width, 3), 150, np.uint8)
    assert detector().detect(rgb, depth.astype(np.float32), (0.0, 0.0, 0.0)) == []


@pytest.mark.parametrize("seed", range(4))
def test_a_bare_wall_at_the_depth_cut_under_heavy_depth_noise_gives_no_ring(seed):
    # four times the Kinect model's noise (the depth_noise fault): the speckle holes show the
    # same wall a sigma or two beyond the cut, more than min_gap (a false white ring on fresh
    # seed 3001 under --faults moderate, its height 0.46, then 0.23 m)
    rng = np.random.default_rng(seed)
    depth = np.full((INFO.height, INFO.width), 2.49) + 4 * (0.0012 + 0.0019 * 2.1 ** 2) * rng.standard_normal(
        (INFO.height, INFO.width))
    rgb = np.full((INFO.height, INFO.width, 3), 150, np.uint8)
    assert detector().detect(rgb, depth.astype(np.float32), (0.0, 0.0, 0.0)) == []


def test_a_ring_just_inside_the_depth_cut_with_its_wall_beyond_is_found():
    rng = np.random.default_rng(5)
    rgb, depth, want = draw_ring(2.55, (0.0, 0.4), rng=rng, sigma=0.0012 + 0.0019 * 2.15 ** 2)
    dets = detector().detect(rgb, depth, (0.0, 0.0, 0.0))
    assert len(dets) == 1 and np.linalg.norm(np.array(dets[0].position) - want) < 0.02
    assert dets[0].extra["hole_gap"] == math.inf  # the wall behind it is cut


def test_wrong_sized_hole_is_rejected():
    # a torus twice the size: its hole is far too big for a ring at that depth
    global R
    r0 = R
    try:
        R = 0.14
        rgb, depth, _ = draw_ring(1.2, (0.0, 0.4))
    finally:
        R = r0
    assert detector().detect(rgb, depth, (0.0, 0.0, 0.0)) == []


def test_a_hole_between_a_nearer_corner_and_a_ring_behind_it_is_no_ring():
    # a ring 1.8 m off, its right part hidden by the end of a nearer wall (1.1 m; fresh seed 609:
    # a "white ring" of the occluding wall's colour, 9 picks that found nothing): the gap between
    # the corner and the tube shows the far wall like a hole, but its edge lies at two depths
    rgb, depth, want = draw_ring(1.8, (0.0, 0.4), rng=np.random.default_rng(2), sigma=0.006)
    cols = np.arange(INFO.width)
    cu = INFO.cx - want[1] * INFO.fx / (1.8 - 0.08)  # the ring centre's column
    # the corner at, or a little right of, the ring's centre (m); without the edge's depth spread
    # both give a white "ring" at the corner's depth (a ring hidden less, its corner 3.5 cm right
    # of the centre, is found where it is without the check and now waits for a clearer view)
    for cut in (0.0, 0.02):
        d = depth.copy()
        hidden = cols >= cu + cut * INFO.fx / 1.72
        d[:, hidden] = 1.1
        im = rgb.copy()
        im[:, hidden] = (200, 200, 195)
        det = detector()
        assert det.detect(im, d, (0.0, 0.0, 0.0)) == [], cut
        assert det.rejected[Rejection.EDGE_SPREAD] >= 1, (cut, det.stats())
    # and the same ring in full view, seen 50 degrees off its axis (a foreshortened hole whose
    # edge really spans depth) is still a ring: tests/perception/test_rings.py's rendered test


def test_rejections_are_counted_by_reason():
    rgb, depth, _ = draw_ring(1.0, (0.0, 0.35), rng=np.random.default_rng(0), sigma=0.002)
    det = detector(min_height=0.5)
    assert det.detect(rgb, depth, (0.0, 0.0, 0.0)) == []
    assert det.rejected[Rejection.HEIGHT] == 1 and det.stats()["detected"] == 0
    global R
    r0 = R
    try:
        R = 0.14
        rgb, depth, _ = draw_ring(1.2, (0.0, 0.4))
    finally:
        R = r0
    det = detector()
    assert det.detect(rgb, depth, (0.0, 0.0, 0.0)) == []
    assert det.stats()["rejected"].get("hole_size") == 1


def test_histogram_mask_keeps_the_fullest_bin_and_its_full_neighbours():
    rng = np.random.default_rng(0)
    ring = rng.uniform(1.00, 1.03, 300)
    wall = rng.uniform(1.08, 1.10, 120)
    vals = np.concatenate([ring, wall, [np.nan] * 5])
    m = histogram_mask(vals, bins=20, keep=0.2, below=np.inf)
    assert m[:300].mean() > 0.95 and not m[300:].any()
    m2 = histogram_mask(vals, bins=20, keep=0.2, below=1.02)
    assert not m2[:300][ring >= 1.02].any() and m2[:300][ring < 1.015].mean() > 0.9
    with pytest.raises(ValueError):
        RingParams(bins=8)


def test_right_side_heading_puts_the_arm_toward_the_wall():
    for ang in np.linspace(-math.pi, math.pi, 13):
        n = (math.cos(ang), math.sin(ang))
        yaw = right_side_heading(n)
        right = (math.sin(yaw), -math.cos(yaw))
        assert right[0] * n[0] + right[1] * n[1] == pytest.approx(-1.0, abs=1e-9)
    assert right_side_heading((0.0, 1.0)) == pytest.approx(0.0)


def thin_wall_grid(res=0.05):
    """A 6 m x 4 m free area with a one-cell wall along x = 0 (cells 60), y from -2 to 2."""
    data = np.zeros((80, 120), np.int8)
    data[:, 60] = 100
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    return OccupancyGrid(data, res, (-3.0, -2.0, 0.0))


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_pick_pose_on_a_thin_wall_is_on_the_side_the_ring_was_seen_from(side):
    g = thin_wall_grid()
    free = FreeSpace(g)
    wall_face = 0.05 if side > 0 else 0.0  # the one-cell wall spans x in [0, 0.05]
    ring = (wall_face + side * 0.08, 0.3)
    cam = (ring[0] + side * 1.2, -0.2)
    pose, info = pick_pose(ring, cam, (cam[0] - side * 0.1, cam[1]), g, free)
    assert pose is not None, info
    assert np.sign(pose[0] - wall_face) == side
    assert abs(pose[0] - wall_face) == pytest.approx(0.42, abs=0.02)  # base centre to the wall surface
    assert pose[1] == pytest.approx(ring[1], abs=1e-9)  # level with the ring along the wall
    assert free.clearance(pose[0], pose[1]) >= 0.23
    right = (math.sin(pose[2]), -math.cos(pose[2]))
    assert right[0] * side == pytest.approx(-1.0, abs=1e-6)  # the right side faces the wall
    # the ring centre is within the tine's reach (0.14 to 0.39 m right of the base centre)
    to_ring = np.array(ring) - np.array(pose[:2])
    assert 0.14 <= to_ring @ np.array(right) <= 0.39


def test_pick_pose_lacking_clearance_moves_within_reach_or_gives_none():
    # a corridor 0.6 m wide: 0.42 m from one wall leaves 0.18 m to the other
    data = np.zeros((40, 80), np.int8)
    data[:, :2] = 100
    data[:, 14:] = 100  # free x from 0.1 to 0.7
    g = OccupancyGrid(data, 0.05, (0.0, 0.0, 0.0))
    free = FreeSpace(g)
    pose, info = pick_pose((0.18, 1.0), (0.6, 0.9), (0.4, 0.9), g, free)
    if pose is not None:
        assert free.clearance(pose[0], pose[1]) >= 0.23
        assert 0.22 <= pose[0] - 0.1 <= 0.47
    else:
        assert "clearance" in info["reason"]
    # 0.45 m wide: no pose at all
    data2 = data.copy()
    data2[:, 11:] = 100
    g2 = OccupancyGrid(data2, 0.05, (0.0, 0.0, 0.0))
    pose2, info2 = pick_pose((0.18, 1.0), (0.45, 0.9), (0.4, 0.9), g2, FreeSpace(g2))
    assert pose2 is None and info2["reason"]


def test_detections_get_pick_poses_from_the_map():
    grid = room_grid(wall_x=0.1 + 1.5)  # the wall surface at optical depth 1.5
    rgb, depth, want = draw_ring(1.5, (0.1, 0.4), rng=np.random.default_rng(3), sigma=0.004)
    (d,) = RingDetector(INFO, grid).detect(rgb, depth, (0.0, 0.0, 0.0))
    ax, ay, ayaw = d.approach
    assert ax == pytest.approx(1.6 - 0.42, abs=0.02)
    assert ay == pytest.approx(want[1], abs=0.01)
    assert ayaw == pytest.approx(math.pi / 2, abs=0.05)  # facing +y: the right side toward +x


# ----------------------------------------------------------------------------- rendered scenes


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    from simworlds import box_world

    return box_world(tmp_path_factory.mktemp("rings"))


def test_rendered_ring_is_localized_within_3cm_and_poster_rejected(box):
    from sim.simulator import Simulation

    with Simulation(box, seed=0, noise="default") as sim:
        det = RingDetector(sim.robot.camera_info(), box.grid)
        free = FreeSpace(box.grid)
        ring = sim.truth.rings()[0]
        truth = np.array(ring["position"])
        normal = np.array(ring["normal"])
        errs = []
        # distance (m) and viewing angle off the ring's axis (rad)
        for dist, ang in [(0.6, 0.0), (1.0, 0.5), (1.5, -0.5), (2.0, 0.3), (2.4, 0.0), (1.2, 0.9), (1.7, 0.8)]:
            x, y = truth[0] + dist * math.sin(ang), truth[1] + dist * math.cos(ang)
            place_robot(sim, x, y, math.atan2(truth[1] - y, truth[0] - x))
            rgb, depth = camera_frame(sim)
            pose = sim.truth.robot_pose()
            dets = det.detect(rgb.data, depth.data, pose)
            assert len(dets) == 1, (dist, ang)
            d = dets[0]
            errs.append(np.linalg.norm(np.array(d.position) - truth))
            assert d.colour_label == "green", (dist, ang, d.colour_rgb, d.extra)
            ax, ay, ayaw = d.approach
            assert (np.array([ax, ay]) - truth[:2]) @ normal > 0.3  # on the free side
            assert free.clearance(ax, ay) >= 0.18 + 0.05
            assert (math.sin(ayaw) * normal[0] - math.cos(ayaw) * normal[1]) == pytest.approx(-1.0, abs=0.02)
        assert max(errs) <= 0.03
        assert np.median(errs) <= 0.01

        poster = np.array(sim.truth.posters()[0]["position"])  # ring:red on the north wall
        for dist, dx in [(0.8, 0.0), (1.5, 0.3), (2.2, -0.4)]:
            place_robot(sim, poster[0] + dx, poster[1] - dist, math.atan2(dist, -dx))
            rgb, depth = camera_frame(sim)
            assert det.detect(rgb.data, depth.data, sim.truth.robot_pose()) == []


def test_a_ring_half_hidden_by_a_wall_end_is_not_taken_for_a_ring_at_the_corner(tmp_path):
    # fresh seed 609, as the mission saw it at 366 s: the blue ring at (1.15, 0.81), its right part
    # behind the end of a wall 1.3 m off; the gap gave a white "ring" at (1.49, 0.08, 0.39), which
    # the robot then tried to pick 9 times. The other rings from in front are still found.
    from sim.generator import generate_world
    from sim.simulator import Simulation
    from sim.world_file import load_world

    world = load_world(generate_world(609, tmp_path / "w"))
    with Simulation(world, seed=609, noise="default") as sim:
        det = RingDetector(sim.robot.camera_info(), world.grid)
        place_robot(sim, 2.1205, -1.3652, 2.5356)
        rgb, depth = camera_frame(sim)
        dets = det.detect(rgb.data, depth.data, sim.truth.robot_pose())
        truth = [np.array(r["position"]) for r in sim.truth.rings()]
        assert all(min(np.linalg.norm(np.array(d.position) - t) for t in truth) < 0.05 for d in dets)
        assert det.rejected[Rejection.EDGE_SPREAD] >= 1
        # (its green ring, in the corner by that wall's end, is not found from in front with or
        # without the check: left out)
        for r in (r for r in sim.truth.rings() if r["colour"] != "green"):
            t, n = np.array(r["position"]), np.array(r["normal"])
            x, y = t[0] + 0.9 * n[0], t[1] + 0.9 * n[1]
            place_robot(sim, x, y, math.atan2(t[1] - y, t[0] - x))
            rgb, depth = camera_frame(sim)
            found = det.detect(rgb.data, depth.data, sim.truth.robot_pose())
            assert any(np.linalg.norm(np.array(d.position) - t) < 0.03 for d in found), r["colour"]


def test_slits_in_a_ragged_slam_wall_are_no_rings():
    """Two depth frames rendered on willow_garage (a real SLAM map; default noise, the true pose)
    where the detector used to confirm a 'white ring': a slit between wall columns, one to four
    pixels wide, cut into enclosed fragments by noise (tests/perception/data/slam_wall_slits.npz).
    A ring's tube goes round its hole; a slit's near surface is on two sides only."""
    from pathlib import Path

    data = np.load(Path(__file__).parent / "data" / "slam_wall_slits.npz")
    for depth, pose in zip(data["depth"], data["pose"]):
        without = detector(annulus_missing=12, beyond_cut_sigmas=0.0)  # the checks off: the old detector's answer
        assert len(without.detect(None, depth, tuple(pose))) >= 1
        det = detector(beyond_cut_sigmas=0.0)  # the annulus check alone rejects it
        assert det.detect(None, depth, tuple(pose)) == []
        assert det.rejected[Rejection.NO_ANNULUS] >= 1
        assert detector().detect(None, depth, tuple(pose)) == []


def test_a_drawn_ring_goes_all_round_its_hole():
    rng = np.random.default_rng(4)
    for wall_depth, centre in ((0.8, (0.0, 0.4)), (1.6, (0.25, 0.45)), (2.3, (-0.3, 0.35))):
        rgb, depth, _ = draw_ring(wall_depth, centre, rng=rng, sigma=0.0012 + 0.0019 * (wall_depth - 0.4) ** 2)
        dets = detector().detect(rgb, depth, (0.0, 0.0, 0.0))
        assert len(dets) == 1 and dets[0].extra["annulus_sectors"] == 12


#: Shelving on the depot map (navigation2's depot.pgm near (7.3, 11.4), 5 cm cells, as generated
#: there): a ragged frame whose best Hough line runs 58 degrees off the side a ring
#: hangs on (x: the ring's centre, 9 cm from the post).
DEPOT_POST = """\
..........###.....###...
..........###.....###...
..........###.....###...
..........###########...
..........##.......##...
...........#.......##...
..........###.###.###...
..........###########...
........x..###....###...
..........###.....###...
...........##......#....
........................
........................
"""

def test_a_ring_on_clutter_whose_line_points_past_it_still_has_a_wall_behind_and_a_pick_pose():
    """The ring detector drops a 'ring' with no wall behind it (OFF_WALL). On the depot's posts the
    wall line pointed past the post, so a white ring hung there was never detected from anywhere
    (depot seed 123 failed: "no white ring after two tours"); the nearest obstacle's direction
    is taken when the line's finds no wall."""
    from navigation.grid import OccupancyGrid
    from perception.rings import RingParams, pick_pose
    from perception.walls import FreeSpace

    rows = DEPOT_POST.splitlines()
    pad = 12  # free floor around it: the robot must fit in front
    h, w = len(rows) + 2 * pad, len(rows[0]) + 2 * pad
    data = np.zeros((h, w), dtype=np.int8)
    ring = None
    for r, line in enumerate(rows):
        for c, ch in enumerate(line):
            if ch == "#":
                data[r + pad, c + pad] = 100
            if ch == "x":
                ring = (r + pad, c + pad)
    g = OccupancyGrid(data, 0.05, (0.0, 0.0, 0.0))
    x, y = g.cell_to_world(*ring)
    x, y = float(x) + 0.005, float(y)
    cam = (x - 0.8, y)
    pose, info = pick_pose((x, y), cam, cam, g, FreeSpace(g), params=RingParams())
    assert pose is not None, info
    assert info["wall_distance"] <= RingParams().max_wall_gap
    assert info["normal"][0] < -math.cos(math.radians(30))  # facing the camera's side, west


def test_a_ring_at_a_posts_edge_is_found_its_hole_split_by_the_post():
    """Two frames rendered on turtlebot3_world (a generated world, seed 3, --map): the yellow ring
    hangs at the edge of a post and half its hole shows the post, half the room. The post's edge,
    a depth jump inside the hole, cut it into pieces, each no hole's shape: the ring was found
    from 60 degrees off its axis only, and the mission gave its woman up
    (tests/perception/data/ring_at_post_edge.npz; the camera's intrinsics are the simulator's)."""
    from pathlib import Path

    data = np.load(Path(__file__).parent / "data" / "ring_at_post_edge.npz")
    info = CameraInfo(320, 240, math.radians(60), 0.05, 12.0, 5.0, (0.10, 0.0, 0.35))
    for rgb, depth, pose in zip(data["rgb"], data["depth"], data["pose"]):
        split = RingDetector(info, None, RingParams(join_split_holes=False))
        assert [d for d in split.detect(rgb, depth, tuple(pose))
                if np.linalg.norm(np.subtract(d.position, data["ring"])) < 0.1] == []
        dets = RingDetector(info, None).detect(rgb, depth, tuple(pose))
        assert len(dets) == 1
        assert np.linalg.norm(np.subtract(dets[0].position, data["ring"])) < 0.03
        assert dets[0].colour_label == "yellow"
