"""``mission bench exploration``: our wall-coverage tour beside the original (Harris/Delaunay)
method on generated worlds, coverage by ``tour_coverage`` (camera FOV, the face model) and by the
independent check ``verify_coverage``; ``--maps``: ours beside the previous planner on the
default world, the shared ROS maps and generated worlds; ``--detectors``: where each detector
finds its objects.

The original method spins at each of its points: ``ORIGINAL_HEADINGS`` looks, every 45 degrees,
so that the 60 degree camera sees all around (with 15 degrees of overlap); ours looks only where
its points' walls are.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from mission.bench.common import frame_at
from mission.commands.common import EXIT_OK, InputError, one_line

EXP_TARGET = 0.95  # ours, on every world, by the independent check (walls within every wall model)
ORIGINAL_HEADINGS = 8  # looks per point of the original method: at least ceil(360 / 60) = 6


def exploration_world(seed, workdir):
    import numpy as np

    from navigation.exploration import (ExplorationParams, coverage_points, original_points, tour_coverage,
                                        verify_coverage)
    from sim.generator import generate_world
    from sim.world_file import load_world

    world = load_world(generate_world(seed, workdir / f"world-{seed}"))
    start = tuple(world.start[:2])
    row = {"seed": seed}
    params = ExplorationParams()
    for name, fn, kw in (("ours", coverage_points, {}), ("original", original_points, {"headings": ORIGINAL_HEADINGS})):
        t = time.perf_counter()
        tour = fn(world.grid, start, params, **kw)
        dt = time.perf_counter() - t
        poses = np.array([(q.x, q.y, h) for q in tour.points for h in q.headings]).reshape(-1, 3)
        cov = tour_coverage(world.grid, poses, params, start=start) if len(poses) else 0.0
        check = verify_coverage(world.grid, poses, params, start=start)
        row[name] = {"points": len(tour.points), "looks": len(poses), "length_m": tour.length,
                     "coverage": cov, "check_walls": check["walls"]["coverage"], "check_wells": check["wells"]["coverage"],
                     "time_s": dt, "wall_cells": tour.wall_cells}
    return row


MAPS_DIR_ENV = "MISSION_MAPS"  # where the real ROS maps are (default: ../shared/maps beside the checkout)
#: the willow_garage crop: rows, cols of a 20 x 15 m part (400 x 300 cells) with about 250 m^2 free
WILLOW_CROP = (slice(470, 770), slice(700, 1100))
VERIFY_TARGET = 0.95  # the independent check: share of the seeable wall length and floor seen


def maps_dir():
    import os

    here = Path(__file__).resolve().parents[2]
    return Path(os.environ.get(MAPS_DIR_ENV, here.parent / "shared" / "maps"))


def bench_maps(seeds=(1, 2, 3)):
    """(name, grid, start) of the maps the bench plans on: the default world, turtlebot3_world and
    a willow_garage crop (where the shared maps are), generated worlds of ``seeds``."""
    import tempfile

    import numpy as np

    from navigation.exploration import reachable_free
    from navigation.grid import OccupancyGrid
    from sim.assets import default_world_path
    from sim.generator import generate_world
    from sim.world_file import load_world

    out = []
    w = load_world(default_world_path())
    out.append(("default", w.grid, tuple(w.start[:2])))
    d = maps_dir()

    def centre_start(g):
        reach = reachable_free(g, None, radius=0.35)
        rr, cc = np.nonzero(reach)
        k = int(np.argmin((rr - rr.mean()) ** 2 + (cc - cc.mean()) ** 2))
        return tuple(float(v) for v in g.cell_to_world(rr[k], cc[k]))

    if (d / "turtlebot3_world.yaml").is_file():
        g = OccupancyGrid.from_map_server(d / "turtlebot3_world.yaml")
        out.append(("turtlebot3_world", g, centre_start(g)))
    if (d / "willow_garage.yaml").is_file():
        g = OccupancyGrid.from_map_server(d / "willow_garage.yaml")
        rs, cs = WILLOW_CROP
        data = g.data[rs, cs].copy()
        ox = g.origin[0] + cs.start * g.resolution
        oy = g.origin[1] + (g.rows - rs.stop) * g.resolution
        crop = OccupancyGrid(data, g.resolution, (ox, oy, 0.0))
        out.append(("willow_garage 20x15 m", crop, centre_start(crop)))
    with tempfile.TemporaryDirectory(prefix="bench-exp-maps-") as tmp:
        for seed in seeds:
            w = load_world(generate_world(seed, Path(tmp) / f"world-{seed}"))
            out.append((f"generated {seed}", w.grid, tuple(w.start[:2])))
    return out


def plan_row(name, grid, start):
    """Previous planner, ours standing (no credit for frames while driving) and ours (the
    mission's: frames while driving credited for faces and wells), each checked by
    ``verify_coverage`` (the independent check, given the frames where they are credited)."""
    import numpy as np

    from behaviours.wander import MAX_LOOK_GAP, fill_headings
    from navigation.exploration import (ExplorationParams, ExplorationPoint, coverage_points, previous_points,
                                        reachable_free, tour_time, verify_coverage)

    ours = ExplorationParams()
    row = {"map": name, "free_m2": float(reachable_free(grid, start, radius=ours.robot_radius + ours.clearance).sum()
                                         * grid.resolution ** 2)}
    from dataclasses import replace as _replace
    for label, params, fill in (("previous", None, True), ("ours_standing", _replace(ours, drive_credit=False), False),
                                ("ours", ours, False)):
        t = time.perf_counter()
        tour = previous_points(grid, start) if params is None else coverage_points(grid, start, params)
        dt = time.perf_counter() - t
        pts = tour.points
        if fill:  # the mission filled every point's looks to 60 degree gaps (wells in the open)
            pts = tuple(ExplorationPoint(q.x, q.y, fill_headings(q.headings, MAX_LOOK_GAP), q.covers) for q in pts)
        poses = np.array([(q.x, q.y, h) for q in pts for h in q.headings]).reshape(-1, 3)
        frames = tour.extra.get("frames") if params is not None and params.drive_credit else None
        v = verify_coverage(grid, poses, ours, start=start, frames=frames)
        row[label] = {"stops": len(pts), "looks": len(poses), "length_m": tour.length,
                      "expected_s": tour_time(pts, tour.length, ours), "plan_s": dt,
                      "walls": v["walls"]["coverage"], "wall_m": v["walls"]["length_m"],
                      "faces": v["faces"]["coverage"], "rings": v["rings"]["coverage"], "wells": v["wells"]["coverage"]}
    return row


def world_file_maps(spec: str):
    """(name, grid, start) of each world file of ``--world-files A,B,...`` (the robot's start, its
    map); InputError naming the file when one does not load."""
    from sim.world_file import load_world
    from sim.world_spec import WorldError

    out = []
    for f in [x for x in spec.split(",") if x]:
        try:
            w = load_world(f)
        except (WorldError, OSError) as e:
            raise InputError(f"--world-files {f}: {one_line(e)}") from None
        out.append((Path(f).parent.name or Path(f).stem, w.grid, tuple(w.start[:2])))
    if not out:
        raise InputError("--world-files: expected FILE[,FILE...]")
    return out


def cmd_bench_maps(args) -> int:
    spec = getattr(args, "world_files", None)
    maps = world_file_maps(spec) if spec else bench_maps(tuple(range(1, args.worlds + 1)))
    rows = [plan_row(*m) for m in maps]
    if args.json:
        print(json.dumps({"maps": rows, "whole_willow": whole_willow() if not spec else None,
                          "verify_target": VERIFY_TARGET}, indent=2))
        return EXIT_OK
    print("exploration tours: previous planner (walls from 0.4-2.5 m within 65 deg, looks filled to 60 deg gaps) / ours "
          "(per-detector views, stops dropped) standing / ours as the mission plans (frames while driving credited "
          "for faces and wells, 4 a target); coverage by verify_coverage "
          "(walls: within the face and ring models; wells: open floor)")
    print(f"  {'map':<22} {'free':>5} | {'method':<13} {'stops':>5} {'looks':>5} {'tour m':>7} {'exp. s':>7} "
          f"{'walls':>6} {'wells':>6} {'plan s':>6}")
    ok = True
    for r in rows:
        for label in ("previous", "ours_standing", "ours"):
            o = r[label]
            print(f"  {r['map'] if label == 'previous' else '':<22} {r['free_m2'] if label == 'previous' else '':>5.5} | "
                  f"{label:<13} {o['stops']:>5} {o['looks']:>5} {o['length_m']:>7.1f} {o['expected_s']:>7.0f} "
                  f"{100 * o['walls']:>5.1f}% {100 * o['wells']:>5.1f}% {o['plan_s']:>6.2f}")
        ok &= r["ours"]["walls"] >= VERIFY_TARGET and r["ours"]["wells"] >= VERIFY_TARGET
    whole = whole_willow() if not spec else None
    if spec:
        walls = sorted(r["ours"]["walls"] for r in rows)
        print(f"  ours on {len(rows)} world files: walls {100 * walls[0]:.1f}% least, {100 * walls[len(walls) // 2]:.1f}% "
              f"median; wells {100 * min(r['ours']['wells'] for r in rows):.1f}% least")
    if whole is not None:
        print(f"  whole willow_garage (1165x945 cells, {whole['free_m2']:.0f} m^2 reachable): ours {whole['stops']} stops, "
              f"{whole['length_m']:.0f} m, expected {whole['expected_s']:.0f} s; planned in {whole['plan_s']:.1f} s")
    print("targets:")
    print(f"  ours: walls and wells >= {100 * VERIFY_TARGET:g}% by the independent check on every map  "
          f"{'PASS' if ok else 'FAIL'}"
          + ("" if ok else " (" + ", ".join(f"{r['map']} walls {100 * r['ours']['walls']:.1f}%" for r in rows
                                           if r["ours"]["walls"] < VERIFY_TARGET or r["ours"]["wells"] < VERIFY_TARGET) + ")"))
    return EXIT_OK


def whole_willow():
    """Ours on the whole willow_garage map from the reachable cell nearest its centre (None
    without the shared maps): stops, length, expected time, planning time."""
    import numpy as np

    from navigation.exploration import coverage_points, reachable_free
    from navigation.grid import OccupancyGrid

    path = maps_dir() / "willow_garage.yaml"
    if not path.is_file():
        return None
    g = OccupancyGrid.from_map_server(path)
    reach = reachable_free(g, None, radius=0.35)
    rr, cc = np.nonzero(reach)
    k = int(np.argmin((rr - rr.mean()) ** 2 + (cc - cc.mean()) ** 2))
    start = tuple(float(v) for v in g.cell_to_world(rr[k], cc[k]))
    t = time.perf_counter()
    tour = coverage_points(g, start)
    dt = time.perf_counter() - t
    return {"stops": len(tour.points), "length_m": tour.length, "expected_s": tour.extra["expected_time_s"],
            "plan_s": dt, "free_m2": float(reachable_free(g, start, radius=0.30).sum() * g.resolution ** 2)}


DETECTOR_DISTANCES = (0.6, 1.0, 1.4, 1.8, 2.2, 2.6, 3.0, 3.4)  # m, camera to object
DETECTOR_ANGLES = (0, 20, 35, 45, 55, 65, 75)  # degrees off the wall normal (both sides)


def detector_ranges(world_arg: str = "default", *, seed: int = 0) -> dict:
    """Where each detector finds its objects: every face, ring and well of the world rendered from
    each of DETECTOR_DISTANCES and DETECTOR_ANGLES (wells: from four sides), the base teleported
    there (camera facing the object, clear of walls and wells, a clear line of sight), one frame
    (default noise), the detector run on it with the true pose; a hit is a detection within 0.3 m
    of the object. Returns ``{"face|1.4|45": [views, hits], ...}``. The planning view models
    (``navigation.exploration.FACE_VIEW``, ``RING_VIEW``, ``WELL_VIEW``) keep a margin inside."""
    import math

    from mission.commands.common import load_world_arg
    from mission.report import world_targets
    from perception.cylinders import CylinderDetector
    from perception.faces import FaceDetector
    from perception.rings import RingDetector
    from robot_api.geometry import wrap_angle
    from sim.simulator import Simulation

    world = load_world_arg(world_arg)
    res: dict[str, list[int]] = {}
    with Simulation(world, seed=seed, noise="default") as sim:
        r = sim.robot
        info, grid = r.camera_info(), r.static_map()
        mount_x = info.mount_xyz[0]
        dets = {"face": FaceDetector(info, grid, r.gallery()), "ring": RingDetector(info, grid),
                "cylinder": CylinderDetector(info, grid)}
        for t in world_targets(sim):
            if t["kind"] == "poster":
                continue
            pos = t["position"]
            wall = t["normal"] is not None
            for d in DETECTOR_DISTANCES:
                for a in (DETECTOR_ANGLES if wall else (0, 90, 180, 270)):
                    for sgn in ((1, -1) if wall and a else (1,)):
                        ang = (math.atan2(t["normal"][1], t["normal"][0]) + sgn * math.radians(a)) if wall \
                            else math.radians(a)
                        cx, cy = pos[0] + d * math.cos(ang), pos[1] + d * math.sin(ang)
                        yaw = ang + math.pi
                        bx, by = cx - mount_x * math.cos(yaw), cy - mount_x * math.sin(yaw)
                        if not _pose_ok(world, bx, by, 0.22, world.cylinders):
                            continue
                        if not _segment_clear(world, (cx, cy), (pos[0], pos[1]), skip_end=0.12 if wall else 0.0,
                                              wells=world.cylinders, skip_well=t["well"]):
                            continue
                        rgb, depth = frame_at(sim, (bx, by, wrap_angle(yaw)))
                        found = dets[t["kind"]].detect(rgb.data, depth.data, sim.truth.robot_pose(), stamp=rgb.stamp)
                        hit = any(math.dist(o.position[:2], pos[:2]) < 0.3 for o in found)
                        k = f"{t['kind']}|{d}|{a}"
                        n, h = res.get(k, [0, 0])
                        res[k] = [n + 1, h + int(hit)]
    return res


def _pose_ok(world, x, y, clearance, wells) -> bool:
    """A free cell with ``clearance`` to walls and wells."""
    import math

    g = world.grid
    r, c = g.world_to_cell(x, y)
    if not g.in_bounds(r, c) or not g.free[r, c] or world.wall_clearance(x, y) < clearance:
        return False
    return all(math.hypot(x - w.at[0], y - w.at[1]) >= w.radius + clearance for w in wells)


def _segment_clear(world, a, b, *, skip_end: float, wells, skip_well=None) -> bool:
    """No occupied cell on a -> b (less its last ``skip_end`` m) and no well across it."""
    import math

    import numpy as np

    g = world.grid
    length = math.dist(a, b)
    if length <= skip_end:
        return True
    t = np.linspace(0.0, (length - skip_end) / length, max(2, int((length - skip_end) / (g.resolution / 2))))
    r, c = g.world_to_cell(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
    if not np.all(g.in_bounds(r, c)) or g.occupied[r, c].any():
        return False
    for i, w in enumerate(wells):
        if i == skip_well:
            continue
        px, py, dx, dy = w.at[0] - a[0], w.at[1] - a[1], b[0] - a[0], b[1] - a[1]
        u = max(0.0, min(1.0, (px * dx + py * dy) / (length * length)))
        if math.hypot(px - u * dx, py - u * dy) < w.radius + 0.03:
            return False
    return True


def cmd_bench_detectors(args) -> int:
    res = detector_ranges()
    if args.json:
        print(json.dumps(res, indent=2))
        return EXIT_OK
    print("detections / views of every object of the default world, one frame each, by distance (m, rows) and "
          "angle off the wall normal (degrees, columns; wells: four sides)")
    for kind in ("face", "ring", "cylinder"):
        angles = DETECTOR_ANGLES if kind != "cylinder" else (0, 90, 180, 270)
        print(f"  {kind}s" + "".join(f"{a:>8}" for a in angles))
        for d in DETECTOR_DISTANCES:
            cells = []
            for a in angles:
                v = res.get(f"{kind}|{d}|{a}")
                cells.append(f"{v[1]:>3}/{v[0]:<3}" if v else "     - ")
            print(f"  {d:>5.1f}" + " ".join(f"{c:>7}" for c in cells))
    return EXIT_OK


def cmd_bench_exploration(args) -> int:
    if getattr(args, "detectors", False):
        return cmd_bench_detectors(args)
    if getattr(args, "maps", False):
        return cmd_bench_maps(args)
    import tempfile

    if args.worlds < 1:
        raise InputError(f"--worlds {args.worlds}: expected at least 1")
    from mission.logs import progress

    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-exp-") as tmp, progress("worlds", args.worlds) as bar:
        for seed in range(1, args.worlds + 1):
            rows.append(exploration_world(seed, Path(tmp)))
            bar.advance(note=f"seed {seed}")
    worst = min(r["ours"]["check_walls"] for r in rows)
    summary = {
        "ours_min_check_walls": worst,
        "ours_min_check_wells": min(r["ours"]["check_wells"] for r in rows),
        "ours_all_meet_target": all(r["ours"]["check_walls"] >= EXP_TARGET for r in rows),
        "ours_total_length_m": sum(r["ours"]["length_m"] for r in rows),
        "original_total_length_m": sum(r["original"]["length_m"] for r in rows),
        "ours_min_coverage": min(r["ours"]["coverage"] for r in rows),
        "original_min_coverage": min(r["original"]["coverage"] for r in rows),
        "original_min_check_walls": min(r["original"]["check_walls"] for r in rows),
    }
    if args.json:
        print(json.dumps({"worlds": rows, "summary": summary, "target": EXP_TARGET,
                          "original_headings": ORIGINAL_HEADINGS}, indent=2))
        return EXIT_OK
    print("exploration tours on generated worlds; cover = tour_coverage (wall cells seen within the face model "
          "and the look FOV), check = verify_coverage walls (the independent check: within every wall model); "
          f"the original spins, {ORIGINAL_HEADINGS} looks per point")
    print(f"  {'seed':>4} | {'ours: pts':>9} {'looks':>5} {'tour m':>7} {'cover':>7} {'check':>7} | "
          f"{'original: pts':>13} {'looks':>5} {'tour m':>7} {'cover':>7} {'check':>7}")
    for r in rows:
        o, g = r["ours"], r["original"]
        print(f"  {r['seed']:>4} | {o['points']:>9} {o['looks']:>5} {o['length_m']:>7.1f} {100 * o['coverage']:>6.1f}% "
              f"{100 * o['check_walls']:>6.1f}% | {g['points']:>13} {g['looks']:>5} {g['length_m']:>7.1f} "
              f"{100 * g['coverage']:>6.1f}% {100 * g['check_walls']:>6.1f}%")
    print(f"  total tour length: ours {summary['ours_total_length_m']:.1f} m, original "
          f"{summary['original_total_length_m']:.1f} m; least check: ours walls {100 * worst:.1f}% (wells "
          f"{100 * summary['ours_min_check_wells']:.1f}%), original walls {100 * summary['original_min_check_walls']:.1f}%")
    print("targets:")
    print(f"  ours walls >= {100 * EXP_TARGET:g}% by the independent check on every world: least {100 * worst:.2f}%  "
          f"{'PASS' if summary['ours_all_meet_target'] else 'FAIL'}")
    return EXIT_OK


def add_parser(bsub) -> None:
    """Add ``mission bench exploration`` to the ``mission bench`` subparsers."""
    p = bsub.add_parser("exploration", help="our coverage tour beside the original method on generated worlds",
                        description="Points, tour length and wall coverage (tour_coverage with the camera FOV) of "
                                    "our coverage tour and the original Harris/Delaunay method, side by side.")
    p.add_argument("--worlds", type=int, default=10, help="generated worlds, seeds 1..N (default 10)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--maps", action="store_true",
                   help="the previous planner beside ours on the default world, turtlebot3_world, a willow_garage "
                        "crop (where ../shared/maps is) and --worlds generated worlds, by the independent check")
    p.add_argument("--world-files", default=None, metavar="FILE,...",
                   help="with --maps: plan on these world files (their maps, from their robot's start) instead")
    p.add_argument("--detectors", action="store_true",
                   help="measure where each detector finds its objects (distance, angle off the wall) on the default "
                        "world: the figures behind the planner's view models")
    p.set_defaults(func=cmd_bench_exploration)
