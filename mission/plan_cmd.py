"""``mission plan``: plan a path on a map_server map with the grid or the lattice planner.

Exit 0 with the path; 1 when no path exists (the typed reason is printed); 2 on bad input
(unreadable map, malformed pose, ...), as every ``mission`` command.
"""

from __future__ import annotations

import json
import math
import re
import sys

from mission.cli import EXIT_FAILURE, EXIT_OK, InputError

MAX_COORD = 1e6  # metres: farther is a typo (and has no grid cell index)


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


def cmd_plan(args) -> int:
    from navigation.costmap import inflate
    from navigation.errors import PlanningError
    from navigation.grid import OccupancyGrid
    from navigation.lattice import LatticeParams, LatticePlanner
    from navigation.planner2d import GridPlanner

    start = parse_pose(args.start, "--start")
    goal = parse_pose(args.goal, "--goal")
    grid = OccupancyGrid.from_map_server(args.map)
    costmap = inflate(grid)
    if args.planner == "grid":
        planner = GridPlanner(costmap)
    else:
        planner = LatticePlanner(costmap, params=LatticeParams(headings=args.headings))
    try:
        path = planner.plan(start, goal)
    except PlanningError as exc:
        if args.json:
            print(json.dumps({"ok": False, "planner": args.planner, "reason": exc.reason,
                              "error": type(exc).__name__, "message": str(exc)}, indent=2))
        print(f"mission: no path: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    if args.json:
        print(json.dumps({"ok": True, **path.to_dict()}, indent=2))
    else:
        print(f"{path.planner}: {len(path)} poses, length {path.length():.3f} m, cost {path.cost:.3f}, "
              f"{path.expansions} expansions, {path.planning_time_s * 1e3:.1f} ms")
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
    p.add_argument("--map", required=True, help="map_server YAML file")
    p.add_argument("--start", required=True, help="start pose x,y,yaw (metres, radians)")
    p.add_argument("--goal", required=True, help="goal pose x,y,yaw (metres, radians)")
    p.add_argument("--planner", choices=("grid", "lattice"), default="lattice", help="planner (default lattice)")
    p.add_argument("--headings", type=int, choices=(8, 16), default=16, help="lattice headings (default 16)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_plan)
