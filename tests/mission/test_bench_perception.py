"""`mission bench perception`'s core on a few real rendered frames: the detectors' costs and the
ring filters' rejections counted by named step (perception.rings.Rejection)."""

from __future__ import annotations

from mission.bench.perception import bench_perception_resolution, perception_frames
from perception.rings import Rejection
from sim.assets import default_world_path
from sim.world_file import load_world


def test_the_ring_filters_rejections_are_counted_by_step():
    frames, info, grid, gallery = perception_frames(load_world(default_world_path()), 320, 240, seed=0)
    rings = [f for f in frames if f["kind"] == "ring"][:4]
    others = [f for f in frames if f["kind"] in ("face", "cylinder")][:4]
    r = bench_perception_resolution(rings + others, info, grid, gallery, baseline_frames=1, iterations=20, seed=0)
    assert r["frames"] == len(rings) + len(others) and r["ring_ms"] > 0
    assert r["ring_detected"] >= len(rings) - 1  # the ring views see their rings
    assert r["ring_rejected"] and set(r["ring_rejected"]) <= {str(x) for x in Rejection}
    assert all(n > 0 for n in r["ring_rejected"].values())
