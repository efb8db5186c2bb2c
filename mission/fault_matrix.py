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


def _cell_run(cell: str, spec: str, seed: int, noise: str, world_path: str, recordings: str | None = None,
              params: str | None = None) -> dict:
    from mission.flight.recorder import keep_recording
    from mission.params import from_job
    from mission.run import run_mission
    from sim.world_file import load_world

    record = Path(world_path).parent / f"flight-{cell}.mcap" if recordings else None
    try:
        world = load_world(world_path)
        report = run_mission(world, seed=seed, noise=noise, faults=spec, record=record,
                             params=from_job(params))
    except Exception as exc:  # a crash is a result too: it must show, not stop the matrix
        report = {"seed": seed, "success": False, "crash": True, "reason": f"crash: {type(exc).__name__}: {exc}",
                  "sim_time_s": None}
    keep_recording(report, record, recordings, f"{cell}-seed-{seed}.mcap")
    out = trim(report)
    if report.get("recording"):
        out["recording"] = report["recording"]["file"]
    out["cell"] = cell
    return out


def run_matrix(args, seeds: list[int], console, *, runner=None, jsonl=...) -> int:
    """Run the matrix (``mission eval --matrix``); table on the terminal (``--json``: the cells as
    JSON on stdout), JSON with ``-o``, JUnit XML with ``--junit``; every run streamed to the JSONL
    file ``jsonl`` (default: from ``args``, see ``mission.results.results_path``) and resumable from it.

    ``runner(cell, spec, seed, noise, world_path) -> trimmed report`` runs one mission in a worker
    process (a module-level function; tests pass a fake)."""
    import time

    from rich.console import Console

    from mission.results import job_key, plan_resume, read_results, results_path, run_streamed, write_atomic, write_junit
    from sim.generator import generate_world

    if jsonl is ...:
        jsonl = results_path(getattr(args, "jsonl", None), args.output)
    resume = getattr(args, "resume", False)
    cells = parse_cells(args.cells)
    params = getattr(args, "params_doc", None)  # the --params file's contents (mission eval checked them)
    tag = {}
    if params is not None:
        from mission.params import canonical, digest

        tag = {"params": digest(params)}
        params = canonical(params)
    jobs = [{"kind": "matrix", "world": "generated", "seed": s, "noise": args.noise, "faults": spec, "cell": c, **tag}
            for s in seeds for c, spec in cells.items()]
    finished, pending, good_end = plan_resume(jsonl, resume, jobs)
    tmp = tempfile.TemporaryDirectory(prefix="mission-matrix-") if not args.keep_worlds else None
    root = Path(args.keep_worlds or tmp.name)
    wall0 = time.perf_counter()
    try:
        # each world once, before the jobs (only those still to run)
        worlds = {s: str(generate_world(s, root / f"world-{s}")) for s in sorted({j["seed"] for j in pending})}
        extra = (args.recordings,) if getattr(args, "recordings", None) else ()
        if params is not None:
            extra = (getattr(args, "recordings", None), params)
        planned = [(j, (j["cell"], j["faults"], j["seed"], args.noise, worlds[j["seed"]], *extra)) for j in pending]
        new = run_streamed(runner or _cell_run, planned, path=jsonl, resume_at=good_end if resume else None,
                           engine=getattr(args, "engine", "local"), workers=args.jobs,
                           address=getattr(args, "address", None), console=console, title="fault matrix",
                           label=lambda j, r: f"{j['cell']} seed {j['seed']}: {'ok' if r['success'] else r['reason']}")
    finally:
        if tmp is not None:
            tmp.cleanup()
    wall = time.perf_counter() - wall0
    records = read_results(jsonl)[0] if jsonl is not None else [{"job": j, "report": r} for j, r in new]
    order = {job_key(j): i for i, j in enumerate(jobs)}
    records.sort(key=lambda rec: order[job_key(rec["job"])])
    runs: dict[str, list[dict]] = {c: [] for c in cells}
    for rec in records:
        runs[rec["job"]["cell"]].append(rec["report"])
    nominal = {r["seed"]: r for r in runs["nominal"]}
    summaries = [summarize_cell(c, spec, runs[c], nominal) for c, spec in cells.items()]
    doc = {"seeds": seeds, "noise": args.noise, "cells": summaries, "run_now": len(new), "resumed": len(finished),
           "wall_time_s": round(wall, 1),
           "missions_per_hour": round(len(new) * 3600.0 / wall, 1) if wall > 0 and new else None}
    if getattr(args, "json", False):
        print(json.dumps(doc, indent=2))
    else:
        print_matrix(summaries, Console())
    if args.output:
        write_atomic(Path(args.output), json.dumps({**doc, "runs": runs}, indent=2))
    if getattr(args, "junit", None):
        write_junit(Path(args.junit), "mission eval --matrix", [
            {"classname": f"mission.matrix.{rec['job']['cell']}", "name": f"seed {rec['job']['seed']}",
             "time": rec["report"].get("wall_time_s"),
             "reason": None if rec["report"].get("success") else rec["report"].get("reason"),
             "crash": bool(rec["report"].get("crash"))} for rec in records])
    return EXIT_FAILURE if any(s["crashes"] for s in summaries) else EXIT_OK


def print_matrix(summaries: list[dict], console) -> None:
    from mission.tables import fit_table

    t = fit_table("cell", "success", "rate [Wilson 95 %]", "hangs", "crashes", "extra sim time (s)", "recoveries",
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
