"""Multi-rate physics (``Simulation.step``, ``SimConfig.max_stride``): long physics steps while
nothing needs the fine rate give the same sensor stamps as fine stepping, the same motion within
millimetres, and fine steps wherever contact, the arm or a loose body needs them."""

from __future__ import annotations

import dataclasses
import math

import pytest

from robot_api.geometry import wrap_angle
from sim.config import SimConfig
from sim.simulator import Simulation
from simworlds import box_world, drive_collect

# a drive through the open middle of the box world: arcs, a turn in place, a stop
COMMANDS = [(0.3, 0.0, 1.5), (0.0, 1.0, 1.5), (0.4, 0.4, 1.5), (0.0, 0.0, 1.0), (0.2, -0.8, 1.5), (0.0, 0.0, 1.0)]


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    return box_world(tmp_path_factory.mktemp("multirate"))


def drive(world, stride: int, commands=COMMANDS, camera: float = 5.0):
    cfg = dataclasses.replace(SimConfig(), max_stride=stride)
    with Simulation(world, seed=4, noise="none", config=cfg) as sim:
        sim.robot.set_camera_rate(camera)
        out = drive_collect(sim, commands)
        return {"poses": [p for _, p in out["truth"]], "odom": out["odometry"], "scans": out["scans"],
                "rgb": out["rgb"], "depth": out["depth"], "renders": out["renders"],
                "physics_steps": sim.physics_steps, "ticks": sim.steps, "contacts": sim.truth.contacts}


def test_long_steps_keep_every_stamp_and_the_motion_within_millimetres(world):
    fine, multi = drive(world, 1), drive(world, SimConfig().max_stride)
    assert fine["ticks"] == multi["ticks"] == fine["physics_steps"]
    assert multi["physics_steps"] < 0.5 * fine["physics_steps"]  # the point of it
    assert fine["contacts"] == multi["contacts"] == 0
    for k in ("odom", "scans", "rgb", "depth"):
        assert [m.stamp for m in fine[k]] == [m.stamp for m in multi[k]], k
    pos = max(math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in zip(fine["poses"], multi["poses"]))
    yaw = max(abs(wrap_angle(a[2] - b[2])) for a, b in zip(fine["poses"], multi["poses"]))
    assert pos < 0.008 and yaw < math.radians(0.3), (pos, yaw)  # measured: 4.6 mm, 0.14 deg over 8.5 s
    # odometry (no noise) follows the true motion at either rate, interpolated inside long steps
    x0, y0, a0 = world.start
    for run in (fine, multi):
        o, (x, y, a) = run["odom"][-1], run["poses"][-1]
        c, s = math.cos(-a0), math.sin(-a0)
        rel = (c * (x - x0) - s * (y - y0), s * (x - x0) + c * (y - y0))
        assert math.hypot(o.x - rel[0], o.y - rel[1]) < 0.002 and abs(wrap_angle(o.yaw - (a - a0))) < 0.002
        assert math.hypot(*rel) > 0.8


def test_a_ramp_covers_its_own_distance_and_turn_at_any_step_length(world):
    """0.3 m/s at 1 m/s^2 for 1 s covers 0.3 - 0.045 = 0.255 m; 1 rad/s at 4 rad/s^2 turns
    1 - 0.125 = 0.875 rad."""
    for stride in (1, 5, 8):
        for (v, w), want in (((0.3, 0.0), 0.255), ((0.0, 1.0), 0.875)):
            run = drive(world, stride, [(v, w, 1.0)], camera=0.0)
            (x0, y0, a0), (x1, y1, a1) = run["poses"][0], run["poses"][-1]
            start = world.start
            got = math.hypot(x1 - start[0], y1 - start[1]) if v else wrap_angle(a1 - start[2])
            assert got == pytest.approx(want, abs=0.003), (stride, v, w, got)


def test_a_standing_base_holds_still_and_its_frames_come_from_one_render(world):
    run = drive(world, SimConfig().max_stride, [(0.3, 0.3, 1.0), (0.0, 0.0, 5.0)])
    still = run["poses"][25:]  # 1.5 s after the stop (the velocity ramp down, then the hold)
    assert max(math.hypot(a[0] - still[0][0], a[1] - still[0][1]) for a in still) < 5e-5  # (the render tolerance: 1e-4)
    assert max(abs(wrap_angle(a[2] - still[0][2])) for a in still) < 5e-5  # (the render tolerance: 1e-4)
    standing = [f for f in run["rgb"] + run["depth"] if f.stamp > 2.5]  # RGB and depth at 5 Hz each
    assert len(standing) >= 30
    assert run["renders"][-1] - run["renders"][24] <= 1  # all from one render (moving: one a frame)
    assert run["renders"][9] >= 8


def test_fine_steps_where_the_arm_works(world):
    cfg = SimConfig()
    with Simulation(world, seed=4, noise="none", config=cfg) as sim:
        sim.step(0.5)
        n0, t0 = sim.physics_steps, sim.steps
        sim.robot.arm.command(lift=0.45)  # 0.15 m at 0.15 m/s: about a second of motion
        sim.step(0.5)
        assert sim.physics_steps - n0 == sim.steps - t0  # every tick a step while the lift moves
        sim.step(2.0)
        n1, t1 = sim.physics_steps, sim.steps
        sim.step(1.0)
        assert sim.physics_steps - n1 <= (sim.steps - t1) / 4  # still again: long steps
