"""``mission bench mission``: nested parts are exclusive and add up; the instrumentation goes away."""

from __future__ import annotations

import time

import pytest

from mission.bench.mission import PartTimer, bench_mission, instrumented


def test_nested_parts_count_only_their_own_time():
    timer = PartTimer()

    def inner():
        time.sleep(0.02)

    timed_inner = timer.wrap("inner", inner)

    def outer():
        time.sleep(0.01)
        timed_inner()
        timed_inner()

    t0 = time.perf_counter()
    timer.wrap("outer", outer)()
    wall = time.perf_counter() - t0
    assert timer.calls == {"inner": 2, "outer": 1}
    assert timer.seconds["inner"] == pytest.approx(0.04, abs=0.015)
    assert timer.seconds["outer"] == pytest.approx(0.01, abs=0.015)
    assert sum(timer.seconds.values()) == pytest.approx(wall, rel=0.01)


def test_instrumentation_is_removed_afterwards():
    from sim._bullet import pb
    from sim.robot import SimRobot
    from sim.simulator import Simulation

    before = (pb.stepSimulation, SimRobot._scan, Simulation.__init__)
    with instrumented(PartTimer()):
        assert pb.stepSimulation is not before[0] and SimRobot._scan is not before[1]
    assert (pb.stepSimulation, SimRobot._scan, Simulation.__init__) == before


def test_a_short_mission_is_accounted_for(tmp_path):
    from simworlds import box_world

    world = box_world(tmp_path, time_budget=6.0)
    res = bench_mission(world, seed=1, noise="default")
    parts = {p["part"]: p for p in res["parts"]}
    assert res["parts_sum_s"] == pytest.approx(res["wall_time_s"], rel=0.01)
    assert res["named_share"] >= 0.95
    # the mission's own pybullet steps (multi-rate) against the floor's, one a tick
    assert parts["physics: pybullet stepSimulation"]["calls"] == res["mission_physics_steps"] <= res["physics_steps"]
    assert "laser: plane model" in parts and "tree: ticks (behaviours' own Python)" in parts
    assert "localization: particle filter" in parts
    assert res["physics_floor_s"] > 0 and res["mission_over_floor"] > 1.0
    assert res["sim_time_s"] >= 6.0
