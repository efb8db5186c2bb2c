"""``mission eval --matrix``: the fault matrix, and the ``--faults`` argument of run and eval.

Cells: ``nominal`` (no faults), each fault alone at moderate intensity (0.5), and the presets
``mild``, ``moderate`` and ``severe``. Every cell runs the mission on the generated world of every
seed; per cell: missions, successes, the success rate with a Wilson 95 % interval, failure
reasons, hangs (runs the run loop had to stop), crashes, the median extra simulated time against
the nominal run of the same seed (seeds where both succeeded), recoveries fired by kind and
injections by fault.
"""

from __future__ import annotations

import json
import math
import statistics
import tempfile
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path


def reason_head(reason) -> str:
    """A failure reason without its bracketed details ('time budget exceeded (courting ...)'),
    for counting reasons across missions."""
    return str(reason).split(" (")[0]

EXIT_OK, EXIT_FAILURE = 0, 1
MODERATE = 0.5  # a single fault's intensity in its own cell
Z95 = 1.959963984540054


def parse_faults_arg(text: str, option: str = "--faults"):
    """The ``--faults SPEC`` argument as a ``FaultPlan``; a bad spec is an ``InputError``
    (one line: ``--faults SPEC: what is wrong``)."""
    from mission.commands.common import InputError
    from sim.faults import FaultSpecError, parse_faults

    try:
        return parse_faults(text)
    except FaultSpecError as exc:
        raise InputError(f"{option} {text}: {exc}") from None


def matrix_cells() -> dict[str, str]:
    """Cell name -> fault spec, in table order."""
    from sim.faults import FAULT_NAMES

    cells = {"nominal": "none"}
    cells.update({name: f"{name}={MODERATE:g}" for name in FAULT_NAMES})
    cells.update({p: p for p in ("mild", "moderate", "severe")})
    return cells


def parse_cells(text: str | None) -> dict[str, str]:
    """``--cells a,b,c`` (None: all cells). The nominal cell is always run: extra time is measured
    against it."""
    from mission.commands.common import InputError

    cells = matrix_cells()
    if text is None:
        return cells
    names = [c.strip() for c in text.split(",")]
    if not all(names):
        raise InputError(f"--cells {text}: expected a comma list of cell names without empty items")
    bad = [n for n in names if n not in cells]
    if bad:
        raise InputError(f"--cells {text}: unknown cell {bad[0]!r}: expected some of {', '.join(cells)}")
    return {n: s for n, s in cells.items() if n == "nominal" or n in names}


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95 % by default); (0, 1) when n = 0."""
    if n <= 0:
        return (0.0, 1.0)
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n], got {successes} of {n}")
    p = successes / n
    z2 = z * z
    den = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / den
    lo = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends (no rounding below 1)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


def summarize_cell(cell: str, spec: str, runs: list[dict], nominal: dict[int, dict]) -> dict:
    """One cell's figures from its runs (trimmed reports) and the nominal runs by seed."""
    n = len(runs)
    ok = sum(1 for r in runs if r.get("success"))
    lo, hi = wilson(ok, n)
    extra = []
    for r in runs:
        nom = nominal.get(r["seed"])
        if nom is not None and r.get("success") and nom.get("success") \
                and r.get("sim_time_s") is not None and nom.get("sim_time_s") is not None:
            extra.append(r["sim_time_s"] - nom["sim_time_s"])
    recoveries: Counter = Counter()
    injections: Counter = Counter()
    for r in runs:
        recoveries.update((r.get("recoveries") or {}).get("counts") or {})
        injections.update((r.get("faults") or {}).get("counts") or {})
    times = [r["sim_time_s"] for r in runs if r.get("sim_time_s") is not None]
    return {
        "cell": cell,
        "spec": spec,
        "missions": n,
        "successes": ok,
        "success_rate": round(ok / n, 4) if n else None,
        "wilson_95": [round(lo, 4), round(hi, 4)],
        "failure_reasons": dict(Counter(reason_head(r.get("reason")) for r in runs if not r.get("success")).most_common()),
        "hangs": sum(1 for r in runs if r.get("stopped_by_run_loop")),
        "crashes": sum(1 for r in runs if r.get("crash")),
        "median_extra_sim_time_s": round(statistics.median(extra), 1) if extra else None,
        "extra_time_seeds": len(extra),
        "median_sim_time_s": round(statistics.median(times), 1) if times else None,
        "recoveries": dict(sorted(recoveries.items())),
        "injections": dict(sorted(injections.items())),
    }


def trim(report: dict) -> dict:
    """What the matrix keeps of a report (the full ones would be large)."""
    keep = ("seed", "world", "success", "reason", "crash", "sim_time_s", "wall_time_s", "real_time_factor",
            "distance_m", "collisions", "stopped_by_run_loop", "recoveries", "robot_outcome")
    out = {k: report[k] for k in keep if k in report}
    if isinstance(out.get("recoveries"), dict):
        out["recoveries"] = {"counts": out["recoveries"].get("counts", {})}
    f = report.get("faults")
    if isinstance(f, dict):
        out["faults"] = {"spec": f.get("spec"), "counts": f.get("counts", {})}
    return out


def _cell_run(cell: str, spec: str, seed: int, noise: str, world_path: str, recordings: str | None = None) -> dict:
    from mission.flight.recorder import keep_recording
    from mission.run import run_mission
    from sim.world_file import load_world

    record = Path(world_path).parent / f"flight-{cell}.mcap" if recordings else None
    try:
        world = load_world(world_path)
        report = run_mission(world, seed=seed, noise=noise, faults=spec, record=record)
    except Exception as exc:  # a crash is a result too: it must show, not stop the matrix
        report = {"seed": seed, "success": False, "crash": True, "reason": f"crash: {type(exc).__name__}: {exc}",
                  "sim_time_s": None}
    keep_recording(report, record, recordings, f"{cell}-seed-{seed}.mcap")
    out = trim(report)
    if report.get("recording"):
        out["recording"] = report["recording"]["file"]
    out["cell"] = cell
    return out


def run_matrix(args, seeds: list[int], console, *, runner=None) -> int:
    """Run the matrix (``mission eval --matrix``); table on the terminal, JSON with ``-o``.

    ``runner(cell, spec, seed, noise, world_path) -> trimmed report`` runs one mission in a worker
    process (a module-level function; tests pass a fake)."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from sim.generator import generate_world

    cells = parse_cells(args.cells)
    tmp = tempfile.TemporaryDirectory(prefix="mission-matrix-") if not args.keep_worlds else None
    root = Path(args.keep_worlds or tmp.name)
    runs: dict[str, list[dict]] = {c: [] for c in cells}
    try:
        worlds = {s: str(generate_world(s, root / f"world-{s}")) for s in seeds}  # once, before the pool
        tasks = [(c, spec, s) for s in seeds for c, spec in cells.items()]
        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                      TimeElapsedColumn(), console=console) as bar:
            task = bar.add_task("fault matrix", total=len(tasks))
            with ProcessPoolExecutor(max_workers=args.jobs) as pool:
                extra = (args.recordings,) if getattr(args, "recordings", None) else ()
                futures = {pool.submit(runner or _cell_run, c, spec, s, args.noise, worlds[s], *extra): (c, s)
                           for c, spec, s in tasks}
                for f in as_completed(futures):
                    r = f.result()
                    runs[r["cell"]].append(r)
                    c, s = futures[f]
                    bar.update(task, advance=1, description=f"{c} seed {s}: {'ok' if r['success'] else r['reason']}"[:60])
    finally:
        if tmp is not None:
            tmp.cleanup()
    for rs in runs.values():
        rs.sort(key=lambda r: r["seed"])
    nominal = {r["seed"]: r for r in runs["nominal"]}
    summaries = [summarize_cell(c, spec, runs[c], nominal) for c, spec in cells.items()]
    print_matrix(summaries, Console())
    if args.output:
        doc = {"seeds": seeds, "noise": args.noise, "cells": summaries, "runs": runs}
        out = Path(args.output)
        part = out.with_name(out.name + ".tmp")
        part.write_text(json.dumps(doc, indent=2))
        part.replace(out)
    return EXIT_FAILURE if any(s["crashes"] for s in summaries) else EXIT_OK


def print_matrix(summaries: list[dict], console) -> None:
    from rich.table import Table

    t = Table("cell", "success", "rate [Wilson 95 %]", "hangs", "crashes", "extra sim time (s)", "recoveries",
              "most common failure", title="fault matrix")
    for s in summaries:
        lo, hi = s["wilson_95"]
        rate = "-" if s["success_rate"] is None else f"{s['success_rate']:.0%} [{lo:.0%}, {hi:.0%}]"
        extra = "-" if s["median_extra_sim_time_s"] is None else f"{s['median_extra_sim_time_s']:+.1f}"
        rec = ", ".join(f"{k} {v}" for k, v in sorted(s["recoveries"].items(), key=lambda kv: -kv[1])[:3]) or "-"
        reason = next(iter(s["failure_reasons"]), "-")
        if reason != "-":
            reason = f"{s['failure_reasons'][reason]} x {reason}"
        t.add_row(s["cell"], f"{s['successes']}/{s['missions']}", rate, str(s["hangs"]), str(s["crashes"]), extra,
                  rec, str(reason)[:60])
    console.print(t)
