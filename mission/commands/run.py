"""``mission run`` and ``mission tree``."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


def add_run_parser(sub) -> None:
    r = sub.add_parser("run", help="run a full mission in the simulator",
                       description="Run the mission (Gargamel's matchmaker) on a world: localize, explore, talk, toss "
                                   "the coin, pick the ring, propose. Exit 0 on success, 1 on mission failure, 2 on bad input.")
    r.add_argument("--world", default="default", help="world YAML file, or 'default' (the bundled world)")
    r.add_argument("--seed", type=int, default=0, help="random seed (sensor noise, filter) (default 0)")
    r.add_argument("--noise", choices=("none", "default", "harsh"), default="default", help="sensor noise profile")
    r.add_argument("--faults", default="none", metavar="SPEC",
                   help="simulator faults: a preset (none, mild, moderate, severe) or "
                        "name=intensity[@start[+duration]],... (README: Faults; default none)")
    r.add_argument("--gui", action="store_true", help="open a pybullet window (needs a display)")
    r.add_argument("--report", metavar="DIR", help="write report.json, map.png, tree.dot, the face shown to Gargamel "
                                                   "and the flight recording (flight.mcap) here")
    rec = r.add_mutually_exclusive_group()
    rec.add_argument("--record", metavar="FILE", help="write the flight recording (MCAP) to FILE (default: "
                                                      "flight.mcap in the --report directory)")
    rec.add_argument("--no-record", action="store_true", help="no flight recording")
    r.add_argument("--rosbag2", metavar="DIR", help="also write the flight recording as a ROS 2 bag in DIR (new, or "
                                                    "empty): `mission export FILE.mcap --rosbag2 DIR`")
    r.add_argument("--serve", action="store_true",
                   help="serve the web view (as `mission view` writes it) on 127.0.0.1 while the mission runs, "
                        "updated live; the URL goes to stderr")
    r.add_argument("--port", type=int, metavar="N", help="the --serve port (default 8765; 0: any free port)")
    # -q/--quiet (every command's: errors only) also leaves out the live status and the summary table
    r.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    from mission.commands.nodes import add_mission_option
    from mission.commands.params import add_params_option

    add_params_option(r)
    add_substitute_option(r)
    add_mission_option(r)
    r.set_defaults(func=cmd_run)

    t = sub.add_parser("tree", help="render the mission tree (no simulator needed)",
                       description="Render the behaviour tree of the mission. dot and ascii always work; svg and png "
                                   "need graphviz's `dot` program.")
    t.add_argument("--format", choices=("dot", "svg", "png", "ascii", "btcpp"), default="ascii",
                   help="output format (default ascii); btcpp: the mission file as BehaviorTree.CPP v4 XML with a "
                        "<TreeNodesModel> of every node type it uses (Groot2)")
    t.add_argument("-o", "--output", help="output file (default: stdout for dot and ascii)")
    t.add_argument("--blackboard", action="store_true",
                   help="also the data flow: each blackboard key with the nodes that declare writing it (blue "
                        "edges in dot) and reading it (green); ascii: a table of keys, writers and readers")
    add_mission_option(t)
    t.set_defaults(func=cmd_tree)


def add_substitute_option(parser) -> None:
    """``--substitute FILE`` on a command that runs missions."""
    parser.add_argument("--substitute", metavar="FILE", help="node substitution rules (YAML or JSON): replace nodes "
                                                              "of the tree, by name or type:CLASS globs, by mocks "
                                                              "(README: Testing a behaviour)")


def load_substitute_arg(args, mission=None):
    """The ``--substitute`` rules, checked against the mission tree (every rule must match a
    node), as a ``mission.substitute.Rules``; None without. Bad rules: an InputError."""
    path = getattr(args, "substitute", None)
    if path is None:
        return None
    from behaviours import keys
    from mission.commands.common import InputError
    from mission.substitute import SubstitutionError, load_rules, substitute
    from mission.tree import create_root, init_blackboard

    try:
        rules = load_rules(path, known_keys=keys.ALL)
        init_blackboard()
        substitute(create_root(mission=mission), rules)  # every rule matches a node of the tree
    except SubstitutionError as exc:
        raise InputError(f"--substitute {exc}") from None
    return rules


def cmd_tree(args) -> int:
    import py_trees

    from mission.commands.common import InputError, check_output_file
    from mission.tree import create_root, init_blackboard, tree_dot

    out = check_output_file("-o", args.output) if args.output is not None else None
    if args.format in ("svg", "png"):
        if out is None:
            raise InputError(f"--format {args.format}: needs -o FILE")
        if shutil.which("dot") is None:
            raise InputError(f"--format {args.format}: graphviz's `dot` is not installed "
                             "(apt-get install graphviz); --format dot or ascii work without it")
    from mission.commands.nodes import load_mission_arg

    mission = load_mission_arg(args.mission)
    if args.format == "btcpp":
        from mission.btcpp_export import export_btcpp
        from story.nodes import library

        text = export_btcpp(mission, library())
        if out is None:
            sys.stdout.write(text)
        else:
            out.write_text(text)
            print(f"wrote {out}")
        return EXIT_OK
    init_blackboard()
    root = create_root(mission=mission)
    if args.format == "ascii":
        text = py_trees.display.ascii_tree(root)
        if args.blackboard:
            text = text.rstrip("\n") + "\n\n" + blackboard_table(root)
    else:
        text = tree_dot(root, with_blackboard_variables=args.blackboard)
    if args.format in ("svg", "png"):
        res = subprocess.run(["dot", f"-T{args.format}", "-o", str(out)], input=text.encode(), capture_output=True)
        if res.returncode != 0:
            print(f"mission: error: dot failed: {res.stderr.decode().strip().splitlines()[-1:]}", file=sys.stderr)
            return EXIT_FAILURE
        print(f"wrote {out}")
        return EXIT_OK
    if out is None:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    else:
        out.write_text(text)
        print(f"wrote {out}")
    return EXIT_OK


def blackboard_table(root) -> str:
    """Each blackboard key the tree declares, with the nodes that write it and how many read it (a
    port under the key it is bound to; a port given a literal in the mission file is no key)."""
    from py_trees.ports import CONST_PREFIX

    writers: dict[str, list[str]] = {}
    readers: dict[str, int] = {}
    for n in root.iterate():
        for c in getattr(n, "blackboards", []):
            for k in c.write:
                k = c.remappings.get(k, k)
                if CONST_PREFIX not in k and not k.endswith("__const"):
                    writers.setdefault(k, []).append(n.name)
            for k in c.read:
                k = c.remappings.get(k, k)
                if CONST_PREFIX not in k and not k.endswith("__const"):
                    readers[k] = readers.get(k, 0) + 1
    lines = ["blackboard key               writers (declared)                                  readers"]
    for k in sorted(set(writers) | set(readers)):
        w = ", ".join(writers.get(k, [])) or "-"
        lines.append(f"{k:<28} {w:<51} {readers.get(k, 0)}")
    n_w = sum(len(v) for v in writers.values())
    lines.append(f"{n_w} write declarations for {len(set(writers) | set(readers))} keys; "
                 "the logs (/story/events, /story/recoveries) are written by the journal, outside the tree")
    return "\n".join(lines) + "\n"


def cmd_run(args) -> int:
    from mission.commands.common import InputError, has_display, check_output_dir, check_output_file, load_world_arg

    if args.gui and not has_display():
        raise InputError("--gui: no display to open a window on (DISPLAY is not set); run without --gui")
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    if args.report is not None:
        check_output_dir("--report", args.report)
    record = None
    if args.record is not None:
        record = check_output_file("--record", args.record)
    elif args.report is not None and not args.no_record:
        record = Path(args.report) / "flight.mcap"
    from mission.fault_matrix import parse_faults_arg

    parse_faults_arg(args.faults)
    if args.port is not None and not args.serve:
        raise InputError(f"--port {args.port}: only with --serve")
    port = 8765 if args.port is None else args.port
    if not 0 <= port <= 65535:
        raise InputError(f"--port {port}: expected a port number from 1 to 65535 (0: any free port)")
    from mission.commands.params import load_params_arg

    params = load_params_arg(args)
    from mission.commands.nodes import load_mission_arg

    mission = load_mission_arg(args.mission)
    args.rules = load_substitute_arg(args, mission)
    if args.rosbag2 is not None:
        from mission.commands.export import check_bag_arg

        if args.no_record:
            raise InputError(f"--rosbag2 {args.rosbag2}: not with --no-record (the bag is made from the recording)")
        check_bag_arg(args.rosbag2)
    world = load_world_arg(args.world)
    live, scratch = None, None
    if args.serve:
        from mission.web.live import HOST, LiveView

        try:
            live = LiveView(port)
        except OSError as exc:
            raise InputError(f"--port {port}: cannot listen on {HOST}:{port} ({exc.strerror or exc})") from None
        if record is None:  # the live view is fed by the recorder: a recording that is not kept
            import tempfile

            scratch = Path(tempfile.mkdtemp(prefix="mission-serve-"))
            record = scratch / "flight.mcap"
        live.start()
        print(f"mission: web view at {live.url} (live while the mission runs)", file=sys.stderr, flush=True)
    if args.rosbag2 is not None and record is None:  # the bag is made from a recording that is not kept
        import tempfile

        scratch = Path(tempfile.mkdtemp(prefix="mission-bag-"))
        record = scratch / "flight.mcap"
    try:
        report = _run(args, world, record, live, params, mission if args.mission is not None else None)
        if args.rosbag2 is not None and record is not None and record.exists():
            from mission.commands.export import export_bag

            counts = export_bag(record, args.rosbag2)
            report["rosbag2"] = {"dir": str(args.rosbag2), "messages": counts}
    finally:
        if live is not None:
            live.stop()
            _say_dropped(live.dropped)
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
    if scratch is not None:
        report.pop("recording", None)
    if args.report is not None and record is not None and record.exists():
        _write_view(record, Path(args.report) / "view.html")
    if args.json:
        print(json.dumps(report, indent=2))
    elif not args.quiet:
        _summary(report)
    return EXIT_OK if report["success"] else EXIT_FAILURE


def _say_dropped(dropped: dict) -> None:
    """One warning line when the live view left something out (the mission never waits for it)."""
    if dropped["ticks"] or dropped["clients"]:
        import logging

        logging.getLogger("mission.run").warning(
            "--serve: the live view dropped %d ticks (%d messages) it could not keep up with and %d clients that "
            "stopped reading (a flight recording, --record or --report, has every tick)", dropped["ticks"], dropped["messages"], dropped["clients"])


def _write_view(record: Path, out: Path) -> None:
    """The report directory's view.html (``mission view``); a recording it cannot read is said in one
    line on stderr, the mission's own outcome stands."""
    from mission.flight.reading import RecordingError
    from mission.web.page import write_view

    try:
        write_view(record, out)
    except (RecordingError, OSError) as exc:
        import logging

        logging.getLogger("mission.run").warning("%s: no web view written (%s)", out, exc)


def _run(args, world, record, live, params, mission=None) -> dict:
    import logging

    from mission import logs
    from mission.run import run_mission

    log = logging.getLogger("mission.run")
    state = {"last": -1.0}

    with logs.progress("starting", world.time_budget, columns=_status_columns()) as bar:
        def status(s):
            c = s["confirmed"]
            if bar.shown:  # the live display on a terminal: sim time against the budget, the job, the counts
                bar.update(completed=s["sim_time"], description=s["phase"],
                           note=f"faces {c['faces']}  rings {c['rings']}  wells {c['cylinders']}")
                return
            # elsewhere (a pipe, a log file): a status line every 30 s of simulated time (INFO)
            if s["sim_time"] - state["last"] < 1.0 and s["outcome"] is None:
                return
            state["last"] = s["sim_time"]
            if int(s["sim_time"]) % 30 == 0 or s["outcome"] is not None:
                log.info("t=%6.1f s  %s  faces %d  rings %d  wells %d", s["sim_time"], s["phase"], c["faces"],
                         c["rings"], c["cylinders"])

        progress = status if not args.quiet else None
        return run_mission(world, seed=args.seed, noise=args.noise, gui=args.gui, faults=args.faults,
                           report_dir=Path(args.report) if args.report else None, progress=progress, record=record,
                           listener=live, params=params, substitute=args.rules, mission=mission)


def _status_columns():
    """The live status of ``mission run``: the running job, sim time against the budget, counts."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    return (TextColumn("{task.description:<22.22}"), BarColumn(bar_width=24),
            TextColumn("t={task.completed:6.1f} of {task.total:.0f} s"), TextColumn("{task.fields[note]}"),
            TimeElapsedColumn())


def _summary(report: dict, console=None) -> None:
    from rich.console import Console

    from mission.tables import FitTable, fit_table

    console = console or Console()
    console.print()
    ok = report["success"]
    console.print(f"[bold {'green' if ok else 'red'}]{'SUCCESS' if ok else 'FAILURE'}[/]: {report['reason']}")
    t = FitTable(show_header=False, box=None)
    st = report["story"]
    rows = [("world", report["world"]), ("sim time", f"{report['sim_time_s']:.1f} s of {report['time_budget_s']:.0f} s"),
            ("wall time", f"{report['wall_time_s']:.1f} s (real-time factor {report['real_time_factor']})"),
            ("distance", f"{report['distance_m']:.1f} m, {report['collisions']} collisions"),
            ("woman", f"{st['woman']} (favourite colour {st['favourite_colour']})"),
            ("coin in her well", str(st["coin_in_well"])), ("ring held", str(st["ring_held_colour"])),
            ("her answer", str(st["final_answer"]))]
    if report.get("substituted"):  # not the mission as it is: say which nodes were stand-ins
        subs = report["substituted"]
        rows.append(("substituted", f"{len(subs)} nodes ({', '.join(sorted({was for _, was, _ in subs}))}) by --substitute"))
    for k, v in rows:
        t.add_row(k, v)
    console.print(t)
    p = fit_table("objects", "true", "confirmed", "matched", "false", "missed", "median err (m)", "label acc")
    for kind, e in report["perception"].items():
        acc = e.get("identity_accuracy", e.get("colour_accuracy"))
        p.add_row(kind, str(e["true"]), str(e["confirmed"]), str(e["matched"]), str(e["false"]), str(e["missed"]),
                  "-" if e["position_error_median_m"] is None else f"{e['position_error_median_m']:.3f}",
                  "-" if acc is None else f"{acc:.0%}")
    console.print(p)
