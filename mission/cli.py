"""The ``mission`` command line.

Every bad input ends the same way: one line ``mission: error: <file or argument>: <what was
expected>`` on stderr, exit status 2, no traceback, nothing half-written.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from mission.commands.common import (EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, InputError, Parser, check_output_dir,
                                     check_output_file, has_display, load_world_arg, one_line, resolve_map_path)
from navigation.grid import MapError

def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("gargamel-mission")
    except PackageNotFoundError:  # running from a source tree
        return "0.1.0+src"


# ------------------------------------------------------------------------------------ commands


def cmd_world_validate(args) -> int:
    from mission.reachability import check_reachability

    world = load_world_arg(args.file)
    n = len(world.people), len(world.rings), len(world.cylinders), len(world.posters)
    # reachability is a warning here (the world is valid); `world check` counts it in the story
    warnings = list(check_reachability(world).unreachable().values())
    if args.json:
        import json

        print(json.dumps({"file": str(world.path), "valid": True, "name": world.name,
                          "grid": {"cols": world.grid.cols, "rows": world.grid.rows,
                                   "resolution": world.grid.resolution},
                          "people": n[0], "rings": n[1], "cylinders": n[2], "posters": n[3],
                          "warnings": warnings}, indent=2))
        return EXIT_OK
    for w in warnings:
        print(f"mission: warning: {w}", file=sys.stderr)
    print(f"{world.path}: valid ({world.grid.cols}x{world.grid.rows} cells at {world.grid.resolution:g} m; "
          f"{n[0]} people, {n[1]} rings, {n[2]} cylinders, {n[3]} posters)")
    return EXIT_OK


def cmd_world_render(args) -> int:
    from mission.render import render_world

    world = load_world_arg(args.file)
    out = Path(args.output)
    if out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise InputError(f"-o {args.output}: expected a .png, .svg or .pdf file name")
    check_output_file("-o", args.output)
    render_world(world, out)
    print(f"wrote {out}")
    return EXIT_OK


def cmd_world_generate(args) -> int:
    from mission.reachability import story_reachable
    from sim.generator import HardParams, generate_map_world, generate_world

    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    if args.region is not None and args.map is None:
        raise InputError(f"--region {args.region}: only with --map")
    if args.map is None:
        out = check_output_dir("-o", args.output)
        path = generate_world(args.seed, out, hard=HardParams() if args.hard else None, accept=story_reachable)
    else:
        # the map and the region are checked (WorldError, exit 2) before anything is written
        from sim.generator.maps import crop_grid, load_map, parse_region

        map_path = resolve_map_path(args.map)  # 'default': the bundled world's map
        box = parse_region(args.region) if args.region is not None else None
        crop_grid(load_map(map_path), box, text=args.region)
        out = check_output_dir("-o", args.output)
        path = generate_map_world(map_path, args.seed, out, region=args.region, hard=args.hard,
                                  accept=story_reachable).path
    print(str(path))
    return EXIT_OK


def cmd_world_check(args) -> int:
    from mission.reachability import check_reachability
    from sim.solvability import check_story

    world = load_world_arg(args.file)
    reach = check_reachability(world)
    result = check_story(world, unreachable=reach.unreachable())
    if args.json:
        print(json.dumps({**result.to_dict(), "reachability": reach.to_dict()}, indent=2))
    else:
        print(result.summary())
        print(reach.summary())
    return EXIT_OK if result.solvable else EXIT_FAILURE


def cmd_world_schema(args) -> int:
    from sim.world_spec import world_schema

    text = json.dumps(world_schema(), indent=2) + "\n"
    if args.output is None:
        sys.stdout.write(text)
        return EXIT_OK
    out = check_output_file("-o", args.output)
    try:
        out.write_text(text)
    except OSError as exc:
        raise InputError(f"-o {args.output}: cannot write ({exc.strerror})") from None
    print(f"wrote {out}")
    return EXIT_OK


def parse_commands(text: str) -> list[tuple[float, float, float]]:
    """``"v,omega,seconds;..."`` to a list of (v, omega, seconds)."""
    out = []
    for i, part in enumerate(p for p in text.split(";") if p.strip()):
        fields = [f.strip() for f in part.split(",")]
        try:
            if len(fields) != 3:
                raise ValueError
            v, w, t = (float(f) for f in fields)
        except ValueError:
            raise InputError(f"--commands: segment {i + 1} {part.strip()!r}: expected v,omega,seconds (three numbers)") from None
        if not (t >= 0 and t < 1e6):
            raise InputError(f"--commands: segment {i + 1}: expected seconds >= 0, got {t:g}")
        if not (math.isfinite(v) and math.isfinite(w)):
            raise InputError(f"--commands: segment {i + 1} {part.strip()!r}: expected finite v and omega")
        out.append((v, w, t))
    if not out:
        raise InputError("--commands: expected at least one v,omega,seconds segment")
    return out


def cmd_drive(args) -> int:
    from sim.drive import drive

    if args.gui and not has_display():
        raise InputError("--gui: no display to open a window on (DISPLAY is not set); run without --gui")
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    commands = parse_commands(args.commands)
    frames = check_output_dir("--frames", args.frames) if args.frames is not None else None
    world = load_world_arg(args.world)
    from mission.fault_matrix import parse_faults_arg

    parse_faults_arg(args.faults)
    result = drive(world, commands, seed=args.seed, noise=args.noise, frames_dir=frames, gui=args.gui,
                   faults=args.faults)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        t, o = result["true_pose"], result["odometry_pose"]
        print(f"true pose      x={t['x']:.3f} y={t['y']:.3f} yaw={t['yaw']:.3f}")
        print(f"odometry pose  x={o['x']:.3f} y={o['y']:.3f} yaw={o['yaw']:.3f}")
        print(f"contacts {result['contacts']}, frames {result['frames']}, sim time {result['sim_time_s']:.2f} s")
    return EXIT_OK


# ------------------------------------------------------------------------------------ parser


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="mission", description="Gargamel's matchmaker: a behaviour-tree mission executive for a "
                                              "simulated TurtleBot with an RGB-D camera and an arm.")
    p.add_argument("--version", action="version", version=f"mission {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    w = sub.add_parser("world", help="validate, render, generate and check world files; their schema",
                       description="World files (format 1): validate, render, generate, check; the JSON Schema.")
    wsub = w.add_subparsers(dest="world_command", metavar="SUBCOMMAND", parser_class=Parser)
    v = wsub.add_parser("validate", help="load and validate a world file",
                        description="Load a world file and check every rule of the format; exit 2 with one line naming the key on any problem.")
    v.add_argument("file", help="world YAML file, or 'default' for the bundled world")
    v.add_argument("--json", action="store_true", help="print the result as JSON")
    v.set_defaults(func=cmd_world_validate)
    r = wsub.add_parser("render", help="draw a top-down picture of a world",
                        description="Top-down picture: walls, faces with names, rings and cylinders in their colours, posters, robot start.")
    r.add_argument("file", help="world YAML file, or 'default'")
    r.add_argument("-o", "--output", required=True, help="output picture (.png, .svg or .pdf)")
    r.set_defaults(func=cmd_world_render)
    g = wsub.add_parser("generate", help="write a random valid world from a seed",
                        description="Write a random, valid, solvable RInS-like arena (map PGM + YAML + world YAML) into "
                                    "a directory; with --map, the story placed on any ROS map_server map (the map, "
                                    "cropped to --region, is written beside the world). Same arguments, same bytes.")
    g.add_argument("--seed", type=int, required=True, help="random seed (integer)")
    g.add_argument("-o", "--output", required=True, help="output directory (created if missing)")
    g.add_argument("--map", metavar="MAP.yaml",
                   help="place the story on this map_server map (YAML + PGM/PNG) instead of a random arena; the time "
                        "budget comes from the reachable free area: max(900, ceil(11.6 * m^2 / 10) * 10) s")
    g.add_argument("--region", metavar="X0,Y0,X1,Y1",
                   help="with --map: only this box of the map (metres, map frame; the written map is cropped to it "
                        "and keeps the map frame; where the cut runs through free floor it becomes a wall)")
    g.add_argument("--hard", action="store_true",
                   help="hard placements: half of the objects on pillars and posts, in corners, at wall ends and door "
                        "frames, beside clutter, wells in narrow passages (without --map: an arena with posts); "
                        "with --map and without --hard 30%% of them")
    g.set_defaults(func=cmd_world_generate)
    c = wsub.add_parser("check", help="say whether the story of a world has a solution",
                        description="Say whether the story has a solution (a matching, approved, willing woman whose favourite colour has a ring and a well), and which; every face, ring and well the robot cannot reach from its start (no pose in front of a face within hearing, no pick pose, no toss pose on the costmap it will use) is named and counts as absent. Exit 0 if it has, 1 if not.")
    c.add_argument("file", help="world YAML file, or 'default'")
    c.add_argument("--json", action="store_true", help="print JSON")
    c.set_defaults(func=cmd_world_check)
    sc = wsub.add_parser("schema", help="print the JSON Schema of world files (for editors)",
                        description="Print the JSON Schema (draft-07) of world files, generated from the table the "
                                    "validator checks with, for the YAML language server in editors: put "
                                    "'# yaml-language-server: $schema=world.schema.json' at the top of a world file. "
                                    "Rules that need the map or compare items (free space, walls, overlaps, unique "
                                    "names) are checked by 'mission world validate' only.")
    sc.add_argument("-o", "--output", help="write the schema to this file instead of printing it")
    sc.set_defaults(func=cmd_world_schema)

    d = sub.add_parser("drive", help="drive the robot open loop and report poses and frames",
                       description="Drive the simulated robot open loop with velocity commands; optionally save RGB and depth frames.")
    d.add_argument("--world", default="default", help="world YAML file, or 'default' (default)")
    d.add_argument("--commands", required=True, help='"v,omega,seconds;..." in m/s, rad/s, s')
    d.add_argument("--frames", help="directory for rgb_NNNN.png and depth_NNNN.png (depth: 16-bit, millimetres)")
    d.add_argument("--seed", type=int, default=0, help="random seed for sensor noise (default 0)")
    d.add_argument("--noise", choices=("none", "default", "harsh"), default="default", help="sensor noise profile")
    d.add_argument("--gui", action="store_true", help="open a pybullet window (needs a display)")
    d.add_argument("--faults", default="none", metavar="SPEC", help="simulator faults (as for mission run; default none)")
    d.add_argument("--json", action="store_true", help="print JSON")
    d.set_defaults(func=cmd_drive)

    from mission.bench import add_bench_parser
    from mission.commands.plan import add_plan_parser
    from mission.commands.eval import add_eval_parser
    from mission.commands.run import add_run_parser

    from mission.commands.params import add_params_parser

    add_run_parser(sub)
    from mission.commands.nodes import add_nodes_parser

    add_nodes_parser(sub)
    add_params_parser(sub)
    add_eval_parser(sub)
    add_plan_parser(sub)
    add_bench_parser(sub)

    from mission.commands.perceive import add_perceive_parser

    add_perceive_parser(sub)
    from mission.commands.flight import add_parsers as add_flight_parsers

    add_flight_parsers(sub)
    from mission.commands.view import add_view_parser

    add_view_parser(sub)
    from mission.commands.export import add_export_parser

    add_export_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    from sim.generator import GenerationError
    from sim.world import WorldError

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        # `mission`, `mission world` or `mission bench` alone: that command's help, exit 2
        group = parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction) and args.command in action.choices:
                group = action.choices[args.command]
        group.print_help()
        return EXIT_BAD_INPUT
    from mission import logs

    logs.setup(args.verbose)
    try:
        return int(args.func(args) or 0)
    except (WorldError, MapError, InputError) as exc:
        print(f"mission: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except GenerationError as exc:  # the generator gave up (bounded retries): not bad input
        print(f"mission: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("mission: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the output went into `head` or a pager that quit: not an error
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
