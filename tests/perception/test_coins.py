"""Coins on the floor: the detector against simulator ground truth (coins dropped in view)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.coins import FloorCoinDetector, golden_mask


def test_golden_mask_takes_gold_and_not_grey_red_or_blue():
    img = np.zeros((2, 4, 3), dtype=np.uint8)
    img[0] = [(155, 128, 34), (140, 140, 148), (200, 20, 20), (25, 50, 200)]  # gold, floor grey, red, blue
    img[1] = [(60, 50, 14), (255, 255, 255), (30, 30, 30), (150, 125, 30)]  # dark gold (too dark), white, black, gold
    assert golden_mask(img).tolist() == [[True, False, False, False], [False, False, False, True]]


@pytest.fixture(scope="module")
def sim_with_coins():
    from mission.commands.common import resolve_world_path
    from sim.simulator import Simulation
    from sim.world_file import load_world

    world = load_world(resolve_world_path("default"))
    with Simulation(world, seed=3, noise="default") as sim:
        x, y, yaw = sim.truth.robot_pose()
        c, s = math.cos(yaw), math.sin(yaw)
        for d, off in ((0.75, 0.0), (0.85, 0.15), (0.95, -0.2), (1.1, 0.1)):  # ahead, on the floor
            sim.spawn_coin((x + d * c - off * s, y + d * s + off * c, 0.01), (0, 0, 0))
        sim.step(1.0)
        r = sim.robot
        r.set_camera_rate(5.0)
        sim.step(0.45)
        ims = r.read_images()
        rgb = [i for i in ims if i.data.ndim == 3][-1].data
        depth = [i for i in ims if i.data.ndim == 2][-1].data
        yield sim, rgb, depth, (x, y, yaw), r.camera_info(), sim.truth.coins()


def test_coins_on_the_floor_are_found_within_two_centimetres(sim_with_coins):
    sim, rgb, depth, pose, info, truth = sim_with_coins
    dets = FloorCoinDetector(info).detect(rgb, depth, pose, stamp=1.0, seq=1)
    assert len(dets) == len(truth) == 4
    for t in truth:
        err = min(math.hypot(d.position[0] - t[0], d.position[1] - t[1]) for d in dets)
        assert err <= 0.02
    assert all(d.type == "coin" and d.position[2] == 0.0 for d in dets)


def test_degenerate_frames_give_nothing(sim_with_coins):
    sim, rgb, depth, pose, info, truth = sim_with_coins
    assert FloorCoinDetector(info).detect(rgb, depth * np.nan, pose) == []
    assert FloorCoinDetector(info).detect(rgb[:0], depth[:0], pose) == []
    assert FloorCoinDetector(info).detect(None, depth, pose) == []


def test_no_false_coins_all_around_the_default_world():
    # walls, faces, posters, yellow and other rings and wells: nothing golden lies on the floor
    from mission.commands.common import resolve_world_path
    from sim._bullet import pb
    from sim.simulator import Simulation
    from sim.world_file import load_world

    world = load_world(resolve_world_path("default"))
    found = 0
    with Simulation(world, seed=5, noise="default") as sim:
        r = sim.robot
        for (x, y) in ((0.1, -0.7), (1.5, 1.5), (-1.5, 1.0), (1.8, -1.0)):
            for k in range(8):
                yaw = k * math.pi / 4
                pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                                   physicsClientId=sim.client)
                rgb, z = r._render()
                found += len(FloorCoinDetector(r.camera_info()).detect(rgb, z, (x, y, yaw)))
    assert found == 0


def test_a_cardboard_box_is_not_a_row_of_coins_and_a_coin_beside_it_is_found():
    # the blocked_path fault's boxes: their brown is at the edge of the golden hues, and the noisy
    # camera leaves the bottom row of a box face in floor-height speckles (before the fix: 111
    # false coins over 32 views of a box at 0.7 and 1.1 m; the mission tossed its coins again for them)
    from mission.commands.common import resolve_world_path
    from sim._bullet import pb
    from sim.simulator import Simulation
    from sim.world_file import load_world

    world = load_world(resolve_world_path("default"))
    false, found = 0, []
    with Simulation(world, seed=5, noise="default") as sim:
        r = sim.robot
        r.set_camera_rate(5.0)
        for (x, y), yaw, d in (((0.1, -0.7), 0.0, 1.1), ((0.1, -0.7), math.pi / 2, 1.1), ((1.5, 1.5), 0.0, 1.1),
                               ((1.5, 1.5), math.pi / 2, 0.7), ((1.8, -1.0), 0.0, 1.1), ((1.8, -1.0), 3 * math.pi / 2, 1.1)):
            c, s = math.cos(yaw), math.sin(yaw)
            box = sim.add_box((x + d * c, y + d * s), 0.12, yaw + 0.3)
            coin = (x + 0.8 * c + 0.3 * s, y + 0.8 * s - 0.3 * c)  # ahead, to the right of the box
            body = sim.spawn_coin((coin[0], coin[1], 0.01), (0, 0, 0))
            pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                               physicsClientId=sim.client)
            sim.step(0.45)
            ims = r.read_images()
            rgb = [i for i in ims if i.data.ndim == 3][-1].data
            depth = [i for i in ims if i.data.ndim == 2][-1].data
            cx, cy, _ = pb.getBasePositionAndOrientation(body, physicsClientId=sim.client)[0]
            dets = FloorCoinDetector(r.camera_info()).detect(rgb, depth, sim.truth.robot_pose())
            near = [dd for dd in dets if math.hypot(dd.position[0] - cx, dd.position[1] - cy) <= 0.03]
            found.append(len(near) == 1)
            false += len(dets) - len(near)
            for b, bodies in ((box, sim.scene.boxes), (body, sim.scene.coins)):
                pb.removeBody(b, physicsClientId=sim.client)
                bodies.remove(b)
    assert false == 0
    assert all(found)
