"""``mission params``: the robot's parameters with their defaults, as a parameter file; and the
``--params FILE`` option of the commands that build a mission (``mission.params``)."""

from __future__ import annotations

import sys

EXIT_OK = 0


def add_params_parser(sub) -> None:
    p = sub.add_parser("params", help="print the robot's parameters with their defaults (a parameter file)",
                       description="Print every robot-side parameter (particle filter, costmap, planners, follower, "
                                   "approach, arm, localization, exploration, detectors, robustifier, run loop) with "
                                   "the value the mission uses, as a YAML parameter file. Give any part of it to "
                                   "--params FILE (run, eval, bench mission, perceive): what it leaves out keeps "
                                   "these values.")
    p.add_argument("--no-comments", action="store_true", help="values only (no comments)")
    p.add_argument("--check", metavar="FILE.yaml", help="check a parameter file instead (exit 2 with one line "
                                                        "naming the key on any problem)")
    p.set_defaults(func=cmd_params)


def add_params_option(parser) -> None:
    """``--params FILE.yaml`` on a command that builds a mission."""
    parser.add_argument("--params", metavar="FILE.yaml",
                        help="robot parameters: a YAML file like `mission params` prints, any part of it "
                             "(README: Parameters)")


def load_params_arg(args):
    """The ``--params`` file checked and loaded (a ``mission.params.MissionParams``), None without."""
    path = getattr(args, "params", None)
    if path is None:
        return None
    from mission.params import load_file

    return load_file(path)


def cmd_params(args) -> int:
    from mission.params import dump, load_file

    if args.check is not None:
        load_file(args.check, "--check")
        print(f"{args.check}: valid parameter file")
        return EXIT_OK
    sys.stdout.write(dump(comments=not args.no_comments))
    return EXIT_OK
