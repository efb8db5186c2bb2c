"""Same world + same seed = the same sensor streams, byte for byte."""

from __future__ import annotations

from sim.drive import drive
from simworlds import box_world

COMMANDS = [(0.4, 0.3, 1.5), (0.0, -1.0, 1.0), (0.3, 0.0, 1.0)]


def test_same_seed_same_sensor_bytes(tmp_path):
    world = box_world(tmp_path)
    a = drive(world, COMMANDS, seed=7, noise="default", frames_dir=tmp_path / "a")
    b = drive(world, COMMANDS, seed=7, noise="default", frames_dir=tmp_path / "b")
    c = drive(world, COMMANDS, seed=8, noise="default")
    assert a["frames"] > 5 and a["scans"] > 30
    assert a["sensor_sha256"] == b["sensor_sha256"]
    assert a["true_pose"] == b["true_pose"] and a["odometry_pose"] == b["odometry_pose"]
    files_a = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert files_a == sorted(p.name for p in (tmp_path / "b").iterdir())
    for name in files_a:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert c["sensor_sha256"] != a["sensor_sha256"]  # another seed, other noise
