"""``mission eval``: generated worlds run in parallel processes, with a progress bar and figures."""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from mission.fault_matrix import reason_head, wilson

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2
MAX_SEEDS = 10_000  # one eval: more missions than this is a typo, not a plan


def add_eval_parser(sub) -> None:
    e = sub.add_parser("eval", help="run missions on generated worlds in parallel and summarize",
                       description="Generate a world for each seed (or take the world files of --worlds), run the "
                                   "mission on each (in parallel processes, or as Ray tasks), and print the success "
                                   "rate, failure reasons, sim time, real-time factor and perception figures. Each "
                                   "mission's result is written to a JSONL file as it ends (--jsonl, by default "
                                   "beside -o); --resume continues a killed eval from it.")
    e.add_argument("--seeds", help="seed range A-B (inclusive) or a comma list; required without --worlds (with "
                                   "--worlds: the missions' seeds, default 0)")
    e.add_argument("--worlds", metavar="FILE,...",
                   help="run on these world files (or default) instead of generated worlds, each with every seed "
                        "of --seeds")
    e.add_argument("--jobs", type=int, default=2,
                   help="parallel processes, or the CPUs of the local Ray instance with --engine ray (default 2)")
    e.add_argument("--noise", choices=("none", "default", "harsh"), default="default")
    e.add_argument("-o", "--output", help="write all reports and the summary as JSON here (computed from the JSONL)")
    e.add_argument("--jsonl", metavar="FILE",
                   help="stream each mission's result here as it ends, one JSON object per line ({job, report}), "
                        "flushed and synced per line; default with -o FILE: FILE's name without its suffix plus "
                        ".jsonl; without -o: none. An existing file is never overwritten (use --resume)")
    e.add_argument("--resume", action="store_true",
                   help="continue the eval whose JSONL is --jsonl (or beside -o): skip the jobs (world or seed, "
                        "noise, faults) it has finished, run the others, and summarize all of them; a last line "
                        "cut short by a kill is dropped and its job runs again")
    e.add_argument("--engine", choices=("local", "ray"), default="local",
                   help="local: a pool of processes (default); ray: the same jobs as Ray tasks, on a local Ray "
                        "instance with --jobs CPUs, or on the cluster at --address (pip install \".[ray]\")")
    e.add_argument("--address", metavar="ADDR",
                   help="with --engine ray: an existing Ray cluster (host:port, ray://host:port or auto; the project "
                        "must be installed on its nodes); --jobs is then not used")
    e.add_argument("--junit", metavar="FILE", help="write a JUnit XML file: one testcase per mission, a failure "
                                                   "element with the reason for each failed one")
    e.add_argument("--json", action="store_true", help="print the summary as JSON on stdout instead of the table")
    e.add_argument("--keep-worlds", metavar="DIR", help="keep the generated worlds in DIR")
    e.add_argument("--hard", action="store_true",
                   help="generated worlds with hard placements (mission world generate --hard: arenas with posts, "
                        "objects on posts, in corners, at wall ends, beside clutter, wells in narrow passages)")
    e.add_argument("--map", metavar="MAP.yaml",
                   help="generate each seed's world on this map_server map (mission world generate --map)")
    e.add_argument("--region", metavar="X0,Y0,X1,Y1", help="with --map: only this box of the map (metres, map frame)")
    from mission.commands.nodes import add_mission_option
    from mission.commands.params import add_params_option

    add_params_option(e)
    from mission.commands.run import add_substitute_option

    add_substitute_option(e)
    add_mission_option(e)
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
                     help="keep the flight recordings of failed missions here as seed-N.mcap (WORLD-seed-N.mcap with "
                          "--worlds; the others are "
                          "deleted); default with -o FILE: FILE's name without its suffix plus -recordings; "
                          "without -o: not recorded")
    rec.add_argument("--no-recordings", action="store_true", help="no flight recordings")
    e.add_argument("--rosbag2", action="store_true",
                   help="each recording kept also as a ROS 2 bag beside it: seed-N.mcap and the directory "
                        "seed-N.rosbag2 (`mission export FILE.mcap --rosbag2 DIR`)")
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


def _one(seed: int, noise: str, root: str, faults: str = "none", recordings: str | None = None,
         world_file: str | None = None, label: str | None = None, params: str | None = None,
         generator: dict | tuple | None = None, substitute: str | None = None,
         mission: str | None = None) -> dict:
    """One mission: on the generated world of ``seed`` (in ``root``), or on ``world_file`` with
    ``seed`` as the mission's seed. ``label`` names its folder in ``root`` and its recording.
    ``params``: the ``--params`` file's contents (``mission.params.canonical``; checked before the
    jobs started). ``generator``: how to generate (``{"hard": bool, "map": path or None,
    "region": text or None}`` or its items, from --hard, --map, --region); None: the plain arena.
    ``substitute``: the --substitute rules as JSON text (checked before the jobs started).
    ``mission``: the mission file (checked before the jobs started); None: the matchmaker."""
    from mission.params import from_job
    from mission.run import run_mission
    from sim.world_file import load_world

    label = label or f"seed-{seed}"
    if world_file is None:
        from mission.reachability import story_reachable
        from sim.generator import HardParams, generate_map_world, generate_world

        gen = dict(generator or {})  # a dict, or its items as eval_jobs passes them
        if gen.get("map"):
            path = generate_map_world(gen["map"], seed, Path(root) / f"world-{seed}", region=gen.get("region"),
                                      hard=bool(gen.get("hard")), accept=story_reachable).path
        else:
            path = generate_world(seed, Path(root) / f"world-{seed}", hard=HardParams() if gen.get("hard") else None,
                                  accept=story_reachable)
    else:
        path = Path(world_file)
    world = load_world(path)
    record = Path(root) / label / "flight.mcap" if recordings else None
    try:
        report = run_mission(world, seed=seed, noise=noise, faults=faults, record=record,
                             params=from_job(params), substitute=None if substitute is None else json.loads(substitute),
                             mission=mission)
    except Exception as exc:  # a crash is a result too: it must show, not stop the evaluation
        report = {"world": world.name, "seed": seed, "success": False, "crash": True,
                  "reason": f"crash: {type(exc).__name__}: {exc}",
                  "sim_time_s": None, "real_time_factor": None, "perception": {}}
    from mission.flight.recorder import keep_recording

    keep_recording(report, record, recordings, f"{label}.mcap")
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


def parse_worlds(text: str) -> list[Path]:
    """``--worlds a.yaml,default,...``: each a world file that loads (else its one-line error)."""
    from mission.commands.common import InputError, resolve_world_path
    from sim.world import WorldError
    from sim.world_file import load_world

    names = [w.strip() for w in text.split(",")]
    if not all(names):
        raise InputError(f"--worlds {text}: expected a comma list of world files (or default) without empty items")
    paths = []
    for name in names:
        path = resolve_world_path(name).resolve()
        try:
            load_world(path)
        except WorldError as exc:
            raise InputError(f"--worlds {name}: {exc}") from None
        if path in paths:
            raise InputError(f"--worlds {text}: {name} given twice")
        paths.append(path)
    return paths


def world_labels(paths: list[Path]) -> dict[Path, str]:
    """A short name for each world file (its folder's name when the file is world.yaml, else its
    stem), made unique; names the missions in the table, the recordings and the JUnit file."""
    out: dict[Path, str] = {}
    for p in paths:
        base = p.parent.name if p.stem == "world" and p.parent.name else p.stem
        name, i = base, 2
        while name in out.values():
            name, i = f"{base}-{i}", i + 1
        out[p] = name
    return out


def check_engine_args(args) -> None:
    """--engine, --address and --jobs; Ray's presence is checked here, before anything runs."""
    from mission.commands.common import InputError
    from mission.engines import EngineUnavailable, check_engine

    if args.jobs < 1:
        raise InputError(f"--jobs {args.jobs}: expected an integer >= 1")
    if args.address is not None and args.engine != "ray":
        raise InputError(f"--address {args.address}: only with --engine ray")
    try:
        check_engine(args.engine, args.address)
    except ValueError as exc:
        raise InputError(f"--address {args.address!r}: {exc}") from None
    except EngineUnavailable as exc:
        raise InputError(f"--engine ray: {exc}") from None


def cmd_eval(args) -> int:
    from rich.console import Console

    from mission.commands.common import InputError, check_output_dir, check_output_file

    worlds = parse_worlds(args.worlds) if args.worlds is not None else None
    if args.seeds is None and worlds is None:
        raise InputError("--seeds: required (a range A-B or a comma list), unless --worlds is given")
    seeds = parse_seeds(args.seeds if args.seeds is not None else "0")
    if not seeds:
        raise InputError(f"--seeds {args.seeds}: no seeds")
    if worlds is not None and len(worlds) * len(seeds) > MAX_SEEDS:
        raise InputError(f"--worlds {args.worlds}: expected at most {MAX_SEEDS} missions (worlds x seeds), "
                         f"got {len(worlds) * len(seeds)}")
    check_engine_args(args)
    if args.output is not None:
        check_output_file("-o", args.output)
    if args.junit is not None:
        check_output_file("--junit", args.junit)
    args.generator = _generator_arg(args, worlds)
    if args.keep_worlds is not None:
        if worlds is not None:
            raise InputError(f"--keep-worlds {args.keep_worlds}: only for generated worlds, not with --worlds")
        check_output_dir("--keep-worlds", args.keep_worlds)
    if args.recordings is None and args.output is not None and not args.no_recordings:
        args.recordings = str(Path(args.output).with_suffix("")) + "-recordings"
    if args.recordings is not None:
        check_output_dir("--recordings", args.recordings)
    if getattr(args, "rosbag2", False) and args.recordings is None:
        raise InputError("--rosbag2: needs recordings (--recordings DIR, or -o FILE without --no-recordings)")
    from mission.fault_matrix import parse_cells, parse_faults_arg, run_matrix
    from mission.params import read_file

    args.params_doc = read_file(args.params) if args.params is not None else None
    from mission.commands.run import load_substitute_arg

    from mission.commands.nodes import load_mission_arg

    args.mission_file = str(load_mission_arg(args.mission).resolve()) if args.mission is not None else None
    args.rules = load_substitute_arg(args, args.mission_file)
    plan = parse_faults_arg(args.faults)
    if args.matrix:
        if args.mission_file is not None:
            raise InputError(f"--mission {args.mission}: not with --matrix (the matrix measures the matchmaker)")
        if plan:
            raise InputError(f"--faults {args.faults}: not with --matrix (the matrix chooses each cell's faults)")
        if worlds is not None:
            raise InputError(f"--worlds {args.worlds}: not with --matrix (the matrix runs on generated worlds)")
        if args.rules is not None:
            raise InputError("--substitute: not with --matrix (the matrix measures the mission as it is)")
        if getattr(args, "rosbag2", False):
            raise InputError("--rosbag2: not with --matrix (export a cell's recording with `mission export`)")
        parse_cells(args.cells)
    elif args.cells is not None:
        raise InputError(f"--cells {args.cells}: only with --matrix")
    from mission.results import results_path

    jsonl = results_path(args.jsonl, args.output)
    if jsonl is not None:
        check_output_file("--jsonl", str(jsonl))
        if args.jsonl is None and jsonl.resolve() == Path(args.output).resolve():
            raise InputError(f"-o {args.output}: its results file would be itself: expected a name not ending in "
                             f".jsonl, or --jsonl FILE")
        for opt, other in {"-o": args.output, "--junit": args.junit}.items():
            if other is not None and Path(other).resolve() == jsonl.resolve():
                raise InputError(f"--jsonl {jsonl}: the same file as {opt}: expected another name")
    if args.output is not None and args.junit is not None and Path(args.output).resolve() == Path(args.junit).resolve():
        raise InputError(f"--junit {args.junit}: the same file as -o: expected another name")
    console = Console(stderr=True)
    if args.matrix:
        return run_matrix(args, seeds, console, jsonl=jsonl)
    return run_eval(args, seeds, worlds, jsonl, console)


def _generator_arg(args, worlds) -> dict | None:
    """--hard, --map, --region as _one's ``generator`` (None: the plain arena); the map and the
    region are checked here, before anything runs (one line, exit 2)."""
    from mission.commands.common import InputError

    hard, map_arg, region = getattr(args, "hard", False), getattr(args, "map", None), getattr(args, "region", None)
    if region is not None and map_arg is None:
        raise InputError(f"--region {region}: only with --map")
    if not hard and map_arg is None:
        return None
    what = "--map" if map_arg is not None else "--hard"
    if worlds is not None:
        raise InputError(f"{what}: only for generated worlds, not with --worlds")
    if args.matrix:
        raise InputError(f"{what}: not with --matrix (the matrix runs on plain generated worlds)")
    if map_arg is not None:
        from mission.commands.common import resolve_map_path
        from sim.generator.maps import crop_grid, load_map, parse_region

        map_arg = str(resolve_map_path(map_arg).resolve())  # 'default': the bundled world's map
        crop_grid(load_map(map_arg), parse_region(region) if region is not None else None, text=region)
    return {"hard": bool(hard), "map": map_arg, "region": region}


def eval_jobs(seeds: list[int], worlds: list[Path] | None, noise: str, faults: str, root: str,
              recordings: str | None, params: dict | None = None,
              generator: dict | None = None, substitute=None, mission: str | None = None) -> list[tuple[dict, tuple]]:
    """The eval's jobs: ``(job, arguments of _one)`` per mission, in table order. With
    ``params`` (a parameter file's contents) each job carries them, and its key their digest
    (a resumed eval with other parameters runs its missions again). With ``generator`` (--hard,
    --map) each generated job names it too. With ``substitute`` (--substitute's ``Rules``) each
    job carries the rules' document, and its key their digest; with ``mission`` (--mission) each
    job names the file."""
    from mission.params import canonical, digest

    out = []
    tag = {} if params is None else {"params": digest(params)}
    extra = () if params is None else (canonical(params),)
    if generator is not None:
        tag["generator"] = dict(generator)
        extra = (extra[0] if extra else None, tuple(sorted(generator.items())))  # hashable: run_streamed keys by args
    if substitute is not None or mission is not None:
        extra = (extra + (None, None))[:2]
    if substitute is not None:
        tag["substitute"] = digest(substitute.doc)
        extra = extra + (json.dumps(substitute.doc, sort_keys=True, default=str),)
    if mission is not None:
        tag["mission"] = mission
        extra = (extra + (None,))[:3] + (mission,)
    if worlds is None:
        for s in seeds:
            job = {"kind": "eval", "world": "generated", "seed": s, "noise": noise, "faults": faults, **tag}
            out.append((job, (s, noise, root, faults, recordings, None, f"seed-{s}", *extra)))
        return out
    labels = world_labels(worlds)
    for w in worlds:
        for s in seeds:
            job = {"kind": "eval", "world": str(w), "seed": s, "noise": noise, "faults": faults, **tag}
            out.append((job, (s, noise, root, faults, recordings, str(w), f"{labels[w]}-seed-{s}", *extra)))
    return out


def run_eval(args, seeds: list[int], worlds: list[Path] | None, jsonl: Path | None, console) -> int:
    from rich.console import Console

    from mission.results import job_key, plan_resume, read_results, run_streamed, write_atomic, write_junit

    tmp = tempfile.TemporaryDirectory(prefix="mission-eval-") if not args.keep_worlds else None
    root = args.keep_worlds or tmp.name
    planned = eval_jobs(seeds, worlds, args.noise, args.faults, root, args.recordings,
                        getattr(args, "params_doc", None), getattr(args, "generator", None),
                        getattr(args, "rules", None), getattr(args, "mission_file", None))
    try:
        finished, pending, good_end = plan_resume(jsonl, args.resume, [j for j, _ in planned])
        keys = {job_key(j) for j in pending}
        wall0 = time.perf_counter()
        new = run_streamed(_one, [(j, a) for j, a in planned if job_key(j) in keys], path=jsonl,
                           resume_at=good_end if args.resume else None, engine=args.engine, workers=args.jobs,
                           address=args.address, console=console, title="missions",
                           label=lambda j, r: f"{_name(j, worlds)}: {'ok' if r['success'] else r['reason']}")
    finally:
        if tmp is not None:
            tmp.cleanup()
    wall = time.perf_counter() - wall0
    if getattr(args, "rosbag2", False):
        bags_of(r for _, r in new)
    # the summary from the file: what was there before and what this run added
    records = read_results(jsonl)[0] if jsonl is not None else [{"job": j, "report": r} for j, r in new]
    order = {job_key(j): i for i, (j, _) in enumerate(planned)}
    records.sort(key=lambda rec: order[job_key(rec["job"])])
    reports = [rec["report"] for rec in records]
    summary = summarize(reports)
    summary.update(noise=args.noise, faults=args.faults)
    new_reports = [r for _, r in new]
    sim_total = sum(r["sim_time_s"] for r in new_reports if r.get("sim_time_s") is not None)
    # throughput of this run (processes in parallel), beside the per-mission median; a resumed
    # eval's earlier missions are counted in the figures above, not in the throughput
    summary.update(engine=args.engine, jobs=args.jobs, ray_address=args.address, run_now=len(new_reports), resumed=len(finished),
                   wall_time_s=round(wall, 1),
                   missions_per_hour=round(len(new_reports) * 3600.0 / wall, 1) if wall > 0 and new_reports else None,
                   sim_seconds_per_wall_second=round(sim_total / wall, 2) if wall > 0 and new_reports else None,
                   jsonl=str(jsonl) if jsonl is not None else None)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print_summary(summary, records, worlds, Console())
    if args.output:
        write_atomic(Path(args.output), json.dumps({"summary": summary, "reports": reports}, indent=2))
    if args.junit:
        write_junit(Path(args.junit), "mission eval", [
            {"classname": "mission.eval" + (f".faults={args.faults}" if args.faults != "none" else ""),
             "name": _name(rec["job"], worlds), "time": rec["report"].get("wall_time_s"),
             "reason": None if rec["report"].get("success") else rec["report"].get("reason"),
             "crash": bool(rec["report"].get("crash"))} for rec in records])
    return EXIT_OK if summary["succeeded"] == summary["missions"] else EXIT_FAILURE


def bags_of(reports) -> None:
    """``--rosbag2``: each kept recording's bag beside it (``seed-N.mcap``: ``seed-N.rosbag2/``), its
    directory in the report's ``recording``."""
    from mission.commands.common import InputError
    from mission.commands.export import export_bag

    for r in reports:
        rec = r.get("recording") or {}
        f = Path(rec["file"]) if rec.get("file") else None
        if f is not None and f.is_file():
            out = f.with_suffix(".rosbag2")
            try:
                export_bag(f, out)
            except InputError as exc:  # (a bag of an earlier eval there): said, the eval's results stand
                print(f"mission: warning: {exc}", file=sys.stderr)
                continue
            rec["rosbag2"] = str(out)


def _name(job: dict, worlds: list[Path] | None) -> str:
    if job["world"] == "generated":
        return f"seed {job['seed']}"
    label = world_labels(worlds).get(Path(job["world"]), Path(job["world"]).stem) if worlds else job["world"]
    return f"{label} seed {job['seed']}"


def print_summary(summary: dict, records: list[dict], worlds: list[Path] | None, out) -> None:
    from mission.tables import fit_table

    t = fit_table("mission", "result", "sim time (s)", "RTF", "reason")
    for rec in records:
        r = rec["report"]
        t.add_row(_name(rec["job"], worlds), "ok" if r["success"] else "FAIL", str(r.get("sim_time_s")),
                  str(r.get("real_time_factor")), r["reason"])
    out.print(t)
    lo, hi = summary["success_wilson95"]
    out.print(f"success {summary['succeeded']}/{summary['missions']} (Wilson 95% {lo:.2f}-{hi:.2f}); "
              f"crashes {summary['crashes']}, hangs {summary['hangs']}; median sim time {summary['median_sim_time_s']} s; "
              f"median real-time factor {summary['median_real_time_factor']}")
    resumed = f" ({summary['resumed']} more from the earlier run)" if summary["resumed"] else ""
    where = {"local": f"with {summary['jobs']} processes", "ray": f"on Ray with {summary['jobs']} CPUs"}[summary["engine"]]
    if summary.get("ray_address"):
        where = f"on the Ray cluster at {summary['ray_address']}"
    out.print(f"wall {summary['wall_time_s']} s for {summary['run_now']} missions{resumed} {where}: "
              f"{summary['missions_per_hour']} missions "
              f"per hour, {summary['sim_seconds_per_wall_second']} simulated seconds per wall second")
    for reason, count in summary["failure_reasons"].items():
        out.print(f"  {count} x {reason}")
    if summary["perception"]:
        p = fit_table("objects", "true", "confirmed", "matched", "false", "missed", "median of median err (m)",
                      "label acc (mean)", title="perception, all missions")
        for kind, e in summary["perception"].items():
            acc = e.get("identity_accuracy", e.get("colour_accuracy"))
            err = e["median_of_median_errors_m"]
            p.add_row(kind, *(str(e[k]) for k in ("true", "confirmed", "matched", "false", "missed")),
                      "-" if err is None else f"{err:.3f}", "-" if acc is None else f"{acc:.0%}")
        out.print(p)
