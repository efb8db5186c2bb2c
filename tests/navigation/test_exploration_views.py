"""Exploration views planned for what each detector sees: per-detector view models, fewer stops,
the credit for frames while driving, the re-plan from a pose, the independent coverage check
(``verify_coverage``), determinism; the shared ROS maps where they are (skipped otherwise)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from behaviours.wander import MAX_LOOK_GAP, fill_headings

from navigation.exploration import (FACE_VIEW, RING_VIEW, WELL_VIEW, ExplorationParams, ViewModel,
                                    coverage_points, lattice_points, previous_points, reachable_free, replan, seen_mask,
                                    tour_time,
                                    verify_coverage)
from navigation.grid import OccupancyGrid

MAPS = Path(__file__).resolve().parents[3] / "shared" / "maps"


def room(w: float, h: float, *, specks=()) -> OccupancyGrid:
    """A w x h m room (0.05 m cells, walls 2 cells thick), with one-cell specks at (x, y)."""
    rows, cols = int(round(h / 0.05)) + 4, int(round(w / 0.05)) + 4
    d = np.full((rows, cols), 100, dtype=np.int8)
    d[2:-2, 2:-2] = 0
    for x, y in specks:
        d[rows - 1 - int(y / 0.05), int(x / 0.05)] = 100  # (map_server rows: row 0 is the top)
    return OccupancyGrid(d, 0.05, (0.0, 0.0, 0.0))


def zigzag() -> OccupancyGrid:
    """A 12 x 3 m hall cut into a zigzag by three partitions (0.05 m cells)."""
    d = np.full((60, 240), 100, dtype=np.int8)
    d[2:-2, 2:-2] = 0
    d[2:45, 60:62] = 100
    d[15:58, 120:122] = 100
    d[2:45, 180:182] = 100
    return OccupancyGrid(d, 0.05, (0.0, 0.0, 0.0))


def looks(tour) -> np.ndarray:
    return np.array([(q.x, q.y, h) for q in tour.points for h in q.headings]).reshape(-1, 3)


def test_view_models_are_the_detectors_measured_ones_with_the_caps_applied():
    p = ExplorationParams()
    models = {name: (surface, m) for name, surface, m in p.models()}
    assert models["faces"] == ("wall", FACE_VIEW) and models["rings"] == ("wall", RING_VIEW)
    assert models["wells"] == ("floor", WELL_VIEW)
    assert RING_VIEW.max_range < FACE_VIEW.max_range and RING_VIEW.max_incidence > FACE_VIEW.max_incidence
    near = {name: m for name, _, m in replace(p, max_range=1.8, max_incidence=math.radians(40)).models()}
    assert all(m.max_range == 1.8 for m in near.values())
    assert near["faces"].max_incidence == pytest.approx(math.radians(40))
    with pytest.raises(ValueError):
        ViewModel(2.0, 1.0)


def test_verify_coverage_known_answer_for_one_look():
    """A 4 x 4 m room, one look east from the centre: the east wall is 2 m away; the 60 degree
    view spans 2 tan 30 = 2.31 m of it, all within the face model (2.5 m, 50 degrees): 2.31 m of
    the 16 m of wall, 14 %; nothing of the other walls."""
    g = room(4.0, 4.0)
    c = (2.1, 2.1)
    one = verify_coverage(g, np.array([[c[0], c[1], 0.0]]), start=c)
    assert one["walls"]["length_m"] == pytest.approx(16.0, abs=1.0)
    assert one["faces"]["coverage"] == pytest.approx(2.31 / 16.0, abs=0.02)
    # turning all round from the centre: each wall within 2.5 m and 50 degrees: 3 m of its 4 m
    ring = verify_coverage(g, np.array([[c[0], c[1], k * math.pi / 3] for k in range(6)]), start=c)
    assert ring["faces"]["coverage"] == pytest.approx(0.75, abs=0.04)


def test_fewer_stops_than_before_on_a_map_with_specks_and_the_walls_still_covered():
    """SLAM specks (single occupied cells in the open) are no walls for a face or a ring: the
    previous planner stopped to look at each, ours does not; the independent check still finds
    the room's walls and floor covered."""
    rng = np.random.default_rng(1)
    specks = [(float(x), float(y)) for x, y in np.column_stack([rng.uniform(0.8, 7.6, 40), rng.uniform(0.8, 2.6, 40)])]
    g = room(8.0, 3.0, specks=specks)
    start = (0.6, 0.6)
    ours, before = coverage_points(g, start), previous_points(g, start)
    assert len(ours.points) < len(before.points)
    check = verify_coverage(g, looks(ours), start=start, frames=ours.extra["frames"])
    assert check["walls"]["coverage"] >= 0.95 and check["wells"]["coverage"] >= 0.95


def test_default_world_no_more_stops_than_before_and_honestly_covered():
    from sim.assets import default_world_path
    from sim.world_file import load_world

    w = load_world(default_world_path())
    start = tuple(w.start[:2])
    ours, before = coverage_points(w.grid, start), previous_points(w.grid, start)
    # two stops more than the previous planner's 9 (its walls ask for views nearer and more
    # head-on, its floor for wells, and every patch of wall a third seen: the nooks the share
    # leaves), fewer looks than the previous planner's filled to 60 degree gaps
    assert len(ours.points) <= len(before.points) + 2
    assert sum(len(q.headings) for q in ours.points) < 6 * len(before.points)
    ours_check = verify_coverage(w.grid, looks(ours), start=start, frames=ours.extra["frames"])
    before_check = verify_coverage(w.grid, looks(before), start=start)
    assert ours_check["walls"]["coverage"] >= 0.95 > before_check["walls"]["coverage"]
    assert ours_check["wells"]["coverage"] >= 0.95


def test_crediting_frames_while_driving_drops_stops():
    g = zigzag()
    start = (0.5, 0.5)
    plain = coverage_points(g, start, ExplorationParams(drive_credit=False))
    credit_params = ExplorationParams(drive_credit=True)
    credit = coverage_points(g, start, credit_params)
    assert len(credit.points) < len(plain.points)
    assert sum(len(q.headings) for q in credit.points) < sum(len(q.headings) for q in plain.points)
    frames = credit.extra["frames"]
    assert len(frames) > 20 and len(plain.extra["frames"]) == 0
    # the independent check, given the frames along the paths (the looks alone see less)
    check = verify_coverage(g, looks(credit), credit_params, start=start, frames=frames)
    assert check["walls"]["coverage"] >= 0.95 and check["wells"]["coverage"] >= 0.95
    alone = verify_coverage(g, looks(credit), credit_params, start=start)
    assert alone["faces"]["coverage"] <= check["faces"]["coverage"]
    # rings are not found in frames while driving (RING_VIEW.moving): the frames add nothing to them
    assert alone["rings"]["coverage"] == check["rings"]["coverage"] >= 0.95
    assert credit.extra["expected_time_s"] < plain.extra["expected_time_s"]


def test_replan_from_a_pose_skips_points_whose_walls_were_seen():
    g = zigzag()
    start = (0.5, 0.5)
    tour = coverage_points(g, start)
    targets = tour.extra["targets"]
    assert len(tour.points) >= 3
    # nothing seen: every point stays (re-ordered from the pose at most)
    same = replan(g, tour, 0, (*start, 0.0), np.zeros(len(targets), dtype=bool))
    assert sorted((q.x, q.y) for q in same.points) == sorted((q.x, q.y) for q in tour.points)
    # the camera stood at the last point and took its looks: that point is not visited again
    last = tour.points[-1]
    seen = seen_mask(g, targets, np.array([(last.x, last.y, h) for h in last.headings]))
    assert seen[last.targets].all()
    new = replan(g, tour, 0, (*start, 0.0), seen)
    assert (last.x, last.y) not in [(q.x, q.y) for q in new.points]
    assert len(new.points) < len(tour.points)
    assert new.extra["skipped_seen"] >= 1
    # points before the index stay as they were
    later = replan(g, tour, 1, (tour.points[0].x, tour.points[0].y, 0.0), seen)
    assert later.points[0] is tour.points[0]
    # a point whose targets are partly seen looks only where it still must
    q = tour.points[0]
    part = np.zeros(len(targets), dtype=bool)
    part[q.targets[: len(q.targets) // 2]] = True
    kept = next(p for p in replan(g, tour, 0, (*start, 0.0), part).points if (p.x, p.y) == (q.x, q.y))
    assert kept.covers < q.covers
    # a point to be tried again (skipped once: ``SkipPoint``) stays at the end of the tour
    first = tour.points[0]
    again = replace(tour, points=tour.points[1:] + (first,), extra={**tour.extra, "retried": ((first.x, first.y),)})
    moved = replan(g, again, 0, (first.x, first.y, 0.0), np.zeros(len(targets), dtype=bool))
    assert (moved.points[-1].x, moved.points[-1].y) == (first.x, first.y)


def test_tours_and_replans_are_deterministic():
    g = zigzag()
    a = coverage_points(g, (0.5, 0.5), ExplorationParams(drive_credit=True))
    b = coverage_points(g, (0.5, 0.5), ExplorationParams(drive_credit=True))
    assert [(q.x, q.y, q.headings) for q in a.points] == [(q.x, q.y, q.headings) for q in b.points]
    assert a.length == b.length and a.extra["expected_time_s"] == b.extra["expected_time_s"]
    seen = seen_mask(g, a.extra["targets"], np.array([[6.0, 1.5, 0.0], [6.0, 1.5, math.pi]]))
    ra, rb = replan(g, a, 0, (0.5, 0.5, 0.0), seen), replan(g, b, 0, (0.5, 0.5, 0.0), seen)
    assert [(q.x, q.y, q.headings) for q in ra.points] == [(q.x, q.y, q.headings) for q in rb.points]


def test_expected_time_counts_path_stops_looks_and_turns():
    from navigation.exploration import ExplorationPoint

    p = ExplorationParams()
    pts = (ExplorationPoint(0.0, 0.0, (0.0, math.pi / 2), 1), ExplorationPoint(1.0, 0.0, (0.0,), 1))
    want = 6.0 / p.speed + 2 * p.stop_time + 3 * p.look_time + (math.pi / 2) / p.turn_rate
    assert tour_time(pts, 6.0, p) == pytest.approx(want)


@pytest.mark.skipif(not (MAPS / "turtlebot3_world.yaml").is_file(), reason="shared maps not present")
def test_turtlebot3_world_is_covered_with_fewer_looks_than_before():
    from mission.bench.exploration import bench_maps

    name, g, start = next(m for m in bench_maps(seeds=()) if m[0] == "turtlebot3_world")
    ours, before = coverage_points(g, start), previous_points(g, start)
    # its nine round pillars are posts: every side of each is seen (the post rule), which takes a
    # stop more than the previous planner's 15, with far fewer looks (62 against 109 filled)
    assert len(ours.points) <= len(before.points) + 1
    assert sum(len(q.headings) for q in ours.points) < 0.7 * sum(len(fill_headings(q.headings, MAX_LOOK_GAP))
                                                                 for q in before.points)
    check = verify_coverage(g, looks(ours), start=start, frames=ours.extra["frames"])
    assert check["walls"]["coverage"] >= 0.95 and check["wells"]["coverage"] >= 0.95


@pytest.mark.skipif(not (MAPS / "willow_garage.yaml").is_file(), reason="shared maps not present")
def test_willow_garage_crop_takes_far_fewer_stops_than_before():
    from mission.bench.exploration import bench_maps

    name, g, start = next(m for m in bench_maps(seeds=()) if m[0].startswith("willow_garage"))
    ours, before = coverage_points(g, start), previous_points(g, start)
    assert len(ours.points) < 0.7 * len(before.points) and ours.length < before.length
    check = verify_coverage(g, looks(ours), start=start, frames=ours.extra["frames"])
    assert check["walls"]["seeable"] > 0 and check["walls"]["coverage"] >= 0.85
    assert check["wells"]["coverage"] >= 0.95


def test_bench_plans_and_checks_tours_on_the_world_files_it_is_given(tmp_path, capsys):
    """``mission bench exploration --maps --world-files A,B``: a user's worlds (here a --hard arena
    and the default world), each planned from its robot's start and checked independently; a file
    that does not load is a one-line error naming it, exit 2."""
    import json

    from mission.cli import main
    from sim.assets import default_world_path
    from sim.generator import HardParams, generate_world

    hard = generate_world(2, tmp_path / "hard-2", hard=HardParams())
    assert main(["bench", "exploration", "--maps", "--json", "--world-files", f"{hard},{default_world_path()}"]) == 0
    rows = json.loads(capsys.readouterr().out)["maps"]
    assert [r["map"] for r in rows] == ["hard-2", default_world_path().parent.name]
    for r in rows:
        assert r["ours"]["walls"] >= 0.95 and r["ours"]["wells"] >= 0.95
        assert r["ours_standing"]["stops"] >= r["ours"]["stops"] > 0
    assert main(["bench", "exploration", "--maps", "--world-files", str(tmp_path / "none.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--world-files" in err and "none.yaml" in err


def test_the_independent_check_counts_only_what_some_camera_can_see():
    """``verify_coverage``'s denominator is every wall cell a reverse ray leaves for a place the
    robot can stand: a camera standing everywhere, looking everywhere, sees (nearly) all of it.
    With the first 8 cm of each reverse ray let through its neighbours, it counted cells hidden
    in a SLAM map's ragged walls that no camera sees: 91 % of the depot's was all there was."""
    from sim.generator.maps import crop_grid, load_map

    root = Path(__file__).resolve().parents[2]
    g = crop_grid(load_map(root / "worlds" / "maps" / "depot.yaml"), (0.0, 0.0, 10.5, 15.4))
    p = ExplorationParams()
    reach = reachable_free(g, None, radius=p.robot_radius + p.clearance)
    rr, cc = np.nonzero(reach)
    k = int(np.argmin((rr - rr.mean()) ** 2 + (cc - cc.mean()) ** 2))
    start = tuple(float(v) for v in g.cell_to_world(rr[k], cc[k]))
    reach = reachable_free(g, start, radius=p.robot_radius + p.clearance)
    pts = lattice_points(g, reach, 0.3)
    everywhere = np.array([(x, y, h) for x, y in pts for h in np.radians(np.arange(0, 360, 50))])
    v = verify_coverage(g, everywhere, p, start=start)
    assert v["walls"]["seeable"] > 200
    assert v["faces"]["coverage"] >= 0.99 and v["rings"]["coverage"] >= 0.99 and v["wells"]["coverage"] >= 0.99
