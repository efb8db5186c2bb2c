"""``mission bench planners``: our lattice and grid planners beside baselines, same run.

Tasks: the S-maze (always) and turtlebot3_world and willow_garage from the shared maps directory
(``--maps DIR``; without it the first of ``shared/maps`` and ``../shared/maps`` under the current
directory, then ``../shared/maps`` beside a source checkout; skipped, with a line saying where it
looked, when there is none). For each: the median over ``--runs``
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

from mission.commands.common import EXIT_OK, InputError

#: where the shared maps are looked for without --maps, relative to the current directory
MAPS_RELATIVE = (Path("shared") / "maps", Path("..") / "shared" / "maps")


def default_maps_dirs() -> list[Path]:
    """Where to look for the shared maps without --maps: ``shared/maps`` and ``../shared/maps``
    under the current directory, then ``../shared/maps`` beside the source checkout this package
    runs from (none after ``pip install .``: the package then lives in site-packages)."""
    out = [Path.cwd() / p for p in MAPS_RELATIVE]
    checkout = Path(__file__).resolve().parents[2]  # <checkout>/mission/bench/planners.py
    if (checkout / "pyproject.toml").is_file():
        out.append(checkout.parent / "shared" / "maps")
    return out


def find_maps_dir(arg: str | None) -> tuple[Path | None, str]:
    """The shared maps directory and, when there is none, why (for the skip lines)."""
    if arg is not None:
        path = Path(arg)
        try:
            found = path.is_dir()
        except (OSError, ValueError):  # a name too long, a NUL
            found = False
        if not found:
            raise InputError(f"--maps {arg}: expected a directory of maps")
        return path, ""
    looked = default_maps_dirs()
    for path in looked:
        if path.is_dir():
            return path, ""
    return None, f"no shared maps directory (looked in {', '.join(str(p) for p in looked)}; give one with --maps DIR)"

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


def bench_task(name, grid, start, goal, *, runs, baseline_budget_s, nx_max_bins, step=None):
    """One task's figures; ``step(what)`` (optional) is called as each of its 3 stages ends."""
    step = step or (lambda what: None)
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
    step("lattice and grid A*")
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
    step("textbook baseline")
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
    step("networkx baseline")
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
    maps_dir, why = find_maps_dir(args.maps)  # --maps must exist; the default may be absent: skipped
    tasks = [("s_maze", s_maze(), *s_maze_task())]
    skipped = []
    for name, (start, goal) in MAP_TASKS.items():
        yaml_path = maps_dir / f"{name}.yaml" if maps_dir is not None else None
        if yaml_path is not None and yaml_path.exists():
            tasks.append((name, OccupancyGrid.from_map_server(yaml_path), start, goal))
        else:
            skipped.append(f"{name}: skipped ({why or f'{yaml_path} not found'})")
    from mission.logs import progress

    results = []
    with progress("planners", 3 * len(tasks)) as bar:
        for i, (name, grid, start, goal) in enumerate(tasks):
            bar.update(note=f"{name}: lattice and grid A*")
            r = bench_task(name, grid, start, goal, runs=args.runs, baseline_budget_s=args.baseline_budget,
                           nx_max_bins=args.nx_max_bins, step=lambda what: bar.advance(note=f"{name}: {what} done"))
            bar.update(completed=3 * (i + 1))  # a task that failed or skipped networkx: its stages are over
            results.append(r)
    if not args.json:  # after the bar: results go to stdout, the bar to stderr
        for r in results:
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


def add_parser(bsub) -> None:
    """Add ``mission bench planners`` to the ``mission bench`` subparsers."""
    p = bsub.add_parser("planners", help="lattice and grid planners beside textbook and networkx baselines",
                        description="S-maze, turtlebot3_world, willow_garage: median times, expansions, costs and "
                                    "ratios of our lattice A* and grid A* beside a pure-Python textbook lattice A* and "
                                    "networkx.astar_path on the same lattice, measured in the same run.")
    p.add_argument("--runs", type=int, default=5, help="runs per planner for the median (>= 5, default 5)")
    p.add_argument("--maps", default=None, help="directory of the shared maps (default: shared/maps or "
                                                "../shared/maps under the current directory, or beside a source "
                                                "checkout; maps missing there are skipped)")
    p.add_argument("--baseline-budget", type=float, default=120.0,
                   help="seconds the textbook baseline may run per task (default 120)")
    p.add_argument("--nx-max-bins", type=int, default=3_000_000,
                   help="largest lattice (traversable cells x headings) given to networkx (default 3000000)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_planners)
