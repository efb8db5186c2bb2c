"""``mission bench exploration``: our wall-coverage tour beside the original (Harris/Delaunay)
method on generated worlds; coverage by the independent check ``tour_coverage`` (camera FOV).

The original method spins at each of its points: ``ORIGINAL_HEADINGS`` looks, every 45 degrees,
so that the 60 degree camera sees all around (with 15 degrees of overlap); ours looks only where
its points' walls are.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from mission.commands.common import EXIT_OK, InputError

EXP_TARGET = 0.98  # ours, on every world
ORIGINAL_HEADINGS = 8  # looks per point of the original method: at least ceil(360 / 60) = 6


def exploration_world(seed, workdir):
    import numpy as np

    from navigation.exploration import ExplorationParams, coverage_points, original_points, tour_coverage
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
        row[name] = {"points": len(tour.points), "looks": len(poses), "length_m": tour.length,
                     "coverage": cov, "time_s": dt, "wall_cells": tour.wall_cells}
        if name == "ours":
            row["seeable_share"] = tour.extra.get("seeable", tour.wall_cells) / max(tour.wall_cells, 1)
    return row


def cmd_bench_exploration(args) -> int:
    import tempfile

    if args.worlds < 1:
        raise InputError(f"--worlds {args.worlds}: expected at least 1")
    from mission.logs import progress

    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-exp-") as tmp, progress("worlds", args.worlds) as bar:
        for seed in range(1, args.worlds + 1):
            rows.append(exploration_world(seed, Path(tmp)))
            bar.advance(note=f"seed {seed}")
    worst = min(r["ours"]["coverage"] for r in rows)
    summary = {
        "ours_min_coverage": worst,
        "ours_all_meet_target": all(r["ours"]["coverage"] >= EXP_TARGET for r in rows),
        "ours_total_length_m": sum(r["ours"]["length_m"] for r in rows),
        "original_total_length_m": sum(r["original"]["length_m"] for r in rows),
        "original_min_coverage": min(r["original"]["coverage"] for r in rows),
    }
    if args.json:
        print(json.dumps({"worlds": rows, "summary": summary, "target": EXP_TARGET,
                          "original_headings": ORIGINAL_HEADINGS}, indent=2))
        return EXIT_OK
    print("exploration tours on generated worlds; coverage = tour_coverage (seeable wall cells seen from "
          f"<= 2.5 m within the camera FOV); the original spins, {ORIGINAL_HEADINGS} looks per point")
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


def add_parser(bsub) -> None:
    """Add ``mission bench exploration`` to the ``mission bench`` subparsers."""
    p = bsub.add_parser("exploration", help="our coverage tour beside the original method on generated worlds",
                        description="Points, tour length and wall coverage (tour_coverage with the camera FOV) of "
                                    "our coverage tour and the original Harris/Delaunay method, side by side.")
    p.add_argument("--worlds", type=int, default=10, help="generated worlds, seeds 1..N (default 10)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_exploration)
