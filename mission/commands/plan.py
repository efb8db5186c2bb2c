"""``mission plan``: plan a path on a map_server map with the grid or the lattice planner.

Exit 0 with the path; 1 when no path exists (the typed reason is printed); 2 on bad input
(unreadable map, malformed pose, ...), as every ``mission`` command.
"""

from __future__ import annotations

import json
import math
import re
import sys
from contextlib import contextmanager

from mission.commands.common import EXIT_FAILURE, EXIT_OK, InputError, resolve_map_path

MAX_COORD = 1e6  # metres: farther is a typo (and has no grid cell index)
DEFAULT_HEADINGS = 16  # the lattice planner's, when --headings is not given


def parse_pose(text: str, option: str) -> tuple[float, float, float]:
    """``"x,y,yaw"`` (metres, metres, radians) to a tuple; InputError naming ``option``."""
    fields = [f.strip() for f in text.split(",")]
    try:
        if len(fields) != 3:
            raise ValueError
        x, y, yaw = (float(f) for f in fields)
    except ValueError:
        raise InputError(f"{option} {text!r}: expected x,y,yaw (three numbers: metres, metres, radians)") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise InputError(f"{option} {text!r}: expected finite numbers")
    if abs(x) > MAX_COORD or abs(y) > MAX_COORD:
        raise InputError(f"{option} {text!r}: expected x and y within +-{MAX_COORD:g} m")
    return x, y, yaw


@contextmanager
def compile_timer():
    """Seconds numba spends compiling inside the ``with`` (``.seconds``; 0 when everything came
    from its cache). Loading cached code is not compiling."""
    class Seconds:
        seconds = 0.0

    out = Seconds()
    try:
        from numba.core import event
    except ImportError:  # no numba events: nothing to tell apart
        yield out
        return

    def done(total: float) -> None:
        out.seconds += total

    with event.install_timer("numba:compile", done):
        yield out


def _make_planner(kind: str, costmap, headings: int):
    from navigation.lattice import LatticeParams, LatticePlanner
    from navigation.planner2d import GridPlanner

    return GridPlanner(costmap) if kind == "grid" else LatticePlanner(costmap, params=LatticeParams(headings=headings))


def warm_up(kind: str, headings: int) -> None:
    """Plan once across a tiny empty room with the same planner, so that numba compiles its code
    (or loads it from the cache) before the real plan's clock starts."""
    import numpy as np

    from navigation.costmap import inflate
    from navigation.errors import PlanningError
    from navigation.grid import OCCUPIED, OccupancyGrid

    data = np.zeros((24, 24), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = OCCUPIED
    planner = _make_planner(kind, inflate(OccupancyGrid(data=data, resolution=0.05, origin=(0.0, 0.0, 0.0))), headings)
    try:
        planner.plan((0.45, 0.45, 0.0), (0.75, 0.75, math.pi / 2))
    except PlanningError:
        pass


def cmd_plan(args) -> int:
    from navigation import numba_cache_dir
    from navigation.costmap import inflate
    from navigation.errors import PlanningError
    from navigation.grid import OccupancyGrid

    if args.headings is not None and args.planner != "lattice":
        raise InputError(f"--headings {args.headings}: expected only with --planner lattice "
                         f"(the {args.planner} planner plans positions, not headings)")
    headings = DEFAULT_HEADINGS if args.headings is None else args.headings
    start = parse_pose(args.start, "--start")
    goal = parse_pose(args.goal, "--goal")
    grid = OccupancyGrid.from_map_server(resolve_map_path(args.map))
    with compile_timer() as before:  # compilation (first run only) is not planning time
        costmap = inflate(grid)
        warm_up(args.planner, headings)
    planner = _make_planner(args.planner, costmap, headings)
    try:
        with compile_timer() as during:  # whatever the warm-up did not reach
            path = planner.plan(start, goal)
    except PlanningError as exc:
        if args.json:
            print(json.dumps({"ok": False, "planner": args.planner, "reason": exc.reason,
                              "error": type(exc).__name__, "message": str(exc)}, indent=2))
        print(f"mission: no path: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    compile_s = before.seconds + during.seconds
    planning_s = max(0.0, path.planning_time_s - during.seconds)
    if args.json:
        print(json.dumps({"ok": True, **path.to_dict(), "planning_time_s": planning_s, "compile_time_s": compile_s},
                         indent=2))
    else:
        note = ""
        if compile_s >= 1.0:  # a first run: the planner's code compiled, cached for the next runs
            note = f" (+ {compile_s:.1f} s compiling the planner's code, once: now cached in {numba_cache_dir()})"
        elif compile_s > 0:  # numba's object-mode clock block is compiled in every process
            note = f" (+ {compile_s:.2f} s compiling)"
        print(f"{path.planner}: {len(path)} poses, length {path.length():.3f} m, cost {path.cost:.3f}, "
              f"{path.expansions} expansions, {planning_s * 1e3:.1f} ms{note}")
        for x, y, yaw in path.poses:
            print(f"{x:.4f} {y:.4f} {yaw:.4f}")
    return EXIT_OK


def add_plan_parser(sub) -> None:
    """Add the ``plan`` subcommand to the ``mission`` subparsers."""
    p = sub.add_parser("plan", help="plan a path on a map with the grid or lattice planner",
                       description="Plan a path on a map_server map (YAML + PGM). Prints the poses (x, y, yaw in "
                                   "metres and radians, map frame), the cost, the expansions and the planning time. "
                                   "Exit 1 when no path exists, with the reason.")
    # let "-2.2,-0.1,0" be a pose value rather than an unknown option (argparse only knows "-2.2")
    p._negative_number_matcher = re.compile(r"^-\d*\.?\d+([eE][-+]?\d+)?(,.*)?$")
    p.add_argument("--map", required=True, help="map_server YAML file, or 'default' for the bundled world's map")
    p.add_argument("--start", required=True, help="start pose x,y,yaw (metres, radians)")
    p.add_argument("--goal", required=True, help="goal pose x,y,yaw (metres, radians)")
    p.add_argument("--planner", choices=("grid", "lattice"), default="lattice", help="planner (default lattice)")
    p.add_argument("--headings", type=int, choices=(8, 16), default=None,
                   help=f"lattice headings (default {DEFAULT_HEADINGS}; with --planner lattice only)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_plan)
