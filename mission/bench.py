"""``mission bench planners``: our lattice and grid planners beside baselines, same run.

Tasks: the S-maze (always) and turtlebot3_world and willow_garage from ``../shared/maps`` when
present (skipped, with a line saying so, when absent). For each: the median over ``--runs``
runs of our lattice A* (16 headings, obstacle heuristic included in its time) and our grid A*;
then once each the BASELINES of ``navigation.baselines``: the textbook pure-Python heapq lattice
A* (Euclidean heuristic) and ``networkx.astar_path`` on the explicit lattice graph (its build
time printed separately; skipped when the lattice is too large for networkx's memory).
"""

from __future__ import annotations

import json
import math
import statistics
import time
from pathlib import Path

from mission.commands.common import EXIT_OK, InputError, resolve_world_path
from robot_api.geometry import wrap_angle

SHARED_MAPS = Path(__file__).resolve().parents[1].parent / "shared" / "maps"

#: start and goal poses (map frame, metres, radians) on the shared maps; willow: across the building
MAP_TASKS = {
    "turtlebot3_world": ((1.975, 0.525, 0.0), (-2.225, -0.025, 0.0)),
    "willow_garage": ((44.425, 44.575, 0.0), (34.975, 2.525, 0.0)),
}
TARGETS = {  # (task, figure) -> (comparison, bound)
    ("s_maze", "lattice_ms"): ("<=", 30.0),
    ("s_maze", "speedup_vs_textbook"): (">=", 50.0),
    ("s_maze", "speedup_vs_networkx"): (">=", 100.0),
    ("s_maze", "cost_excess_pct"): ("<=", 2.0),
    ("willow_garage", "lattice_ms"): ("<=", 1000.0),
    ("willow_garage", "grid_ms"): ("<=", 200.0),
}


def _median_plan(planner, start, goal, runs):
    planner.plan(start, goal)  # warm-up: loads the compiled code
    times, path = [], None
    for _ in range(runs):
        t = time.perf_counter()
        path = planner.plan(start, goal)
        times.append(time.perf_counter() - t)
    return statistics.median(times), path


def bench_task(name, grid, start, goal, *, runs, baseline_budget_s, nx_max_bins):
    from navigation import baselines
    from navigation.costmap import inflate
    from navigation.errors import PlanningError
    from navigation.lattice import LatticeParams, LatticePlanner
    from navigation.planner2d import GridPlanner

    costmap = inflate(grid)
    lat = LatticePlanner(costmap, params=LatticeParams(headings=16))
    out = {"task": name, "map": f"{grid.cols}x{grid.rows} cells at {grid.resolution:g} m",
           "start": list(start), "goal": list(goal), "runs": runs}
    try:
        t_lat, p_lat = _median_plan(lat, start, goal, runs)
        t_grid, p_grid = _median_plan(GridPlanner(costmap), start, goal, runs)
    except PlanningError as exc:
        out["error"] = f"{type(exc).__name__}: {exc}"
        return out
    out.update(lattice_ms=t_lat * 1e3, lattice_heuristic_ms=p_lat.info["heuristic_time_s"] * 1e3,
               lattice_expansions=p_lat.expansions, lattice_cost=p_lat.cost,
               grid_ms=t_grid * 1e3, grid_expansions=p_grid.expansions, grid_cost=p_grid.cost)
    t = time.perf_counter()
    tb = baselines.textbook_lattice_astar(lat, start, goal, time_budget_s=baseline_budget_s)
    out.update(textbook_ms=(time.perf_counter() - t) * 1e3, textbook_expansions=tb["expansions"],
               textbook_cost=tb["cost"], textbook_timed_out=tb["timed_out"])
    if not tb["timed_out"]:
        out["speedup_vs_textbook"] = out["textbook_ms"] / out["lattice_ms"]
        out["cost_excess_pct"] = 100.0 * (p_lat.cost / tb["cost"] - 1.0)
    bins = int(costmap.traversable().sum()) * lat.params.headings
    if bins > nx_max_bins:
        out["networkx_skipped"] = f"{bins} lattice bins > --nx-max-bins {nx_max_bins} (networkx graph too large)"
        return out
    G, s_node, heur, info = baselines.build_lattice_graph(lat, start, goal)
    t = time.perf_counter()
    nxr = baselines.networkx_lattice_astar(G, s_node, heur, resolution=grid.resolution)
    out.update(networkx_ms=(time.perf_counter() - t) * 1e3, networkx_build_s=info["build_s"],
               networkx_nodes=info["nodes"], networkx_edges=info["edges"], networkx_cost=nxr["cost"])
    out["speedup_vs_networkx"] = out["networkx_ms"] / out["lattice_ms"]
    del G
    return out


def _verdicts(results):
    lines = []
    by = {r["task"]: r for r in results}
    for (task, key), (op, bound) in TARGETS.items():
        r = by.get(task)
        if r is None or key not in r:
            lines.append(f"  {task:<16} {key:<22} {op} {bound:g}: not measured")
            continue
        v = r[key]
        ok = v <= bound if op == "<=" else v >= bound
        lines.append(f"  {task:<16} {key:<22} {op} {bound:g}: {v:.2f}  {'PASS' if ok else 'FAIL'}")
    return lines


def _print(r):
    print(f"{r['task']} ({r['map']}), start {tuple(r['start'])}, goal {tuple(r['goal'])}, median of {r['runs']} runs")
    if "error" in r:
        print(f"  planning failed: {r['error']}")
        return
    print(f"  lattice A* (16 headings)  {r['lattice_ms']:9.1f} ms  (heuristic {r['lattice_heuristic_ms']:.1f} ms)"
          f"  expansions {r['lattice_expansions']:>8}  cost {r['lattice_cost']:.3f}")
    print(f"  grid A* (8-connected)     {r['grid_ms']:9.1f} ms  expansions {r['grid_expansions']:>8}  cost {r['grid_cost']:.3f}")
    tb = "timed out" if r["textbook_timed_out"] else f"cost {r['textbook_cost']:.3f}"
    print(f"  BASELINE textbook heapq   {r['textbook_ms']:9.1f} ms  expansions {r['textbook_expansions']:>8}  {tb}")
    if "networkx_ms" in r:
        print(f"  BASELINE networkx astar   {r['networkx_ms']:9.1f} ms  (graph build {r['networkx_build_s']:.1f} s: "
              f"{r['networkx_nodes']} nodes, {r['networkx_edges']} edges)  cost {r['networkx_cost']:.3f}")
    else:
        print(f"  BASELINE networkx astar   skipped: {r.get('networkx_skipped')}")
    ratios = []
    if "speedup_vs_textbook" in r:
        ratios.append(f"{r['speedup_vs_textbook']:.0f}x faster than textbook")
        ratios.append(f"cost {r['cost_excess_pct']:+.2f}% vs textbook")
    if "speedup_vs_networkx" in r:
        ratios.append(f"{r['speedup_vs_networkx']:.0f}x faster than networkx")
    if ratios:
        print("  lattice: " + ", ".join(ratios))


def cmd_bench_planners(args) -> int:
    from navigation.grid import OccupancyGrid
    from navigation.mazes import s_maze, s_maze_task

    if args.runs < 5:
        raise InputError(f"--runs {args.runs}: expected at least 5 (the bench reports medians)")
    if not (math.isfinite(args.baseline_budget) and args.baseline_budget > 0):
        raise InputError(f"--baseline-budget {args.baseline_budget:g}: expected a number of seconds > 0")
    if args.nx_max_bins < 0:
        raise InputError(f"--nx-max-bins {args.nx_max_bins}: expected an integer >= 0")
    maps_dir = SHARED_MAPS if args.maps is None else Path(args.maps)
    if args.maps is not None and not maps_dir.is_dir():  # the default may be absent: its maps are skipped
        raise InputError(f"--maps {args.maps}: expected a directory of maps")
    tasks = [("s_maze", s_maze(), *s_maze_task())]
    skipped = []
    for name, (start, goal) in MAP_TASKS.items():
        yaml_path = maps_dir / f"{name}.yaml"
        if yaml_path.exists():
            tasks.append((name, OccupancyGrid.from_map_server(yaml_path), start, goal))
        else:
            skipped.append(f"{name}: skipped ({yaml_path} not found)")
    results = []
    for name, grid, start, goal in tasks:
        r = bench_task(name, grid, start, goal, runs=args.runs, baseline_budget_s=args.baseline_budget,
                       nx_max_bins=args.nx_max_bins)
        results.append(r)
        if not args.json:
            _print(r)
    if args.json:
        clean = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()} for r in results]
        print(json.dumps({"results": clean, "skipped": skipped}, indent=2))
    else:
        for line in skipped:
            print(line)
        print("targets:")
        print("\n".join(_verdicts(results)))
    return EXIT_OK


def add_bench_parser(sub) -> None:
    """Add the ``bench`` subcommand (with ``planners``) to the ``mission`` subparsers."""
    from mission.commands.common import Parser

    b = sub.add_parser("bench", help="benchmarks", description="Benchmarks of the navigation and perception code.")
    bsub = b.add_subparsers(dest="bench_command", metavar="SUBCOMMAND", parser_class=Parser)
    p = bsub.add_parser("planners", help="lattice and grid planners beside textbook and networkx baselines",
                        description="S-maze, turtlebot3_world, willow_garage: median times, expansions, costs and "
                                    "ratios of our lattice A* and grid A* beside a pure-Python textbook lattice A* and "
                                    "networkx.astar_path on the same lattice, measured in the same run.")
    p.add_argument("--runs", type=int, default=5, help="runs per planner for the median (>= 5, default 5)")
    p.add_argument("--maps", default=None, help=f"directory of the shared maps (default {SHARED_MAPS}; "
                                                "maps missing there are skipped)")
    p.add_argument("--baseline-budget", type=float, default=120.0,
                   help="seconds the textbook baseline may run per task (default 120)")
    p.add_argument("--nx-max-bins", type=int, default=3_000_000,
                   help="largest lattice (traversable cells x headings) given to networkx (default 3000000)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_planners)

    p = bsub.add_parser("localization", help="particle filter update time and accuracy in the simulator",
                        description="Update time for 500/2000/5000 particles x 60 beams on a real simulated scan "
                                    "beside a BASELINE vectorized-numpy update of the same model; error after the "
                                    "localization spin on generated worlds from a guess 0.5 m and 20 deg off; worst "
                                    "error while driving circles with the default odometry drift.")
    p.add_argument("--updates", type=int, default=60, help="timed updates per particle count (>= 50, default 60)")
    p.add_argument("--worlds", type=int, default=10, help="generated worlds (seeds 1..N) for the spin (default 10)")
    p.add_argument("--distance", type=float, default=50.0, help="metres to drive for tracking (default 50)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_localization)

    p = bsub.add_parser("exploration", help="our coverage tour beside the original method on generated worlds",
                        description="Points, tour length and wall coverage (tour_coverage with the camera FOV) of "
                                    "our coverage tour and the original Harris/Delaunay method, side by side.")
    p.add_argument("--worlds", type=int, default=10, help="generated worlds, seeds 1..N (default 10)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_exploration)

    p = bsub.add_parser("lattice-goals", help="fine approaches to poses beside walls in the simulator",
                        description="Trials of reaching lattice goals 0.40-0.42 m from a wall (right side to it) "
                                    "from 1-3 m away: lattice plan, pure pursuit, final-pose controller on the "
                                    "particle filter's estimate; true final error and wall contacts.")
    p.add_argument("--trials", type=int, default=50, help="number of trials (default 50)")
    p.add_argument("--seed", type=int, default=1, help="seed of the task draw and the simulations (default 1)")
    p.add_argument("--world", default=None, help="world file (default: the bundled default world)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_lattice_goals)

    p = bsub.add_parser("perception", help="per-frame cost of the detectors; cylinder fit beside pyransac3d",
                        description="Median per-frame cost of the face, ring and cylinder detectors on rendered "
                                    "scenes (the perceive harness's viewing poses) at 320x240 and 640x480; on the "
                                    "same voxelized clouds of the views of wells, our cylinder fit beside a "
                                    "BASELINE pyransac3d plane removal + Cylinder().fit, with both centre errors.")
    p.add_argument("--min-frames", type=int, default=60, help="rendered frames per resolution (>= 50, default 60)")
    p.add_argument("--baseline-frames", type=int, default=16,
                   help="well clouds given to both cylinder fits (default 16)")
    p.add_argument("--iterations", type=int, default=1000, help="BASELINE RANSAC iterations (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the BASELINE's random module (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_perception)

    from mission.bench_mission import add_parser as add_mission_bench_parser

    add_mission_bench_parser(bsub)  # mission bench mission (its own module)


# ============================================================================ localization
#
# ``mission bench localization``: particle-filter update time on a real simulated scan, beside a
# BASELINE (a plain vectorized-numpy likelihood-field update of the same model), and accuracy in
# the simulator: the localization spin on generated worlds and tracking while driving.

LOC_TARGETS = {  # figure -> (comparison, bound)
    "update_ms_2000": ("<=", 5.0),
    "spin_median_err_cm": ("<=", 5.0),
    "spin_median_err_deg": ("<=", 3.0),
    "drive_worst_err_cm": ("<=", 10.0),
}


def _box_world_doc(start=(1.2, 0.8, 0.0)) -> dict:
    """A 4 m x 3 m room (inner walls at x = 0.1, 3.9 and y = 0.1, 2.9) with the story's minimum."""
    res, w, h = 0.05, 80, 60
    rows = "\n".join("".join("#" if (r < 2 or r >= h - 2 or c < 2 or c >= w - 2) else "." for c in range(w))
                     for r in range(h)) + "\n"
    return {
        "format": 1, "name": "bench-box",
        "grid": {"resolution": res, "origin": [0.0, 0.0, 0.0], "rows": rows},
        "robot": {"start": {"x": start[0], "y": start[1], "yaw": start[2]}},
        "people": [
            {"name": "gargamel", "face": 3, "at": {"x": 3.7, "y": 1.5}, "role": "gargamel",
             "prefers": {"hair_length": "long", "hair_colour": "dark"}},
            {"name": "anna", "face": 40, "at": {"x": 2.0, "y": 2.7}, "hair": {"length": "long", "colour": "dark"},
             "favourite_colour": "green", "will_marry": True},
        ],
        "rings": [{"colour": "green", "at": {"x": 1.0, "y": 0.3}}],
        "cylinders": [{"colour": "green", "at": {"x": 2.5, "y": 1.2}}],
        "posters": [{"image": "ring:red", "at": {"x": 3.0, "y": 2.7}}],
    }


def _load_doc(doc: dict, directory: Path):
    import yaml

    from sim.world import load_world

    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "world.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return load_world(path)


def _scan_kwargs(s) -> dict:
    return {"range_max": s.range_max, "range_min": s.range_min, "mount_xy": s.mount_xy}


class BaselineParticleUpdate:
    """BASELINE: a straightforward vectorized-numpy update of the same model as
    :class:`navigation.localization.ParticleFilter` (same likelihood field and beam subsampling,
    log-likelihood sum tempered by ``beam_temper``, low-variance resampling to a fixed count);
    without KLD adaptation or recovery particles. Not for the robot."""

    def __init__(self, pf, particles, weights):
        self.field = pf.field
        self.params = pf.params
        self.origin = pf.grid.origin
        self.rng = pf.rng
        self.particles = particles.copy()
        self.weights = weights.copy()

    def loglik(self, r, a, mount_xy):
        import numpy as np

        f = self.field
        ox, oy, oyaw = self.origin
        bx = r * np.cos(a) + mount_xy[0]
        by = r * np.sin(a) + mount_xy[1]
        px, py, th = self.particles[:, 0:1], self.particles[:, 1:2], self.particles[:, 2:3]
        c, s = np.cos(th), np.sin(th)
        ex = px - ox + c * bx - s * by
        ey = py - oy + s * bx + c * by
        gx = math.cos(oyaw) * ex + math.sin(oyaw) * ey
        gy = -math.sin(oyaw) * ex + math.cos(oyaw) * ey
        rows, cols = f.p.shape
        col = np.floor(gx / f.resolution).astype(np.int64)
        row = rows - 1 - np.floor(gy / f.resolution).astype(np.int64)
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        pz = np.where(inside, f.p[np.clip(row, 0, rows - 1), np.clip(col, 0, cols - 1)], f.outside)
        return np.log(pz).sum(axis=1)

    def update(self, ranges, angles, *, range_max, range_min=0.0, mount_xy=(0.0, 0.0)):
        import numpy as np

        r = np.asarray(ranges, dtype=float)
        a = np.asarray(angles, dtype=float)
        step = max(1, int(math.ceil(len(r) / self.params.max_beams)))
        r, a = r[::step], a[::step]
        ok = np.isfinite(r) & (r < range_max) & (r > range_min)
        ll = self.loglik(r[ok], a[ok], mount_xy) / self.params.beam_temper
        w = self.weights * np.exp(ll - ll.max())
        w /= w.sum()
        n = len(w)
        cum = np.cumsum(w)
        cum[-1] = 1.0
        idx = np.searchsorted(cum, (self.rng.random() + np.arange(n)) / n)
        self.particles = self.particles[idx]
        self.weights = np.full(n, 1.0 / n)


def _loc_timing(counts, repeats, seed):
    import numpy as np

    from navigation.localization import ParticleFilter, ParticleFilterParams, beam_weights
    from sim.assets import default_world_path
    from sim.simulator import Simulation
    from sim.world import load_world

    world = load_world(default_world_path())
    with Simulation(world, seed=seed, noise="default") as sim:
        sim.step(0.3)
        scan = sim.robot.read_scans()[-1]
        true = sim.truth.robot_pose()
    kw = _scan_kwargs(scan)
    rows = []
    for n in counts:
        prm = ParticleFilterParams(min_particles=n, max_particles=n)
        pf = ParticleFilter(world.grid, np.random.default_rng(seed), prm, range_max=scan.range_max)
        pf.initialise(true, sigma_xy=0.1, sigma_yaw=math.radians(5), n=n)
        p0, w0 = pf.particles.copy(), pf.weights.copy()
        base = BaselineParticleUpdate(pf, p0, w0)
        pf.update(scan.ranges, scan.angles, force=True, **kw)  # compiles; first-update bookkeeping
        pf.particles, pf.weights = p0.copy(), w0.copy()
        times, btimes = [], []
        for _ in range(repeats):
            t = time.perf_counter()
            pf.update(scan.ranges, scan.angles, force=True, **kw)
            times.append(time.perf_counter() - t)
            t = time.perf_counter()
            base.update(scan.ranges, scan.angles, **kw)
            btimes.append(time.perf_counter() - t)
        beams = int(np.count_nonzero(np.isfinite(scan.ranges[::max(1, math.ceil(len(scan.ranges) / prm.max_beams))])))
        # the baseline scores the same model: compare log-likelihoods on one particle set
        r = np.asarray(scan.ranges)[::max(1, math.ceil(len(scan.ranges) / prm.max_beams))]
        a = np.asarray(scan.angles)[::max(1, math.ceil(len(scan.angles) / prm.max_beams))]
        ok = np.isfinite(r) & (r < scan.range_max) & (r > scan.range_min)
        base.particles = pf.particles.copy()
        ref = base.loglik(r[ok], a[ok], scan.mount_xy)
        ours = beam_weights(pf.particles[:, 0].copy(), pf.particles[:, 1].copy(), pf.particles[:, 2].copy(),
                        np.ascontiguousarray(r[ok]), np.ascontiguousarray(a[ok]), float(scan.mount_xy[0]),
                        float(scan.mount_xy[1]), world.grid.origin[0], world.grid.origin[1],
                        math.cos(world.grid.origin[2]), math.sin(world.grid.origin[2]), pf.field.resolution,
                        pf.field.p.shape[0], pf.field.p.shape[1], pf.field.p, pf.field.outside)
        rows.append({"particles": n, "beams": int(ok.sum()), "beams_in_scan": len(scan.ranges),
                     "update_ms": statistics.median(times) * 1e3, "baseline_ms": statistics.median(btimes) * 1e3,
                     "speedup": statistics.median(btimes) / statistics.median(times),
                     "loglik_max_abs_diff": float(np.max(np.abs(ours - ref))), "updates": repeats})
        del beams
    return rows


def _spin(world, guess, seed):
    """The localization spin of tests/navigation/test_localization.py::run_spin; returns (cm, deg)."""
    import numpy as np

    from navigation.localization import ParticleFilter
    from sim.simulator import Simulation

    with Simulation(world, seed=seed, noise="default") as sim:
        r = sim.robot
        pf = ParticleFilter(world.grid, np.random.default_rng(seed))
        pf.initialise(guess)
        r.cmd_vel(0.0, 0.8)
        while sim.time < 2 * math.pi / 0.8 + 0.5:
            sim.step(0.1)
            pf.predict(r.read_odometry()[-1].pose)
            for s in r.read_scans():
                pf.update(s.ranges, s.angles, **_scan_kwargs(s))
        r.cmd_vel(0.0, 0.0)
        sim.step(0.5)
        pf.predict(r.read_odometry()[-1].pose)
        for _ in range(3):
            sim.step(0.1)
            s = r.read_scans()[-1]
            pf.update(s.ranges, s.angles, force=True, **_scan_kwargs(s))
        est, true = pf.estimate(), sim.truth.robot_pose()
    return (100 * math.hypot(est[0] - true[0], est[1] - true[1]),
            abs(math.degrees(wrap_angle(est[2] - true[2]))))


def _loc_spins(seeds, workdir):
    from sim.generator import generate_world
    from sim.world import load_world

    out = []
    for seed in seeds:
        world = load_world(generate_world(seed, workdir / f"world-{seed}"))
        x, y, yaw = world.start
        ang = 2.0 * seed  # the offset's direction varies with the seed
        guess = (x + 0.5 * math.cos(ang), y + 0.5 * math.sin(ang), yaw + math.radians(20))
        cm, deg = _spin(world, guess, seed)
        out.append({"seed": seed, "err_cm": cm, "err_deg": deg})
    return out


def _loc_drive(distance_m, workdir, seed=5):
    """Circles of radius 0.7 m in a 4 x 3 m box with the default odometry drift."""
    import numpy as np

    from navigation.localization import ParticleFilter
    from sim.simulator import Simulation

    world = _load_doc(_box_world_doc(), workdir / "box")
    with Simulation(world, seed=seed, noise="default") as sim:
        r = sim.robot
        pf = ParticleFilter(world.grid, np.random.default_rng(seed))
        pf.initialise((1.25, 0.75, 0.05), sigma_xy=0.1, sigma_yaw=0.1)
        worst = worst_deg = 0.0
        errs = []
        r.cmd_vel(0.5, 0.5 / 0.7)
        first = None
        o = None
        while sim.truth.distance < distance_m:
            sim.step(0.1)
            o = r.read_odometry()[-1]
            pf.predict(o.pose)
            for s in r.read_scans():
                pf.update(s.ranges, s.angles, **_scan_kwargs(s))
            if sim.time > 3.0:  # after the first few updates
                est, true = pf.estimate(), sim.truth.robot_pose()
                e = math.hypot(est[0] - true[0], est[1] - true[1])
                errs.append(e)
                worst = max(worst, e)
                worst_deg = max(worst_deg, abs(math.degrees(wrap_angle(est[2] - true[2]))))
                if first is None:
                    first = (true, o.pose)
        true = sim.truth.robot_pose()
        t0, o0 = first
        c, s_ = math.cos(t0[2] - o0[2]), math.sin(t0[2] - o0[2])
        ox = t0[0] + c * (o.pose[0] - o0[0]) - s_ * (o.pose[1] - o0[1])
        oy = t0[1] + s_ * (o.pose[0] - o0[0]) + c * (o.pose[1] - o0[1])
        return {"distance_m": sim.truth.distance, "worst_err_cm": 100 * worst, "worst_err_deg": worst_deg,
                "median_err_cm": 100 * statistics.median(errs), "odometry_err_cm": 100 * math.hypot(ox - true[0], oy - true[1]),
                "contacts": sim.truth.contacts}


def _verdict_lines(figures, targets):
    lines = []
    for key, (op, bound) in targets.items():
        v = figures.get(key)
        if v is None:
            lines.append(f"  {key:<24} {op} {bound:g}: not measured")
            continue
        ok = v <= bound if op == "<=" else v >= bound
        lines.append(f"  {key:<24} {op} {bound:g}: {v:.2f}  {'PASS' if ok else 'FAIL'}")
    return lines


def cmd_bench_localization(args) -> int:
    import tempfile

    if args.updates < 50:
        raise InputError(f"--updates {args.updates}: expected at least 50 (the bench reports medians)")
    if args.worlds < 0:
        raise InputError(f"--worlds {args.worlds}: expected an integer >= 0")
    if not (math.isfinite(args.distance) and args.distance > 0):
        raise InputError(f"--distance {args.distance:g}: expected a number of metres > 0")
    timing = _loc_timing((500, 2000, 5000), args.updates, seed=0)
    with tempfile.TemporaryDirectory(prefix="bench-loc-") as tmp:
        spins = _loc_spins(range(1, args.worlds + 1), Path(tmp)) if args.worlds > 0 else []
        drive = _loc_drive(args.distance, Path(tmp))
    figures = {"drive_worst_err_cm": drive["worst_err_cm"]}
    for row in timing:
        figures[f"update_ms_{row['particles']}"] = row["update_ms"]
    if spins:
        figures["spin_median_err_cm"] = statistics.median(s["err_cm"] for s in spins)
        figures["spin_median_err_deg"] = statistics.median(s["err_deg"] for s in spins)
    if args.json:
        print(json.dumps({"timing": timing, "spin": spins, "drive": drive, "figures": figures}, indent=2))
        return EXIT_OK
    print(f"particle filter update on a real scan (default world), median of {args.updates} updates:")
    print(f"  {'particles':>9} {'beams':>5}  {'ours ms':>8}  {'BASELINE numpy ms':>17}  {'speedup':>7}  loglik |diff|")
    for r in timing:
        print(f"  {r['particles']:>9} {r['beams']:>5}  {r['update_ms']:8.2f}  {r['baseline_ms']:17.2f}  "
              f"{r['speedup']:6.1f}x  {r['loglik_max_abs_diff']:.1e}")
    if spins:
        print("localization spin (2 pi at 0.8 rad/s, then 3 forced updates) from a guess 0.5 m and 20 deg off:")
        print("  " + "  ".join(f"s{s['seed']}: {s['err_cm']:.1f} cm {s['err_deg']:.2f} deg" for s in spins))
        print(f"  median over {len(spins)} generated worlds: {figures['spin_median_err_cm']:.2f} cm, "
              f"{figures['spin_median_err_deg']:.2f} deg; worst {max(s['err_cm'] for s in spins):.2f} cm, "
              f"{max(s['err_deg'] for s in spins):.2f} deg")
    print(f"driving {drive['distance_m']:.1f} m in circles (box world, default odometry drift): worst error "
          f"{drive['worst_err_cm']:.2f} cm / {drive['worst_err_deg']:.2f} deg, median {drive['median_err_cm']:.2f} cm; "
          f"odometry alone {drive['odometry_err_cm']:.1f} cm off at the end; contacts {drive['contacts']}")
    print("targets:")
    print("\n".join(_verdict_lines(figures, LOC_TARGETS)))
    return EXIT_OK


# ============================================================================ exploration
#
# ``mission bench exploration``: our wall-coverage tour beside the original (Harris/Delaunay)
# method on generated worlds; coverage by the independent check ``tour_coverage`` (camera FOV).

EXP_TARGET = 0.98  # ours, on every world


def _exploration_world(seed, workdir):
    import numpy as np

    from navigation.exploration import ExplorationParams, coverage_points, original_points, tour_coverage
    from sim.generator import generate_world
    from sim.world import load_world

    world = load_world(generate_world(seed, workdir / f"world-{seed}"))
    start = tuple(world.start[:2])
    row = {"seed": seed}
    params = ExplorationParams()
    for name, fn in (("ours", coverage_points), ("original", original_points)):
        t = time.perf_counter()
        tour = fn(world.grid, start, params)
        dt = time.perf_counter() - t
        poses = np.array([(q.x, q.y, h) for q in tour.points for h in q.headings]).reshape(-1, 3)
        cov = tour_coverage(world.grid, poses, params, start=start) if len(poses) else 0.0
        row[name] = {"points": len(tour.points), "looks": len(poses), "length_m": tour.length,
                     "coverage": cov, "time_s": dt, "wall_cells": tour.wall_cells}
        if name == "ours":
            row["seeable_share"] = tour.extra.get("seeable", tour.wall_cells) / max(tour.wall_cells, 1)
    return row


def cmd_bench_exploration(args) -> int:
    import tempfile

    if args.worlds < 1:
        raise InputError(f"--worlds {args.worlds}: expected at least 1")
    with tempfile.TemporaryDirectory(prefix="bench-exp-") as tmp:
        rows = [_exploration_world(seed, Path(tmp)) for seed in range(1, args.worlds + 1)]
    worst = min(r["ours"]["coverage"] for r in rows)
    summary = {
        "ours_min_coverage": worst,
        "ours_all_meet_target": all(r["ours"]["coverage"] >= EXP_TARGET for r in rows),
        "ours_total_length_m": sum(r["ours"]["length_m"] for r in rows),
        "original_total_length_m": sum(r["original"]["length_m"] for r in rows),
        "original_min_coverage": min(r["original"]["coverage"] for r in rows),
    }
    if args.json:
        print(json.dumps({"worlds": rows, "summary": summary, "target": EXP_TARGET}, indent=2))
        return EXIT_OK
    print("exploration tours on generated worlds; coverage = tour_coverage (seeable wall cells seen from "
          "<= 2.5 m within the camera FOV)")
    print(f"  {'seed':>4} | {'ours: pts':>9} {'looks':>5} {'tour m':>7} {'cover':>7} | "
          f"{'original: pts':>13} {'looks':>5} {'tour m':>7} {'cover':>7} | seeable/all walls")
    for r in rows:
        o, g = r["ours"], r["original"]
        print(f"  {r['seed']:>4} | {o['points']:>9} {o['looks']:>5} {o['length_m']:>7.1f} {100 * o['coverage']:>6.1f}% | "
              f"{g['points']:>13} {g['looks']:>5} {g['length_m']:>7.1f} {100 * g['coverage']:>6.1f}% | "
              f"{100 * r['seeable_share']:.1f}%")
    print(f"  total tour length: ours {summary['ours_total_length_m']:.1f} m, original "
          f"{summary['original_total_length_m']:.1f} m; least coverage: ours {100 * worst:.1f}%, original "
          f"{100 * summary['original_min_coverage']:.1f}%")
    print("targets:")
    print(f"  ours coverage >= {100 * EXP_TARGET:g}% on every world: least {100 * worst:.2f}%  "
          f"{'PASS' if summary['ours_all_meet_target'] else 'FAIL'}")
    return EXIT_OK


# ============================================================================ lattice goals
#
# ``mission bench lattice-goals``: in the simulator, fine approaches to poses beside walls as the
# ring pick needs them (0.40-0.42 m from a wall surface, the right side to the wall): lattice
# plan on the inflated map, pure pursuit along it, then the final-pose controller within 0.25 m
# (as behaviours/motion.py's Approach does in fine mode), all on the particle filter's estimate;
# scored by the TRUE final pose and the wall contacts.

LG_XY_CM, LG_YAW_DEG, LG_RATE = 2.0, 2.0, 0.95


def _square_distances(grid, occ_rc, x, y):
    """Exact distances (m) from (x, y) to the squares of the occupied cells ``occ_rc`` (k, 2),
    and the nearest points on them."""
    import numpy as np

    cx, cy = grid.cell_to_world(occ_rc[:, 0], occ_rc[:, 1])
    h = grid.resolution / 2
    qx = np.clip(x, cx - h, cx + h)
    qy = np.clip(y, cy - h, cy + h)
    return np.hypot(x - qx, y - qy), qx, qy


def lattice_goal_tasks(world, n, rng, *, dmin=0.40, dmax=0.42, start_min=1.0, start_max=3.0,
                       obstacle_margin=0.7, max_tries=20000):
    """``n`` (start, goal) pairs: goals 0.40-0.42 m from the nearest wall surface, facing along
    the wall with it on the right; starts 1-3 m away with random headings; each pair has a lattice
    plan. Returns ``(tasks, planning_grid)``: the planning grid has the cylinders marked."""
    import numpy as np
    from scipy import ndimage

    from navigation.costmap import inflate
    from navigation.errors import PlanningError
    from navigation.grid import OCCUPIED, OccupancyGrid
    from navigation.lattice import LatticePlanner

    g = world.grid
    data = g.data.copy()
    rr, cc = np.mgrid[0:g.rows, 0:g.cols]
    wx, wy = g.cell_to_world(rr, cc)
    for cy_ in world.cylinders:  # the wells are not in the static map; the mission marks them
        data[np.hypot(wx - cy_.at[0], wy - cy_.at[1]) <= cy_.radius + g.resolution] = OCCUPIED
    pgrid = OccupancyGrid(data=data, resolution=g.resolution, origin=g.origin)
    cm = inflate(pgrid)
    planner = LatticePlanner(cm)
    occ = np.argwhere(g.occupied)
    wall_d = ndimage.distance_transform_edt(~g.occupied, sampling=g.resolution)
    near_obj = np.zeros(g.shape, dtype=bool)
    for cy_ in world.cylinders:
        near_obj |= np.hypot(wx - cy_.at[0], wy - cy_.at[1]) < obstacle_margin
    band = np.argwhere((wall_d > dmin - 0.05) & (wall_d < dmax + 0.08) & g.free & ~near_obj)
    starts = np.argwhere((cm.distance >= 0.35) & g.free & ~near_obj)
    tasks = []
    tries = 0
    while len(tasks) < n and tries < max_tries:
        tries += 1
        r, c = band[rng.integers(len(band))]
        px, py = g.cell_to_world(r, c)
        px, py = float(px + rng.uniform(-0.5, 0.5) * g.resolution), float(py + rng.uniform(-0.5, 0.5) * g.resolution)
        sel = occ[np.hypot(*(np.array(g.cell_to_world(occ[:, 0], occ[:, 1])) - np.array([[px], [py]]))) < 1.0]
        if len(sel) == 0:
            continue
        d, qx, qy = _square_distances(g, sel, px, py)
        k = int(np.argmin(d))
        nx_, ny_ = (px - qx[k]) / d[k], (py - qy[k]) / d[k]
        target = float(rng.uniform(dmin, dmax))
        gx, gy = float(qx[k] + nx_ * target), float(qy[k] + ny_ * target)
        d2, _, _ = _square_distances(g, sel, gx, gy)
        if not (dmin - 1e-6 <= d2.min() <= dmax + 1e-6):
            continue
        goal = (gx, gy, math.atan2(ny_, nx_) - math.pi / 2)  # the wall on the right
        goal = (gx, gy, wrap_angle(goal[2]))
        gr, gc = g.world_to_cell(gx, gy)
        if near_obj[gr, gc]:
            continue
        for _ in range(50):
            sr, sc = starts[rng.integers(len(starts))]
            sx, sy = g.cell_to_world(sr, sc)
            if start_min <= math.hypot(sx - gx, sy - gy) <= start_max:
                break
        else:
            continue
        start = (float(sx), float(sy), float(rng.uniform(-math.pi, math.pi)))
        try:
            path = planner.plan(start, goal)
        except PlanningError:
            continue
        tasks.append({"start": start, "goal": goal, "wall_distance": float(d2.min()), "path": path})
    return tasks, pgrid, cm


def run_lattice_goal(world, cm, task, seed, *, budget_s=90.0, fine_switch=0.25, feed_period=0.1):
    """One trial: returns the true final errors, the filter's error there, contacts and time."""
    import dataclasses

    import numpy as np

    from navigation.follower import FinalPose, PurePursuit, PurePursuitParams, Status
    from navigation.localization import ParticleFilter
    from sim.simulator import Simulation

    start, goal = task["start"], task["goal"]
    g = cm.grid

    def clearance(x, y):
        r, c = g.world_to_cell(x, y)
        return float(cm.distance[r, c]) if g.in_bounds(r, c) else 0.0

    poses = np.array(task["path"].poses, dtype=float)
    poses[-1, 2] = goal[2]
    ctrl = PurePursuit(poses, PurePursuitParams(goal_xy_tolerance=0.10, goal_yaw_tolerance=math.radians(8),
                                                use_goal_heading=True), clearance=clearance)
    stage = "follow"
    with Simulation(dataclasses.replace(world, start=start), seed=seed, noise="default") as sim:
        r = sim.robot
        pf = ParticleFilter(world.grid, np.random.default_rng(seed))
        pf.initialise(start, sigma_xy=0.02, sigma_yaw=math.radians(2))
        pf.predict(r.read_odometry()[-1].pose)
        done = False
        while sim.time < budget_s:
            sim.step(feed_period)
            pf.predict(r.read_odometry()[-1].pose)
            for s in r.read_scans():
                pf.update(s.ranges, s.angles, **_scan_kwargs(s))
            est = pf.estimate()
            if stage == "follow" and math.hypot(est[0] - goal[0], est[1] - goal[1]) <= fine_switch:
                ctrl, stage = FinalPose(goal), "final"
            cmd = ctrl.step(est, sim.time)
            if cmd.status is Status.SUCCEEDED:
                if stage == "follow":
                    ctrl, stage = FinalPose(goal), "final"
                    continue
                done = True
                break
            r.cmd_vel(cmd.v, cmd.omega)
        r.cmd_vel(0.0, 0.0)
        t_done = sim.time
        sim.step(0.3)
        true = sim.truth.robot_pose()
        est = pf.estimate()
        contacts = sim.truth.contacts
    return {"succeeded": done, "time_s": t_done,
            "err_cm": 100 * math.hypot(true[0] - goal[0], true[1] - goal[1]),
            "err_deg": abs(math.degrees(wrap_angle(true[2] - goal[2]))),
            "est_err_cm": 100 * math.hypot(est[0] - true[0], est[1] - true[1]),
            "est_err_deg": abs(math.degrees(wrap_angle(est[2] - true[2]))),
            "ctrl_err_cm": 100 * math.hypot(est[0] - goal[0], est[1] - goal[1]),
            "ctrl_err_deg": abs(math.degrees(wrap_angle(est[2] - goal[2]))),
            "contacts": contacts}


def cmd_bench_lattice_goals(args) -> int:
    import numpy as np

    from sim.assets import default_world_path
    from sim.world import load_world

    if args.trials < 1:
        raise InputError(f"--trials {args.trials}: expected at least 1")
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    world = load_world(resolve_world_path(args.world) if args.world is not None else default_world_path())
    tasks, _pgrid, cm = lattice_goal_tasks(world, args.trials, np.random.default_rng(args.seed))
    if len(tasks) < args.trials:
        print(f"only {len(tasks)} of {args.trials} lattice goal tasks found")
    rows = []
    for i, task in enumerate(tasks):
        res = run_lattice_goal(world, cm, task, seed=args.seed * 1000 + i)
        res.update(trial=i, start=list(task["start"]), goal=list(task["goal"]), wall_distance=task["wall_distance"])
        res["ok"] = bool(res["err_cm"] <= LG_XY_CM and res["err_deg"] <= LG_YAW_DEG and res["contacts"] == 0)
        rows.append(res)
        if not args.json:
            print(f"  {i:>3}: {'ok  ' if res['ok'] else 'MISS'} true error {res['err_cm']:5.2f} cm {res['err_deg']:5.2f} deg"
                  f" | filter error {res['est_err_cm']:5.2f} cm {res['est_err_deg']:5.2f} deg"
                  f" | on estimate {res['ctrl_err_cm']:5.2f} cm {res['ctrl_err_deg']:5.2f} deg"
                  f" | {res['time_s']:5.1f} s{'' if res['succeeded'] else ' (budget)'} contacts {res['contacts']}")
    n = len(rows)
    rate = sum(r["ok"] for r in rows) / n if n else 0.0
    summary = {"trials": n, "success_rate": rate, "contacts": sum(r["contacts"] for r in rows),
               "median_err_cm": statistics.median(r["err_cm"] for r in rows) if n else None,
               "median_err_deg": statistics.median(r["err_deg"] for r in rows) if n else None,
               "median_filter_err_cm": statistics.median(r["est_err_cm"] for r in rows) if n else None,
               "max_err_cm": max(r["err_cm"] for r in rows) if n else None,
               "max_err_deg": max(r["err_deg"] for r in rows) if n else None}
    if args.json:
        print(json.dumps({"world": world.path, "trials": rows, "summary": summary}, indent=2))
        return EXIT_OK
    print(f"lattice goals beside walls ({world.name}): {n} trials, poses {0.40:.2f}-{0.42:.2f} m from a wall, "
          f"starts 1-3 m away; control on the particle filter's estimate")
    print(f"  within {LG_XY_CM:g} cm and {LG_YAW_DEG:g} deg with no contact: {sum(r['ok'] for r in rows)}/{n} "
          f"({100 * rate:.0f}%); contacts {summary['contacts']}")
    print(f"  true error median {summary['median_err_cm']:.2f} cm {summary['median_err_deg']:.2f} deg, worst "
          f"{summary['max_err_cm']:.2f} cm {summary['max_err_deg']:.2f} deg; filter error median "
          f"{summary['median_filter_err_cm']:.2f} cm")
    print("targets:")
    print(f"  success rate >= {100 * LG_RATE:g}%: {100 * rate:.0f}%  {'PASS' if rate >= LG_RATE else 'FAIL'}")
    print(f"  wall contacts == 0: {summary['contacts']}  {'PASS' if summary['contacts'] == 0 else 'FAIL'}")
    return EXIT_OK


# ============================================================================ perception
#
# ``mission bench perception``: per-frame cost of each detector on rendered scenes at 320x240
# and 640x480 (the harness's viewing poses of every face, ring, well and poster in the default
# world and a generated one), and, on the same voxelized clouds of the frames that look at a
# well, our cylinder fit (plane removal + circle RANSAC) beside a BASELINE: pyransac3d's
# ``Plane().fit`` to remove planes and ``Cylinder().fit``, 1,000 iterations each, with the centre
# error of both against the true well.

PERC_TARGETS = {  # figure -> (comparison, bound)
    "all_detectors_ms_320x240": ("<=", 15.0),
    "cylinder_fit_speedup_320x240": (">=", 100.0),
}
PERC_RESOLUTIONS = ((320, 240), (640, 480))


def perception_frames(world, width, height, *, seed=0):
    """Rendered RGB-D frames (default noise) at the perceive harness's viewing poses, with the
    true base pose and, for views of a well, the well's true centre in the base frame."""
    from mission.commands.perceive import PerceiveParams, viewing_poses, world_targets
    from sim.config import CameraConfig, RobotConfig, SimConfig
    from sim.simulator import Simulation

    cfg = SimConfig(robot=RobotConfig(camera=CameraConfig(width=width, height=height)))
    frames = []
    with Simulation(world, seed=seed, noise="default", config=cfg) as sim:
        r = sim.robot
        info, grid, gallery = r.camera_info(), r.static_map(), r.gallery()
        for v in viewing_poses(world, world_targets(sim), PerceiveParams(), mount_x=info.mount_xyz[0]):
            sim.place_robot(v["pose"])
            r.set_camera_rate(5.0)
            sim.step(0.25)
            r.set_camera_rate(0.0)
            ims = r.read_images()
            rgb = next(i for i in ims if i.data.ndim == 3)
            depth = next(i for i in ims if i.data.ndim == 2)
            x, y, yaw = sim.truth.robot_pose()
            well = None
            if v["kind"] == "cylinder":
                dx, dy = v["position"][0] - x, v["position"][1] - y
                well = (math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy)
            frames.append({"rgb": rgb.data, "depth": depth.data, "pose": (x, y, yaw), "kind": v["kind"], "well": well})
    return frames, info, grid, gallery


def baseline_pyransac3d_cylinder(points, *, plane_threshold=0.03, min_plane_inliers=300, max_planes=5,
                                 floor_cut=0.03, threshold=0.012, iterations=1000):
    """BASELINE: pyransac3d plane removal (``Plane().fit``) then ``Cylinder().fit`` on what is
    left above the floor; returns the axis point at mid-height (x, y) in the cloud's frame, or
    None. pyransac3d draws from Python's global ``random`` (the caller seeds it)."""
    import numpy as np
    import pyransac3d as pyrsc

    pts = np.asarray(points, dtype=float)
    keep = np.ones(len(pts), dtype=bool)
    for _ in range(max_planes):
        idx = np.flatnonzero(keep)
        if len(idx) < min_plane_inliers:
            break
        _eq, inl = pyrsc.Plane().fit(pts[idx], thresh=plane_threshold, minPoints=min_plane_inliers,
                                     maxIteration=iterations)
        if len(inl) < min_plane_inliers:
            break
        keep[idx[np.asarray(inl, dtype=int)]] = False
    rest = pts[keep & (pts[:, 2] > floor_cut)]
    if len(rest) < 3:
        return None
    try:
        centre, axis, _radius, inl = pyrsc.Cylinder().fit(rest, thresh=threshold, maxIteration=iterations)
    except (ValueError, ZeroDivisionError, FloatingPointError, IndexError):
        return None
    if len(inl) == 0 or not np.all(np.isfinite(centre)) or not np.all(np.isfinite(axis)):
        return None
    centre, axis = np.asarray(centre, dtype=float).ravel(), np.asarray(axis, dtype=float).ravel()
    if abs(axis[2]) < 1e-6:
        return (float(centre[0]), float(centre[1]))
    t = (0.2 - centre[2]) / axis[2]  # the axis at mid-height of a 0.4 m well
    return (float(centre[0] + t * axis[0]), float(centre[1] + t * axis[1]))


def bench_perception_resolution(frames, info, grid, gallery, *, baseline_frames, iterations, seed):
    import random

    import numpy as np

    from perception.cylinders import CylinderDetector
    from perception.faces import FaceDetector
    from perception.rings import RingDetector

    dets = {"face": FaceDetector(info, grid, gallery), "ring": RingDetector(info, grid),
            "cylinder": CylinderDetector(info, grid)}
    for d in dets.values():  # warm-up (caches, cascade load)
        d.detect(frames[0]["rgb"], frames[0]["depth"], frames[0]["pose"])
    times = {k: [] for k in dets}
    for f in frames:
        for k, d in dets.items():
            t = time.perf_counter()
            d.detect(f["rgb"], f["depth"], f["pose"])
            times[k].append(time.perf_counter() - t)
    per_frame = [sum(times[k][i] for k in dets) for i in range(len(frames))]
    out = {"width": info.width, "height": info.height, "frames": len(frames)}
    for k in dets:
        out[f"{k}_ms"] = 1e3 * statistics.median(times[k])
    out["all_ms"] = 1e3 * statistics.median(per_frame)

    cyl = dets["cylinder"]
    well_frames = [f for f in frames if f["well"] is not None][:baseline_frames]
    random.seed(seed)
    ours_t, base_t, ours_e, base_e = [], [], [], []
    ours_miss = base_miss = 0
    for f in well_frames:
        pts, _pix = cyl.point_cloud(f["depth"])
        truth = np.asarray(f["well"])
        t = time.perf_counter()
        wells = cyl.fit(pts)
        ours_t.append(time.perf_counter() - t)
        errs = [float(np.hypot(*(np.asarray(w["centre"]) - truth))) for w in wells]
        if errs:  # the fitted well nearest the true one
            ours_e.append(min(errs))
        else:
            ours_miss += 1
        t = time.perf_counter()
        c = baseline_pyransac3d_cylinder(pts, iterations=iterations)
        base_t.append(time.perf_counter() - t)
        if c is not None:
            base_e.append(float(np.hypot(c[0] - truth[0], c[1] - truth[1])))
        else:
            base_miss += 1
    if well_frames:
        out.update(
            cylinder_clouds=len(well_frames), cloud_points_median=int(statistics.median(
                len(cyl.point_cloud(f["depth"])[0]) for f in well_frames)),
            cylinder_fit_ms=1e3 * statistics.median(ours_t), baseline_fit_ms=1e3 * statistics.median(base_t),
            cylinder_fit_speedup=statistics.median(base_t) / statistics.median(ours_t),
            cylinder_err_median_cm=100 * statistics.median(ours_e) if ours_e else None,
            cylinder_err_p90_cm=100 * float(np.percentile(ours_e, 90)) if ours_e else None,
            cylinder_misses=ours_miss,
            baseline_err_median_cm=100 * statistics.median(base_e) if base_e else None,
            baseline_err_p90_cm=100 * float(np.percentile(base_e, 90)) if base_e else None,
            baseline_misses=base_miss,
            cylinder_within_5cm=sum(e <= 0.05 for e in ours_e), baseline_within_5cm=sum(e <= 0.05 for e in base_e))
    return out


def cmd_bench_perception(args) -> int:
    import tempfile

    from sim.assets import default_world_path
    from sim.generator import generate_world
    from sim.world import load_world

    if args.min_frames < 50:
        raise InputError(f"--min-frames {args.min_frames}: expected at least 50 (the bench reports medians)")
    if args.iterations < 1:
        raise InputError(f"--iterations {args.iterations}: expected at least 1")
    if args.baseline_frames < 1:
        raise InputError(f"--baseline-frames {args.baseline_frames}: expected at least 1")
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    try:
        import pyransac3d  # noqa: F401
    except ImportError:
        raise InputError("the BASELINE needs pyransac3d: pip install -e '.[test]' (or pip install pyransac3d)") from None
    results = []
    with tempfile.TemporaryDirectory(prefix="bench-perc-") as tmp:
        worlds = [load_world(default_world_path())]
        seed = 1
        for (w, h) in PERC_RESOLUTIONS:
            frames, info, grid, gallery = [], None, None, None
            k = 0
            while True:
                if k >= len(worlds):
                    worlds.append(load_world(generate_world(seed, Path(tmp) / f"world-{seed}")))
                    seed += 1
                fr, info_k, grid_k, gallery_k = perception_frames(worlds[k], w, h)
                if info is None:
                    info, grid, gallery = info_k, grid_k, gallery_k
                # detectors are built for one map and gallery: frames of other worlds only time them
                frames += [dict(f, pose=f["pose"]) for f in fr] if k == 0 else fr
                k += 1
                if len(frames) >= args.min_frames:
                    break
            r = bench_perception_resolution(frames, info, grid, gallery, baseline_frames=args.baseline_frames,
                                            iterations=args.iterations, seed=args.seed)
            r["worlds"] = [wd.name for wd in worlds[:k]]
            results.append(r)
            if not args.json:
                _print_perception(r, args.iterations)
    figures = {}
    for r in results:
        tag = f"{r['width']}x{r['height']}"
        figures[f"all_detectors_ms_{tag}"] = r["all_ms"]
        if "cylinder_fit_speedup" in r:
            figures[f"cylinder_fit_speedup_{tag}"] = r["cylinder_fit_speedup"]
    r0 = results[0]
    err_ok = (r0.get("cylinder_err_median_cm") is not None and
              (r0.get("baseline_err_median_cm") is None or r0["cylinder_err_median_cm"] <= r0["baseline_err_median_cm"])
              and r0.get("cylinder_within_5cm", 0) >= r0.get("baseline_within_5cm", 0))
    if args.json:
        print(json.dumps({"results": results, "figures": figures, "cylinder_error_no_worse_than_baseline": err_ok},
                         indent=2))
        return EXIT_OK
    print("targets:")
    print("\n".join(_verdict_lines(figures, PERC_TARGETS)))
    print(f"  {'cylinder centre error <= BASELINE (320x240)':<24}: ours {r0.get('cylinder_err_median_cm') or float('nan'):.2f} cm "
          f"median, BASELINE {r0.get('baseline_err_median_cm') or float('nan'):.2f} cm  {'PASS' if err_ok else 'FAIL'}")
    return EXIT_OK


def _print_perception(r, iterations) -> None:
    print(f"{r['width']}x{r['height']}: {r['frames']} rendered frames ({', '.join(r['worlds'])}), median ms per frame:")
    print(f"  faces {r['face_ms']:7.2f}   rings {r['ring_ms']:7.2f}   cylinders {r['cylinder_ms']:7.2f}   "
          f"all together {r['all_ms']:7.2f}")
    if "cylinder_fit_ms" not in r:
        print("  no frame looks at a well: no cylinder fit comparison")
        return

    def cm(v):
        return "-" if v is None else f"{v:.2f}"

    print(f"  cylinder fit on {r['cylinder_clouds']} well clouds ({r['cloud_points_median']} voxels median), median:")
    print(f"    ours (plane RANSAC + circle RANSAC + Gauss-Newton)   {r['cylinder_fit_ms']:9.2f} ms  centre error "
          f"median {cm(r['cylinder_err_median_cm'])} cm, p90 {cm(r['cylinder_err_p90_cm'])} cm, within 5 cm "
          f"{r['cylinder_within_5cm']}, no fit {r['cylinder_misses']}")
    print(f"    BASELINE pyransac3d Plane+Cylinder, {iterations} iterations {r['baseline_fit_ms']:9.2f} ms  centre error "
          f"median {cm(r['baseline_err_median_cm'])} cm, p90 {cm(r['baseline_err_p90_cm'])} cm, within 5 cm "
          f"{r['baseline_within_5cm']}, no fit {r['baseline_misses']}")
    print(f"    ours {r['cylinder_fit_speedup']:.0f}x faster")
