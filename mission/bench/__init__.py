"""``mission bench``: benchmarks with their baselines measured in the same run, one module each.

``planners``, ``localization``, ``exploration``, ``lattice_goals``, ``perception`` and ``mission``
each hold one subcommand (its parser, ``cmd_bench_*`` and the baselines it compares against);
``common`` what more than one of them uses.
"""

from __future__ import annotations

from mission.bench import exploration, lattice_goals, localization, perception, planners
from mission.bench import mission as mission_bench
from mission.commands.common import Parser


def add_bench_parser(sub) -> None:
    """Add the ``bench`` subcommand and its subcommands to the ``mission`` subparsers."""
    b = sub.add_parser("bench", help="benchmarks", description="Benchmarks of the navigation and perception code.")
    bsub = b.add_subparsers(dest="bench_command", metavar="SUBCOMMAND", parser_class=Parser)
    for module in (planners, localization, exploration, lattice_goals, perception, mission_bench):
        module.add_parser(bsub)
