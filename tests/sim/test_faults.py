"""Fault injection (sim/faults/): spec parsing, stream independence, nominal bytes unchanged, and
for each fault a short open-loop simulation showing its effect on the sensor data against ground
truth (noise none unless said)."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

import simworlds
from sim import faults as F
from sim import people
from sim._bullet import pb
from sim.drive import drive
from sim.paraphrases import TOPICS, UNSURE
from sim.config import SimConfig
from sim.simulator import Simulation
from simworlds import box_world, drive_collect
from robot_api.geometry import wrap_angle

COMMANDS = [(0.4, 0.3, 1.5), (0.0, -1.0, 1.0), (0.3, 0.0, 1.0)]


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    return box_world(tmp_path_factory.mktemp("faults"))


# ------------------------------------------------------------------------------------- parsing


def test_presets_parse_and_grow_in_severity():
    assert not F.parse_faults("none") and not F.parse_faults(None)
    sizes = {}
    for name in ("mild", "moderate", "severe"):
        plan = F.parse_faults(name)
        assert plan.spec == name and plan
        assert all(0 < f.intensity <= 1 for f in plan.faults)
        sizes[name] = (len(plan.faults), sum(f.intensity for f in plan.faults))
    assert sizes["mild"] < sizes["moderate"] < sizes["severe"]
    assert len(F.parse_faults("severe").faults) >= 15  # several faults at once
    assert set(F.FAULT_NAMES) == {n for names in F.GROUPS.values() for n in names}
    for spec in F.PRESETS.values():  # every preset is itself a valid list
        if spec:
            F.parse_faults(spec)


def test_list_with_start_and_duration():
    plan = F.parse_faults(" camera_drop=0.5 , kidnap=1@30+2.5,scan_blackout=0.25@10 ")
    assert plan.get("camera_drop") == F.Fault("camera_drop", 0.5, 0.0, None)
    k = plan.get("kidnap")  # start and duration are simulated seconds read from the spec, not timings
    assert (k.intensity, k.start, k.duration, k.end) == (1.0, 30.0, 2.5, 32.5)
    assert k.active(30.0) and k.active(32.4) and not k.active(29.9) and not k.active(32.5)
    b = plan.get("scan_blackout")  # (likewise: the spec's start, in simulated seconds)
    assert (b.start, b.duration, b.end) == (10.0, None, math.inf)
    assert plan.get("silence") is None
    assert [f.name for f in plan.faults] == ["camera_drop", "scan_blackout", "kidnap"]  # canonical order
    assert plan.canonical() == "camera_drop=0.5,scan_blackout=0.25@10,kidnap=1@30+2.5"


def test_preset_in_a_list_is_overridden_by_an_explicit_entry():
    plan = F.parse_faults("moderate,kidnap=0.5@100,camera_drop=0.9")
    assert plan.get("kidnap").start == 100.0 and plan.get("camera_drop").intensity == 0.9
    assert len(plan.faults) == len(F.parse_faults("moderate").faults) + 1


@pytest.mark.parametrize("spec, words", [
    ("", ["empty", "preset"]),
    ("   ", ["empty"]),
    ("camera_drop=0.5,,scan_drop=0.1", ["item 2 is empty"]),
    ("camera_drop", ["item 1", "'camera_drop'", "name=intensity"]),
    ("bogus", ["'bogus'", "preset"]),
    ("laser_fire=0.5", ["unknown fault 'laser_fire'", "camera_drop"]),
    ("camera_drop=", ["camera_drop", "no intensity"]),
    ("camera_drop=lots", ["camera_drop", "intensity 'lots'", "not a number"]),
    ("camera_drop=nan", ["camera_drop", "finite"]),
    ("camera_drop=1.5", ["camera_drop", "intensity 1.5", "[0, 1]"]),
    ("camera_drop=-0.1", ["[0, 1]"]),
    ("kidnap=1@", ["kidnap", "no start"]),
    ("kidnap=1@soon", ["kidnap", "start 'soon'"]),
    ("kidnap=1@-5", ["kidnap", "start -5", ">= 0"]),
    ("kidnap=1@5+", ["kidnap", "no duration"]),
    ("kidnap=1@5+0", ["kidnap", "duration 0", "> 0"]),
    ("kidnap=1@5+x", ["kidnap", "duration 'x'"]),
    ("kidnap=1@5+inf", ["kidnap", "finite"]),
    ("silence=0.1,silence=0.2", ["silence is given twice"]),
])
def test_every_parse_error_is_one_line_naming_the_bad_part(spec, words):
    with pytest.raises(F.FaultSpecError) as e:
        F.parse_faults(spec)
    msg = str(e.value)
    assert "\n" not in msg and isinstance(e.value, ValueError)
    for w in words:
        assert w in msg, (w, msg)


def test_simulation_rejects_a_bad_spec_before_building_anything(world):
    with pytest.raises(F.FaultSpecError):
        Simulation(world, faults="camera_drop=2")


# ------------------------------------------------------------------------------------- streams


def test_fault_streams_come_from_the_seed_and_the_name():
    a = F.fault_rng(3, "scan_drop").random(5)
    assert np.array_equal(a, F.fault_rng(3, "scan_drop").random(5))
    assert not np.array_equal(a, F.fault_rng(4, "scan_drop").random(5))
    assert not np.array_equal(a, F.fault_rng(3, "camera_drop").random(5))


SHORT = [(0.4, 0.3, 1.0), (0.0, -1.0, 0.5)]


def streams(world, spec, commands=SHORT, *, seed=7, noise="default", camera=5.0):
    """Open-loop drive with the camera on; per-stream SHA-256 digests and the fault log."""
    d = {k: hashlib.sha256() for k in ("odometry", "scan", "image")}
    with Simulation(world, seed=seed, noise=noise, faults=spec) as sim:
        r = sim.robot
        r.set_camera_rate(camera)
        for v, w, secs in commands:
            r.cmd_vel(v, w)
            for _ in range(int(round(secs / 0.1))):
                sim.step(0.1)
                for o in r.read_odometry():
                    d["odometry"].update(np.array([o.stamp, o.x, o.y, o.yaw, o.v, o.omega]).tobytes())
                for s in r.read_scans():
                    d["scan"].update(np.float64(s.stamp).tobytes() + s.ranges.tobytes())
                for im in r.read_images():
                    d["image"].update(np.float64(im.stamp).tobytes() + im.data.tobytes())
        return {k: v.hexdigest() for k, v in d.items()}, sim.truth.faults


def test_faults_none_gives_the_nominal_sensor_bytes(world, tmp_path):
    # regression digests (pybullet 3.2.7, numpy 1.x/2.x on x86-64). Changed on purpose by issue 9:
    # (1) the plane laser model (sim/laser.py, the default): 112 of this drive's 12,960 beams differed
    # from rayTestBatch's, by at most 3.4 mm (pybullet's ray test stops short on oblique hits of the
    # wells' thin boxes; the plane model is exact); (2) camera noise drawn in float32 (same
    # distributions, other draws); (3) multi-rate physics (long steps while nothing needs the fine
    # rate: sim/simulator.py), the velocity loop tracking the ramp's mean over each step, a planar
    # base and odometry from the body's displacement: every stamp is the same, the poses within
    # millimetres (tests/sim/test_multirate.py); "bullet": the same drive with pybullet's rays
    nominal = {"default": "6882e4bf213bb26a07963268f3e4396af6f5819a3162e95863389ada37be6d2d",
               "none": "155544b24dfd9dc49dc85fc5fa1b3ddf94cbc992d1ee621882f58bb770f7046b",
               "bullet": "f91e341e6f203bd639c80f950f18d03a7e08213a46c5676bd2b00e5ea2f92321"}
    a = drive(world, COMMANDS, seed=7, noise="default", frames_dir=tmp_path / "a")
    b = drive(world, COMMANDS, seed=7, noise="default", frames_dir=tmp_path / "b", faults="none")
    assert a["sensor_sha256"] == b["sensor_sha256"] and "faults" not in b
    c = drive(world, COMMANDS, seed=7, noise="none", faults="none")
    if _pybullet_version() == "3.2.7":
        assert a["sensor_sha256"] == nominal["default"]
        assert c["sensor_sha256"] == nominal["none"]
        rays = SimConfig().with_scan_model("bullet")
        assert drive(world, COMMANDS, seed=7, noise="none", config=rays)["sensor_sha256"] == nominal["bullet"]


def _pybullet_version() -> str:
    from importlib.metadata import version

    return version("pybullet")


def test_adding_a_fault_changes_neither_the_others_nor_the_nominal_streams(world):
    nominal, _ = streams(world, "none")
    one, log1 = streams(world, "scan_drop=0.5")
    two, log2 = streams(world, "scan_drop=0.5,camera_drop=0.5,depth_holes=0.5,mishear=1")
    assert one["odometry"] == nominal["odometry"] and one["image"] == nominal["image"]
    assert one["scan"] != nominal["scan"]
    assert two["scan"] == one["scan"] and two["odometry"] == nominal["odometry"]
    drops1 = [e for e in log1 if e[1] == "scan_drop"]
    assert drops1 and drops1 == [e for e in log2 if e[1] == "scan_drop"]
    assert any(e[1] == "camera_drop" for e in log2)
    speech_only, log = streams(world, "mishear=1,silence=1,paraphrase=1")
    assert speech_only == nominal and log == []  # nobody spoke


def test_a_kidnap_does_not_move_another_faults_injection_times(world):
    _, log1 = streams(world, "scan_spurious=0.5", camera=0.0)
    _, log2 = streams(world, "scan_spurious=0.5,kidnap=1@1+0.5", camera=0.0)
    assert any(e[1] == "kidnap" and "moved" in e[2] for e in log2)
    assert [e for e in log1 if e[1] == "scan_spurious"] == [e for e in log2 if e[1] == "scan_spurious"]


# ------------------------------------------------------------------------------------- helpers


def seed_with_early(name: str, rate: float, before: float, *, draw=None) -> int:
    """A seed whose fault stream puts the first episode of ``name`` before ``before`` seconds."""
    for seed in range(10_000):
        rng = F.fault_rng(seed, name)
        x = draw(rng) if draw else rng.exponential(1.0 / rate)
        if x < before:
            return seed
    raise AssertionError("no seed found")


def place(sim, x, y, yaw):
    r = sim.robot
    pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                       physicsClientId=sim.client)


def run(world, spec, commands, *, seed=0, noise="none", camera=0.0):
    with Simulation(world, seed=seed, noise=noise, faults=spec) as sim:
        sim.robot.set_camera_rate(camera)
        out = drive_collect(sim, commands)
        out["faults"] = sim.truth.faults
        out["distance"] = sim.truth.distance
        return out


TURN = [(0.0, 1.0, 2.0)]  # turning on the spot: every frame differs from the last
STRAIGHT = [(0.3, 0.0, 2.0)]


# ------------------------------------------------------------------------------------- camera


def test_camera_drop_loses_frames(world):
    nominal = run(world, "none", TURN, camera=5.0)
    hit = run(world, "camera_drop=1", TURN, camera=5.0)
    n0, n1 = len(nominal["rgb"]) + len(nominal["depth"]), len(hit["rgb"]) + len(hit["depth"])
    lost = [e for e in hit["faults"] if e[1] == "camera_drop"]
    assert lost and n1 == n0 - len(lost) and n1 < n0
    seqs = [im.seq for im in hit["rgb"]]
    assert seqs != list(range(seqs[0], seqs[0] + len(seqs))) or len(hit["rgb"]) < len(nominal["rgb"])


def test_camera_freeze_repeats_a_stale_frame_with_new_stamps(world):
    seed = seed_with_early("camera_freeze", 1 / 30, 0.6)
    hit = run(world, "camera_freeze=1", TURN, camera=10.0, seed=seed)
    ep = next(e for e in hit["faults"] if e[1] == "camera_freeze" and "frozen for" in e[2])
    rgb = hit["rgb"]
    same = [(a, b) for a, b in zip(rgb, rgb[1:]) if np.array_equal(a.data, b.data)]
    assert same, ep  # while turning, two frames in a row are the same picture
    assert all(b.stamp > a.stamp and b.seq > a.seq for a, b in same)
    nominal = run(world, "none", TURN, camera=10.0, seed=seed)
    assert not any(np.array_equal(a.data, b.data) for a, b in zip(nominal["rgb"], nominal["rgb"][1:]))


def test_rgbd_lag_stamps_old_depth_content_late(world):
    nominal = run(world, "none", TURN, camera=5.0)
    hit = run(world, "rgbd_lag=1", TURN, camera=5.0)
    nom = {d.seq: d for d in nominal["depth"]}
    lags = []
    for d in hit["depth"]:
        ref = nom[d.seq]
        assert np.array_equal(d.data, ref.data, equal_nan=True)  # the same content ...
        lags.append(d.stamp - ref.stamp)  # ... stamped later
    assert min(lags) > 0.04 and max(lags) < 0.16 and np.std(lags) > 0.005  # 0.05-0.15 s, jittered


def test_depth_noise_multiplies_the_kinect_noise(world):
    clean = run(world, "none", [(0.0, 0.0, 0.4)], camera=5.0)["depth"][0].data.astype(np.float64)
    noisy = run(world, "depth_noise=1", [(0.0, 0.0, 0.4)], camera=5.0)["depth"][0].data.astype(np.float64)
    ok = np.isfinite(clean) & np.isfinite(noisy)
    sigma = 0.0012 + 0.0019 * (clean[ok] - 0.4) ** 2
    ratio = np.std((noisy[ok] - clean[ok]) / sigma)
    assert 4.5 < ratio < 5.5  # (1 + 4 i) times the Kinect model


def test_depth_holes_punch_nan_patches(world):
    clean = run(world, "none", [(0.0, 0.0, 0.4)], camera=5.0)["depth"]
    holes = run(world, "depth_holes=1", [(0.0, 0.0, 0.4)], camera=5.0)["depth"]
    new = np.isnan(holes[0].data) & ~np.isnan(clean[0].data)
    assert new.mean() > 0.01
    from scipy import ndimage

    _, n = ndimage.label(new)
    assert n >= 2  # patches, not single pixels scattered everywhere
    assert ndimage.binary_opening(new, iterations=2).sum() > 0.5 * new.sum()


# ------------------------------------------------------------------------------------- laser


def test_scan_drop_loses_beams_as_inf_and_nan(world):
    clean = run(world, "none", TURN[:1])["scans"]
    hit = run(world, "scan_drop=1", TURN[:1])["scans"]
    assert all(np.isfinite(s.ranges).all() for s in clean)  # a closed room: every beam returns
    lost = np.concatenate([~np.isfinite(s.ranges) for s in hit])
    assert 0.2 < lost.mean() < 0.4  # 0.3 i of the beams
    assert any(np.isnan(s.ranges).any() for s in hit) and any(np.isinf(s.ranges).any() for s in hit)
    for a, b in zip(clean, hit):
        ok = np.isfinite(b.ranges)
        assert np.array_equal(a.ranges[ok], b.ranges[ok])  # the rest is untouched


def test_scan_spurious_adds_false_short_returns(world):
    clean = run(world, "none", STRAIGHT)["scans"]
    hit = run(world, "scan_spurious=1", STRAIGHT)["scans"]
    short = np.concatenate([b.ranges < a.ranges - 0.05 for a, b in zip(clean, hit)])
    assert 0.02 < short.mean() < 0.1
    assert all((b.ranges >= b.range_min).all() and (b.ranges <= np.maximum(a.ranges, 2.0)).all()
               for a, b in zip(clean, hit))


def test_scan_spurious_on_a_beam_below_range_min_reads_range_min(world):
    """A beam that reads -inf (closer than range_min) gets its false return at range_min, the
    "min(true range, 2 m)" bound, as when such readings were clamped to range_min."""
    from sim.config import RobotConfig, ScanConfig, SimConfig

    cfg = SimConfig(robot=RobotConfig(scan=ScanConfig(range_min=0.5)))  # the west wall, 0.4 m ahead, within it
    with Simulation(world, seed=0, noise="none", config=cfg, faults="scan_spurious=1") as sim:
        place(sim, 0.5, 1.5, math.pi)
        sim.robot.read_scans()
        sim.step(2.0)
        scans = np.array([s.ranges for s in sim.robot.read_scans()[1:]])
    close = (scans == -np.inf).any(axis=0)
    assert close.sum() >= 40  # the beams within 37 degrees of the wall's normal
    r = scans[:, close]
    assert set(np.unique(r)) == {-np.inf, np.float32(0.5)}  # false returns there: at range_min, none farther
    assert 0.02 < (r == 0.5).mean() < 0.1


def test_scan_blackout_is_a_blind_sector(world):
    hit = run(world, "scan_blackout=1", TURN)["scans"]
    for s in hit:
        blind = ~np.isfinite(s.ranges)
        assert 110 <= blind.sum() <= 122  # 120 degrees of 360 beams
        # one contiguous sector (circularly): one rise from seen to blind
        assert np.count_nonzero(np.diff(np.concatenate([blind, blind[:1]]).astype(int)) == 1) == 1
    first = np.flatnonzero(~np.isfinite(hit[0].ranges))
    assert all(np.array_equal(first, np.flatnonzero(~np.isfinite(s.ranges))) for s in hit)  # robot frame


# ------------------------------------------------------------------------------------- base


def odo_distance(out):
    o = out["odometry"][-1]
    return math.hypot(o.x, o.y)


def true_distance(world, out):
    x, y, _ = out["truth"][-1][1]
    return math.hypot(x - world.start[0], y - world.start[1])


def test_odom_bias_scales_the_odometry_against_the_true_distance(world):
    nominal = run(world, "none", STRAIGHT)
    hit = run(world, "odom_bias=1", STRAIGHT)
    assert odo_distance(nominal) / true_distance(world, nominal) == pytest.approx(1.0, abs=0.002)
    ratio = odo_distance(hit) / true_distance(world, hit)
    assert abs(ratio - 1.0) == pytest.approx(0.1, abs=0.005)
    spin = run(world, "odom_bias=1", [(0.0, 1.0, 1.0)])
    true_yaw = spin["truth"][-1][1][2] - world.start[2]
    assert abs(spin["odometry"][-1].yaw / true_yaw - 1.0) == pytest.approx(0.1, abs=0.01)


def test_odom_slip_bursts_integrate_motion_that_did_not_happen(world):
    seed = seed_with_early("odom_slip", 1 / 15, 0.5)
    nominal = run(world, "none", STRAIGHT, seed=seed)
    hit = run(world, "odom_slip=1", STRAIGHT, seed=seed)
    assert any(e[1] == "odom_slip" for e in hit["faults"])
    err = lambda out: abs(odo_distance(out) - true_distance(world, out)) + abs(out["odometry"][-1].yaw)
    assert err(nominal) < 0.005
    assert err(hit) > 0.03
    assert true_distance(world, hit) == pytest.approx(true_distance(world, nominal), abs=1e-6)  # the motion itself


def test_motor_lag_applies_commands_late(world):
    nominal = run(world, "none", STRAIGHT)
    hit = run(world, "motor_lag=1", STRAIGHT)
    moved = lambda out, i: math.hypot(out["truth"][i][1][0] - world.start[0], out["truth"][i][1][1] - world.start[1])
    assert moved(nominal, 2) > 0.02 and moved(hit, 2) < 1e-3  # 0.3 s: still standing
    assert moved(hit, 19) == pytest.approx(moved(nominal, 19) - 0.3 * 0.5, abs=0.05)  # 0.35-0.65 s late


def test_motor_stall_ignores_commands_for_a_while(world):
    seed = seed_with_early("motor_stall", 1 / 60, 0.3)
    nominal = run(world, "none", STRAIGHT, seed=seed)
    hit = run(world, "motor_stall=1", STRAIGHT, seed=seed)
    ep = next(e for e in hit["faults"] if e[1] == "motor_stall")
    assert hit["distance"] < nominal["distance"] - 0.2, ep
    assert hit["distance"] < 0.3 * 2.0 - 0.3 * 1.0  # at least a second of the two without motion


def test_kidnap_moves_the_robot_and_odometry_does_not_know(world):
    hit = run(world, "kidnap=1@0.5+0.1", [(0.0, 0.0, 1.0)])
    (t, name, detail), = hit["faults"]
    assert name == "kidnap" and 0.5 <= t < 0.6 and "moved 2.00 m" in detail
    before, after = hit["truth"][3][1], hit["truth"][-1][1]
    assert math.hypot(after[0] - before[0], after[1] - before[1]) == pytest.approx(2.0, abs=0.01)
    assert abs(wrap_angle(after[2] - before[2])) == pytest.approx(math.pi / 2, abs=0.01)
    o = hit["odometry"][-1]
    # (a standing base settles on its contacts by micrometres, which odometry measures)
    assert abs(o.x) < 1e-5 and abs(o.y) < 1e-5 and abs(o.yaw) < 1e-5
    assert world.wall_clearance(after[0], after[1]) > 0.18 + 0.1  # a free place, not into a wall
    assert hit["distance"] < 0.01


# ------------------------------------------------------------------------------------- world


def test_blocked_path_puts_a_box_the_laser_sees_ahead(world):
    seed = seed_with_early("blocked_path", 1 / 90, 0.3)
    with Simulation(world, seed=seed, noise="none", faults="blocked_path=1") as sim:
        before = sim.robot.read_scans()[-1]
        depth_before = sim.robot._capture("depth", 0.0).data
        sim.step(0.6)
        boxes = sim.truth.boxes()
        assert len(boxes) == 1 and len(sim.scene.boxes) == 1
        (bx, by, _), = boxes
        x, y, yaw = sim.truth.robot_pose()
        ahead = math.hypot(bx - x, by - y)
        assert 0.9 < ahead < 2.1
        assert abs(wrap_angle(math.atan2(by - y, bx - x) - yaw)) < 0.35
        assert sim.scene.boxes[0] in sim.robot._obstacles
        scan = sim.robot.read_scans()[-1]
        front = np.abs(np.remainder(np.arange(360) * 2 * math.pi / 360 - math.pi - (math.atan2(by - y, bx - x) - yaw)
                                    + math.pi, 2 * math.pi) - math.pi) < 0.05
        assert (scan.ranges[front] < before.ranges[front] - 0.3).all()  # the laser sees it
        assert scan.ranges[front].min() < ahead
        depth = sim.robot._capture("depth", sim.time).data  # the camera sees it too
        near = lambda z: np.count_nonzero(np.nan_to_num(z, nan=99.0) < ahead + 0.3)
        assert near(depth) > near(depth_before) + 500
        log = [e for e in sim.truth.faults if e[1] == "blocked_path"]
        assert len(log) == 1 and "ahead" in log[0][2]


# ------------------------------------------------------------------------------------- arm


def pick_ring(sim):
    r = sim.robot
    ring = sim.truth.rings()[0]
    rx, ry, rz = ring["position"]
    a = sim.config.robot.arm
    place(sim, rx, ry + a.tip_reach + 0.20 - 0.04, 0.0)  # right side to the south wall
    r.arm.command(lift=rz - 0.02, extend=0.0)
    sim.step(1.0)
    r.arm.command(extend=0.20)
    sim.step(2.0)
    r.arm.command(lift=rz + 0.08)
    sim.step(1.0)
    r.arm.command(extend=0.0)
    sim.step(2.0)
    assert sim.truth.held_ring_colour() == "green"


def test_grasp_slip_drops_a_held_ring_when_a_turn_pushes_it_out(world):
    # a seed whose slip threshold (exponential draw) lies in [0.05, 0.1): driving straight 2 s at
    # i = 1 adds 2 * 0.1 * SLIP_JOLT = 0.01 (no slip); turning in place at 1.5 rad/s pushes the
    # ring (about 0.1 m out) by about 0.2 m/s^2: about 0.1 a second, so 2 s of it slips it
    seed = next(s for s in range(10_000) if 0.05 <= F.fault_rng(s, "grasp_slip").exponential(1.0) < 0.1)
    with Simulation(world, seed=seed, noise="none", faults="grasp_slip=1") as sim:
        pick_ring(sim)
        assert not sim.truth.faults  # standing still: no slip
        sim.robot.cmd_vel(0.15, 0.0)
        sim.step(2.0)
        sim.robot.cmd_vel(0.0, 0.0)
        sim.step(1.0)
        assert not sim.truth.faults and sim.truth.held_ring_colour() is not None  # straight: still held
        sim.robot.cmd_vel(0.0, 1.5)
        sim.step(2.0)
        sim.robot.cmd_vel(0.0, 0.0)
        sim.step(1.5)
        assert sim.truth.held_ring_colour() is None and sim.robot.arm.state().hook_load == 0.0
        ring = sim.truth.rings()[0]
        assert not ring["held"] and ring["position"][2] < 0.1  # on the floor
        assert [e[1] for e in sim.truth.faults] == ["grasp_slip"]


def test_coin_bounce_throws_a_coin_out_of_the_well(world):
    with Simulation(world, seed=0, noise="none", faults="coin_bounce=1") as sim:
        r = sim.robot
        well = sim.truth.wells()[0]
        wx, wy, _ = well["position"]
        place(sim, wx, wy + sim.config.robot.arm.tip_reach + 0.20, 0.0)
        r.arm.command(lift=0.52)
        sim.step(1.5)
        r.arm.command(extend=0.20)
        sim.step(2.0)
        assert r.arm.release_coin()
        sim.step(3.0)
        (x, y, z), = sim.truth.coins()
        assert sim.truth.coin_wells() == [None]
        assert math.hypot(x - wx, y - wy) > well["radius"] and z < 0.02  # on the floor outside
        assert [e[1] for e in sim.truth.faults] == ["coin_bounce"]


# ------------------------------------------------------------------------------------- people


def face_front(sim, name, dist=0.6):
    f = next(f for f in sim.truth.faces() if f["name"] == name)
    (fx, fy, _), (nx, ny) = f["position"], f["normal"]
    place(sim, fx + nx * dist, fy + ny * dist, math.atan2(-ny, -nx))


def ask(sim, text, wait=6.0):
    return simworlds.ask(sim, text, wait)


QUESTION = "What is your favourite colour?"


def test_chained_faults_keep_their_own_draws(world):
    """A fault applied after another (mishear after paraphrase, rgbd_lag after camera_drop) draws
    the same whatever the first one did."""
    def speech(spec):
        with Simulation(world, seed=2, noise="none", faults=spec) as sim:
            face_front(sim, "anna")
            for _ in range(6):
                ask(sim, QUESTION)
            return [e[0] for e in sim.truth.faults if e[1] == "mishear"]
    alone = speech("mishear=0.5")
    assert 0 < len(alone) < 6 and speech("mishear=0.5,paraphrase=1") == alone

    def lags(spec):
        out = run(world, spec, [(0.0, 1.0, 1.5)], camera=5.0)["faults"]
        return {e[2].split()[2]: e[2] for e in out if e[1] == "rgbd_lag"}
    a, b = lags("rgbd_lag=1"), lags("rgbd_lag=1,camera_drop=1")
    assert len(b) < len(a) and all(a[k] == v for k, v in b.items())


def test_silence_no_reply(world):
    with Simulation(world, seed=0, noise="none", faults="silence=1") as sim:
        face_front(sim, "anna")
        assert ask(sim, QUESTION) is None
        (t, name, detail), = sim.truth.faults
        assert name == "silence" and "anna" in detail
    with Simulation(world, seed=0, noise="none", faults="silence=1@100") as sim:  # not yet
        face_front(sim, "anna")
        assert ask(sim, QUESTION) in people.COLOUR_PHRASES["green"]


def test_mishear_garbles_the_reply(world):
    with Simulation(world, seed=0, noise="none", faults="mishear=1") as sim:
        face_front(sim, "anna")
        heard = [ask(sim, QUESTION) for _ in range(4)]
    assert all(h is not None and h not in people.COLOUR_PHRASES["green"] for h in heard)
    assert all(set(h.split()) - set(" ".join(people.COLOUR_PHRASES["green"]).split()) <= set(F.NOISE_WORDS)
               for h in heard)  # words dropped or replaced by noise words, nothing new meant


def test_paraphrase_answers_outside_the_usual_tables(world):
    usual = {s for table in (people.COLOUR_PHRASES, people.LENGTH_PHRASES, people.HAIR_COLOUR_PHRASES)
             for v in table.values() for s in v} | set(people.YES_MARRY + people.NO_MARRY + people.YES_APPROVE
                                                      + people.NO_APPROVE)
    with Simulation(world, seed=0, noise="none", faults="paraphrase=1") as sim:
        face_front(sim, "anna")
        heard = [ask(sim, QUESTION) for _ in range(5)]
        face_front(sim, "gargamel")
        hair = ask(sim, "What kind of hair do you like on a woman?")
    allowed = set(TOPICS["favourite_colour"]["green"]) | set(UNSURE)
    assert all(h in allowed and h not in usual for h in heard)
    assert hair is not None and hair not in usual
    assert any(p in hair for p in TOPICS["hair_length"]["long"] + UNSURE)


def test_paraphrase_tables_cover_every_answer():
    for colour in people.COLOUR_PHRASES:
        assert len(TOPICS["favourite_colour"][colour]) >= 4
    for topic, values in (("hair_length", ("long", "short")), ("hair_colour", ("dark", "bright")),
                          ("marry", (True, False)), ("approve", (True, False))):
        assert all(len(TOPICS[topic][v]) >= 4 for v in values)
    assert "Why not!" in TOPICS["marry"][True] and "I'd rather not." in TOPICS["marry"][False]
    assert any(s.startswith("Hmm, I am not sure") for s in UNSURE)
