"""What every ``mission`` command shares: exit codes, the one-line input error, the argument
parser class, output path checks, world arguments.

Every bad input ends the same way: one line ``mission: error: <file or argument>: <what was
expected>`` on stderr, exit status 2, no traceback, nothing half-written.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2
_LEVEL_PREFIX = "_output@"  # namespace attributes of -v/-q, one per parser level


class InputError(Exception):
    """Bad input found by the CLI itself (an argument); printed as one line, exit 2."""


def one_line(text: str) -> str:
    """An error message as one printable line: newlines and other control characters escaped."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in str(text))


class _Count(argparse.Action):
    """``-v``: one more step of verbosity (``-vv``: two). Stored per parser level (``mission -v run
    -v`` counts twice: argparse copies a subcommand's values over its parent's)."""

    def __init__(self, option_strings, dest, **kw):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, getattr(namespace, self.dest, 0) + 1)


class Parser(argparse.ArgumentParser):
    """argparse, but every error is one line naming the subcommand, exit 2; every parser (command
    and subcommand) takes ``-v``/``-q`` (``args.verbose``: -1 with -q, else the number of -v;
    ``args.quiet``: -q given; see ``mission.logs``)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        level = f"{_LEVEL_PREFIX}{self.prog}"
        g = self.add_argument_group("output")
        g.add_argument("-v", "--verbose", action=_Count, dest=level + ":v",
                       help="more on stderr: -v info lines and the robot's events live, -vv debug")
        g.add_argument("-q", "--quiet", action="store_const", const=1, default=argparse.SUPPRESS, dest=level + ":q",
                       help="errors only on stderr: no progress, no info lines (run: no summary table either)")

    def parse_known_args(self, args=None, namespace=None):
        namespace, rest = super().parse_known_args(args, namespace)
        # every level's -v/-q (a subcommand's are copied into its parent's namespace): summed here
        levels = {k: v for k, v in vars(namespace).items() if k.startswith(_LEVEL_PREFIX)}
        quiet = any(k.endswith(":q") for k in levels)
        namespace.quiet = quiet
        namespace.verbose = -1 if quiet else sum(v for k, v in levels.items() if k.endswith(":v"))
        return namespace, rest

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
        _probe(option, arg, out.parent)
    except OSError as exc:  # a name too long, ...
        raise InputError(f"{option} {arg}: unusable path ({exc.strerror})") from None
    return out


def _probe(option: str, arg: str, where: Path) -> None:
    """Can files be made in the directory ``where``? A temporary directory is made there and
    removed again (``os.access`` says yes to root on /proc and on a read-only mount): InputError
    when it cannot be, before anything is written."""
    import tempfile

    try:
        os.rmdir(tempfile.mkdtemp(prefix=".mission-probe-", dir=where))
    except OSError as exc:
        raise InputError(f"{option} {arg}: cannot write in {where} ({exc.strerror or exc})") from None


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
        if above.is_dir():
            _probe(option, arg, above)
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


def resolve_world_path(arg: str) -> Path:
    """``default`` is the bundled default world; anything else a path to a world file."""
    if arg == "default":
        from sim.assets import default_world_path

        return default_world_path()
    return Path(arg)


def resolve_map_path(arg: str) -> Path:
    """``default`` is the bundled default world's map; anything else a path to a map_server YAML."""
    if arg == "default":
        from sim.assets import default_map_path

        return default_map_path()
    return Path(arg)


def load_world_arg(arg: str):
    import logging
    import time

    from sim.world_file import load_world

    t0 = time.perf_counter()
    world = load_world(resolve_world_path(arg))
    logging.getLogger("mission.world").debug("%s: loaded in %.2f s (%dx%d cells)", world.path,
                                             time.perf_counter() - t0, world.grid.cols, world.grid.rows)
    return world


def has_display() -> bool:
    """A screen to open a window on."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform in ("darwin", "win32")
