"""``--mission FILE.xml|NAME`` (run, tree) and ``mission nodes``: the mission file, checked
before anything runs (a bad one: one line naming the file, the line and what was expected, exit
2), and the node library it is written with."""

from __future__ import annotations

import json
from pathlib import Path

from mission.commands.common import EXIT_OK, InputError


def add_mission_option(parser) -> None:
    parser.add_argument("--mission", metavar="FILE.xml|NAME", default=None,
                        help="the mission: a BehaviorTree.CPP v4 XML file, or the name of one in missions/ "
                             "(default: matchmaker)")


def load_mission_arg(value: str | None) -> Path:
    """The mission file of ``--mission``, checked against the node library (``InputError``: one line)."""
    from mission.tree import mission_file
    from story.nodes import library
    from story.treefile import TreeFileError, check

    path = mission_file(value)
    try:
        check(path, library())
    except TreeFileError as exc:
        raise InputError(str(exc)) from None
    return path


def add_nodes_parser(sub) -> None:
    n = sub.add_parser("nodes", help="list the node library (the node types a mission file can use)",
                       description="Every node type of the library: BT.CPP's control nodes and the story's "
                                   "conditions and actions, with their ports (direction, type, default, description).")
    n.add_argument("--json", action="store_true", help="print JSON")
    n.set_defaults(func=cmd_nodes)


def cmd_nodes(args) -> int:
    from mission.btcpp_export import nodes_json, nodes_table
    from story.nodes import library

    if args.json:
        print(json.dumps(nodes_json(library()), indent=2))
    else:
        print(nodes_table(library()), end="")
    return EXIT_OK
