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

from navigation.grid import MapError

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


class InputError(Exception):
    """Bad input found by the CLI itself (an argument); printed as one line, exit 2."""


def one_line(text: str) -> str:
    """An error message as one printable line: newlines and other control characters escaped."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in str(text))


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors: one line, exit 2, naming the subcommand
        sub = self.prog.partition(" ")[2]
        self.exit(EXIT_BAD_INPUT, f"mission: error: {one_line(f'{sub}: ' if sub else '')}{one_line(message)}\n")

    def _get_values(self, action, arg_strings):
        # Python < 3.13 drops the value of `--seed=--` ('--' is stripped as the end of options) and
        # hands the command an empty list instead of an int or a path: refuse it here
        if action.option_strings and action.nargs is None and arg_strings == ["--"]:
            raise argparse.ArgumentError(action, "expected one argument")
        return super()._get_values(action, arg_strings)


def check_output_file(option: str, arg: str) -> Path:
    """An output file argument: a usable name whose directory exists, not a directory itself."""
    out = _usable_path(option, arg)
    try:
        if out.is_dir():
            raise InputError(f"{option} {arg}: expected a file name, got a directory")
        if not out.parent.exists():
            raise InputError(f"{option} {arg}: directory {out.parent} does not exist")
        if not out.parent.is_dir():
            raise InputError(f"{option} {arg}: {out.parent} is not a directory")
    except OSError as exc:  # a name too long, ...
        raise InputError(f"{option} {arg}: unusable path ({exc.strerror})") from None
    return out


def check_output_dir(option: str, arg: str) -> Path:
    """An output directory argument: a directory, or a name that can be created (``mkdir -p``)."""
    out = _usable_path(option, arg)
    try:
        if out.exists() and not out.is_dir():
            raise InputError(f"{option} {arg}: exists and is not a directory")
        above = out.parent
        while not above.exists() and above != above.parent:
            above = above.parent
        if above.exists() and not above.is_dir():
            raise InputError(f"{option} {arg}: {above} is not a directory")
    except OSError as exc:
        raise InputError(f"{option} {arg}: unusable path ({exc.strerror})") from None
    return out


def _usable_path(option: str, arg: str) -> Path:
    if not arg or "\0" in arg:
        raise InputError(f"{option} {arg!r}: expected a path (no empty name, no NUL character)")
    try:
        os.fsencode(arg)
    except UnicodeError:
        raise InputError(f"{option} {arg!r}: expected a path the file system can encode") from None
    return Path(arg)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("gargamel-mission")
    except PackageNotFoundError:  # running from a source tree
        return "0.1.0+src"


def resolve_world_path(arg: str) -> Path:
    """``default`` is the bundled default world; anything else a path to a world file."""
    if arg == "default":
        from sim.assets import default_world_path

        return default_world_path()
    return Path(arg)


def load_world_arg(arg: str):
    from sim.world import load_world

    return load_world(resolve_world_path(arg))


# ------------------------------------------------------------------------------------ commands


def cmd_world_validate(args) -> int:
    world = load_world_arg(args.file)
    n = len(world.people), len(world.rings), len(world.cylinders), len(world.posters)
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
    from sim.generator import generate_world

    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    out = check_output_dir("-o", args.output)
    path = generate_world(args.seed, out)
    print(str(path))
    return EXIT_OK


def cmd_world_check(args) -> int:
    from sim.story import check_story

    world = load_world_arg(args.file)
    result = check_story(world)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(result.summary())
    return EXIT_OK if result.solvable else EXIT_FAILURE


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

    if args.gui and not _has_display():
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


def _has_display() -> bool:
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform in ("darwin", "win32")


# ------------------------------------------------------------------------------------ parser


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mission", description="Gargamel's matchmaker: a behaviour-tree mission executive for a "
                                              "simulated TurtleBot with an RGB-D camera and an arm.")
    p.add_argument("--version", action="version", version=f"mission {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    w = sub.add_parser("world", help="validate, render, generate and check world files",
                       description="World files (format 1): validate, render, generate, check.")
    wsub = w.add_subparsers(dest="world_command", metavar="SUBCOMMAND", parser_class=_Parser)
    v = wsub.add_parser("validate", help="load and validate a world file",
                        description="Load a world file and check every rule of the format; exit 2 with one line naming the key on any problem.")
    v.add_argument("file", help="world YAML file, or 'default' for the bundled world")
    v.set_defaults(func=cmd_world_validate)
    r = wsub.add_parser("render", help="draw a top-down picture of a world",
                        description="Top-down picture: walls, faces with names, rings and cylinders in their colours, posters, robot start.")
    r.add_argument("file", help="world YAML file, or 'default'")
    r.add_argument("-o", "--output", required=True, help="output picture (.png, .svg or .pdf)")
    r.set_defaults(func=cmd_world_render)
    g = wsub.add_parser("generate", help="write a random valid world from a seed",
                        description="Write a random, valid, solvable RInS-like arena (map PGM + YAML + world YAML) into a directory.")
    g.add_argument("--seed", type=int, required=True, help="random seed (integer)")
    g.add_argument("-o", "--output", required=True, help="output directory (created if missing)")
    g.set_defaults(func=cmd_world_generate)
    c = wsub.add_parser("check", help="say whether the story of a world has a solution",
                        description="Say whether the story has a solution (a matching, approved, willing woman whose favourite colour has a ring and a well), and which. Exit 0 if it has, 1 if not.")
    c.add_argument("file", help="world YAML file, or 'default'")
    c.add_argument("--json", action="store_true", help="print JSON")
    c.set_defaults(func=cmd_world_check)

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
    from mission.plan_cmd import add_plan_parser
    from mission.eval_cmd import add_eval_parser
    from mission.run_cmd import add_run_parser

    add_run_parser(sub)
    add_eval_parser(sub)
    add_plan_parser(sub)
    add_bench_parser(sub)

    from mission.perceive_cmd import add_perceive_parser

    add_perceive_parser(sub)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
