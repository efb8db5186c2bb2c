"""``mission eval``: generated worlds run in parallel processes, with a progress bar and figures."""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from mission.fault_matrix import reason_head, wilson

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2
MAX_SEEDS = 10_000  # one eval: more missions than this is a typo, not a plan


def add_eval_parser(sub) -> None:
    e = sub.add_parser("eval", help="run missions on generated worlds in parallel and summarize",
                       description="Generate a world for each seed, run the mission on each (in parallel processes), "
                                   "and print the success rate, failure reasons, sim time, real-time factor and "
                                   "perception figures.")
    e.add_argument("--seeds", required=True, help="seed range A-B (inclusive) or a comma list")
    e.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    e.add_argument("--noise", choices=("none", "default", "harsh"), default="default")
    e.add_argument("-o", "--output", help="write all reports and the summary as JSON here")
    e.add_argument("--keep-worlds", metavar="DIR", help="keep the generated worlds in DIR")
    e.add_argument("--faults", default="none", metavar="SPEC",
                   help="simulator faults for every mission: a preset (none, mild, moderate, severe) or "
                        "name=intensity[@start[+duration]],... (README: Faults; default none)")
    e.add_argument("--matrix", action="store_true",
                   help="the fault matrix: nominal, each fault alone at intensity 0.5, and the presets mild, "
                        "moderate, severe, on every seed; per cell success rate with a Wilson 95%% interval, "
                        "failure reasons, hangs, crashes, extra sim time against nominal, recoveries")
    e.add_argument("--cells", metavar="A,B,...", help="with --matrix: only these cells (nominal always runs)")
    rec = e.add_mutually_exclusive_group()
    rec.add_argument("--recordings", metavar="DIR",
                     help="keep the flight recordings of failed missions here as seed-N.mcap (the others are "
                          "deleted); default with -o FILE: FILE's name without its suffix plus -recordings; "
                          "without -o: not recorded")
    rec.add_argument("--no-recordings", action="store_true", help="no flight recordings")
    e.set_defaults(func=cmd_eval)


def parse_seeds(text: str) -> list[int]:
    from mission.commands.common import InputError

    try:
        if "-" in text and "," not in text:
            a, b = (int(v) for v in text.split("-", 1))
            if b < a:
                raise ValueError
            seeds = range(a, b + 1)
        else:
            seeds = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"--seeds {text}: expected a range A-B with A <= B, or a comma list of integers") from None
    if (seeds.start if isinstance(seeds, range) else min(seeds, default=0)) < 0:
        raise InputError(f"--seeds {text}: expected seeds >= 0")
    if len(seeds) > MAX_SEEDS:
        raise InputError(f"--seeds {text}: expected at most {MAX_SEEDS} seeds, got {len(seeds)}")
    return list(seeds)


def _one(seed: int, noise: str, root: str, faults: str = "none", recordings: str | None = None) -> dict:
    from mission.run import run_mission
    from sim.generator import generate_world
    from sim.world_file import load_world

    path = generate_world(seed, Path(root) / f"world-{seed}")
    world = load_world(path)
    record = Path(root) / f"world-{seed}" / "flight.mcap" if recordings else None
    try:
        report = run_mission(world, seed=seed, noise=noise, faults=faults, record=record)
    except Exception as exc:  # a crash is a result too: it must show, not stop the evaluation
        report = {"world": world.name, "seed": seed, "success": False, "crash": True,
                  "reason": f"crash: {type(exc).__name__}: {exc}",
                  "sim_time_s": None, "real_time_factor": None, "perception": {}}
    from mission.flight.recorder import keep_recording

    keep_recording(report, record, recordings, f"seed-{seed}.mcap")
    return report


def summarize(reports: list[dict]) -> dict:
    n = len(reports)
    ok = [r for r in reports if r.get("success")]
    # grouped by the reason's head: the details in brackets (what was tried) differ per mission
    reasons = Counter(reason_head(r["reason"]) for r in reports if not r.get("success"))
    sim_times = [r["sim_time_s"] for r in reports if r.get("sim_time_s") is not None]
    rtf = [r["real_time_factor"] for r in reports if r.get("real_time_factor")]
    perception = {}
    for kind in ("faces", "rings", "cylinders"):
        rows = [r["perception"][kind] for r in reports if r.get("perception", {}).get(kind)]
        if not rows:
            continue
        tot = {k: sum(row[k] for row in rows) for k in ("true", "confirmed", "matched", "false", "missed")}
        errs = [row["position_error_median_m"] for row in rows if row["position_error_median_m"] is not None]
        acc_key = "identity_accuracy" if kind == "faces" else "colour_accuracy"
        accs = [row[acc_key] for row in rows if row.get(acc_key) is not None]
        perception[kind] = {**tot, "median_of_median_errors_m": round(statistics.median(errs), 4) if errs else None,
                            acc_key: round(statistics.mean(accs), 4) if accs else None}
    lo, hi = wilson(len(ok), n)
    return {"missions": n, "succeeded": len(ok), "success_rate": round(len(ok) / n, 4) if n else None,
            "success_wilson95": [round(lo, 4), round(hi, 4)],
            "crashes": sum(1 for r in reports if r.get("crash")),
            "hangs": sum(1 for r in reports if r.get("stopped_by_run_loop")),
            "failure_reasons": dict(reasons),
            "median_sim_time_s": round(statistics.median(sim_times), 1) if sim_times else None,
            "median_real_time_factor": round(statistics.median(rtf), 2) if rtf else None,
            "perception": perception}


def cmd_eval(args) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from mission.commands.common import InputError, check_output_dir, check_output_file

    seeds = parse_seeds(args.seeds)
    if not seeds:
        raise InputError(f"--seeds {args.seeds}: no seeds")
    if args.jobs < 1:
        raise InputError(f"--jobs {args.jobs}: expected an integer >= 1")
    if args.output is not None:
        check_output_file("-o", args.output)
    if args.keep_worlds is not None:
        check_output_dir("--keep-worlds", args.keep_worlds)
    if args.recordings is None and args.output is not None and not args.no_recordings:
        args.recordings = str(Path(args.output).with_suffix("")) + "-recordings"
    if args.recordings is not None:
        check_output_dir("--recordings", args.recordings)
    from mission.fault_matrix import parse_cells, parse_faults_arg, run_matrix

    plan = parse_faults_arg(args.faults)
    if args.matrix:
        if plan:
            raise InputError(f"--faults {args.faults}: not with --matrix (the matrix chooses each cell's faults)")
        parse_cells(args.cells)
    elif args.cells is not None:
        raise InputError(f"--cells {args.cells}: only with --matrix")
    console = Console(stderr=True)
    if args.matrix:
        return run_matrix(args, seeds, console)
    tmp = tempfile.TemporaryDirectory(prefix="mission-eval-") if not args.keep_worlds else None
    root = args.keep_worlds or tmp.name
    reports = []
    wall0 = time.perf_counter()
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), console=console) as bar:
        task = bar.add_task("missions", total=len(seeds))
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            futures = {pool.submit(_one, s, args.noise, root, args.faults, args.recordings): s for s in seeds}
            for f in as_completed(futures):
                r = f.result()
                reports.append(r)
                bar.update(task, advance=1, description=f"seed {futures[f]}: {'ok' if r['success'] else r['reason']}"[:60])
    if tmp is not None:
        tmp.cleanup()
    reports.sort(key=lambda r: r["seed"])
    summary = summarize(reports)
    summary["faults"] = args.faults
    wall = time.perf_counter() - wall0
    sim_total = sum(r["sim_time_s"] for r in reports if r.get("sim_time_s") is not None)
    # throughput of the whole evaluation (processes in parallel), beside the per-mission median
    summary.update(jobs=args.jobs, wall_time_s=round(wall, 1),
                   missions_per_hour=round(len(reports) * 3600.0 / wall, 1) if wall > 0 else None,
                   sim_seconds_per_wall_second=round(sim_total / wall, 2) if wall > 0 else None)
    out = Console()
    t = Table("seed", "result", "sim time (s)", "RTF", "reason")
    for r in reports:
        t.add_row(str(r["seed"]), "ok" if r["success"] else "FAIL", str(r.get("sim_time_s")), str(r.get("real_time_factor")),
                  r["reason"])
    out.print(t)
    lo, hi = summary["success_wilson95"]
    out.print(f"success {summary['succeeded']}/{summary['missions']} (Wilson 95% {lo:.2f}-{hi:.2f}); "
              f"crashes {summary['crashes']}, hangs {summary['hangs']}; median sim time {summary['median_sim_time_s']} s; "
              f"median real-time factor {summary['median_real_time_factor']}")
    out.print(f"wall {summary['wall_time_s']} s with {args.jobs} processes: {summary['missions_per_hour']} missions "
              f"per hour, {summary['sim_seconds_per_wall_second']} simulated seconds per wall second")
    for reason, count in summary["failure_reasons"].items():
        out.print(f"  {count} x {reason}")
    for kind, p in summary["perception"].items():
        out.print(f"  {kind}: {p}")
    if args.output:
        Path(args.output).write_text(json.dumps({"summary": summary, "reports": reports}, indent=2))
    return EXIT_OK if summary["succeeded"] == summary["missions"] else EXIT_FAILURE
