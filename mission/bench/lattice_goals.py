"""``mission bench lattice-goals``: in the simulator, fine approaches to poses beside walls as the
ring pick needs them (0.40-0.42 m from a wall surface, the right side to the wall): lattice
plan on the inflated map, pure pursuit along it, then the final-pose controller within 0.25 m
(as behaviours/motion.py's Approach does in fine mode), all on the particle filter's estimate;
scored by the TRUE final pose and the wall contacts.
"""

from __future__ import annotations

import json
import math
import statistics

from mission.commands.common import EXIT_OK, InputError, resolve_world_path
from robot_api.geometry import wrap_angle

LG_XY_CM, LG_YAW_DEG, LG_RATE = 2.0, 2.0, 0.95


def _square_distances(grid, occ_rc, x, y):
    """Exact distances (m) from (x, y) to the squares of the occupied cells ``occ_rc`` (k, 2),
    and the nearest points on them."""
    import numpy as np

    cx, cy = grid.cell_to_world(occ_rc[:, 0], occ_rc[:, 1])
    h = grid.resolution / 2
    qx = np.clip(x, cx - h, cx + h)
    qy = np.clip(y, cy - h, cy + h)
    return np.hypot(x - qx, y - qy), qx, qy


def lattice_goal_tasks(world, n, rng, *, dmin=0.40, dmax=0.42, start_min=1.0, start_max=3.0,
                       obstacle_margin=0.7, max_tries=20000):
    """``n`` (start, goal) pairs: goals 0.40-0.42 m from the nearest wall surface, facing along
    the wall with it on the right; starts 1-3 m away with random headings; each pair has a lattice
    plan. Returns ``(tasks, planning_grid)``: the planning grid has the cylinders marked."""
    import numpy as np
    from scipy import ndimage

    from navigation.costmap import inflate
    from navigation.errors import PlanningError
    from navigation.grid import OCCUPIED, OccupancyGrid
    from navigation.lattice import LatticePlanner

    g = world.grid
    data = g.data.copy()
    rr, cc = np.mgrid[0:g.rows, 0:g.cols]
    wx, wy = g.cell_to_world(rr, cc)
    for cy_ in world.cylinders:  # the wells are not in the static map; the mission marks them
        data[np.hypot(wx - cy_.at[0], wy - cy_.at[1]) <= cy_.radius + g.resolution] = OCCUPIED
    pgrid = OccupancyGrid(data=data, resolution=g.resolution, origin=g.origin)
    cm = inflate(pgrid)
    planner = LatticePlanner(cm)
    occ = np.argwhere(g.occupied)
    wall_d = ndimage.distance_transform_edt(~g.occupied, sampling=g.resolution)
    near_obj = np.zeros(g.shape, dtype=bool)
    for cy_ in world.cylinders:
        near_obj |= np.hypot(wx - cy_.at[0], wy - cy_.at[1]) < obstacle_margin
    band = np.argwhere((wall_d > dmin - 0.05) & (wall_d < dmax + 0.08) & g.free & ~near_obj)
    starts = np.argwhere((cm.distance >= 0.35) & g.free & ~near_obj)
    tasks = []
    tries = 0
    while len(tasks) < n and tries < max_tries:
        tries += 1
        r, c = band[rng.integers(len(band))]
        px, py = g.cell_to_world(r, c)
        px, py = float(px + rng.uniform(-0.5, 0.5) * g.resolution), float(py + rng.uniform(-0.5, 0.5) * g.resolution)
        sel = occ[np.hypot(*(np.array(g.cell_to_world(occ[:, 0], occ[:, 1])) - np.array([[px], [py]]))) < 1.0]
        if len(sel) == 0:
            continue
        d, qx, qy = _square_distances(g, sel, px, py)
        k = int(np.argmin(d))
        nx_, ny_ = (px - qx[k]) / d[k], (py - qy[k]) / d[k]
        target = float(rng.uniform(dmin, dmax))
        gx, gy = float(qx[k] + nx_ * target), float(qy[k] + ny_ * target)
        d2, _, _ = _square_distances(g, sel, gx, gy)
        if not (dmin - 1e-6 <= d2.min() <= dmax + 1e-6):
            continue
        goal = (gx, gy, math.atan2(ny_, nx_) - math.pi / 2)  # the wall on the right
        goal = (gx, gy, wrap_angle(goal[2]))
        gr, gc = g.world_to_cell(gx, gy)
        if near_obj[gr, gc]:
            continue
        for _ in range(50):
            sr, sc = starts[rng.integers(len(starts))]
            sx, sy = g.cell_to_world(sr, sc)
            if start_min <= math.hypot(sx - gx, sy - gy) <= start_max:
                break
        else:
            continue
        start = (float(sx), float(sy), float(rng.uniform(-math.pi, math.pi)))
        try:
            path = planner.plan(start, goal)
        except PlanningError:
            continue
        tasks.append({"start": start, "goal": goal, "wall_distance": float(d2.min()), "path": path})
    return tasks, pgrid, cm


def run_lattice_goal(world, cm, task, seed, *, budget_s=90.0, fine_switch=0.25, feed_period=0.1):
    """One trial: returns the true final errors, the filter's error there, contacts and time."""
    import dataclasses

    import numpy as np

    from navigation.follower import PathExecutor, PurePursuitParams, Status
    from navigation.localization import ParticleFilter
    from sim.simulator import Simulation

    start, goal = task["start"], task["goal"]
    ctrl = PathExecutor(task["path"].poses, goal, params=PurePursuitParams(
        goal_xy_tolerance=0.10, goal_yaw_tolerance=math.radians(8), use_goal_heading=True),
        clearance=cm.clearance_at, final=True, fine_switch=fine_switch)
    with Simulation(dataclasses.replace(world, start=start), seed=seed, noise="default") as sim:
        r = sim.robot
        pf = ParticleFilter(world.grid, np.random.default_rng(seed))
        pf.initialise(start, sigma_xy=0.02, sigma_yaw=math.radians(2))
        pf.predict(r.read_odometry()[-1].pose)
        done = False
        while sim.time < budget_s:
            sim.step(feed_period)
            pf.predict(r.read_odometry()[-1].pose)
            for s in r.read_scans():
                pf.update_scan(s)
            est = pf.estimate()
            cmd = ctrl.step(est, sim.time)
            if cmd is None:  # the final-pose controller takes over
                continue
            if cmd.status is Status.SUCCEEDED:
                done = True
                break
            r.cmd_vel(cmd.v, cmd.omega)
        r.cmd_vel(0.0, 0.0)
        t_done = sim.time
        sim.step(0.3)
        true = sim.truth.robot_pose()
        est = pf.estimate()
        contacts = sim.truth.contacts
    return {"succeeded": done, "time_s": t_done,
            "err_cm": 100 * math.hypot(true[0] - goal[0], true[1] - goal[1]),
            "err_deg": abs(math.degrees(wrap_angle(true[2] - goal[2]))),
            "est_err_cm": 100 * math.hypot(est[0] - true[0], est[1] - true[1]),
            "est_err_deg": abs(math.degrees(wrap_angle(est[2] - true[2]))),
            "ctrl_err_cm": 100 * math.hypot(est[0] - goal[0], est[1] - goal[1]),
            "ctrl_err_deg": abs(math.degrees(wrap_angle(est[2] - goal[2]))),
            "contacts": contacts}


def cmd_bench_lattice_goals(args) -> int:
    import numpy as np

    from sim.assets import default_world_path
    from sim.world_file import load_world

    if args.trials < 1:
        raise InputError(f"--trials {args.trials}: expected at least 1")
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    world = load_world(resolve_world_path(args.world) if args.world is not None else default_world_path())
    tasks, _pgrid, cm = lattice_goal_tasks(world, args.trials, np.random.default_rng(args.seed))
    if len(tasks) < args.trials:
        print(f"only {len(tasks)} of {args.trials} lattice goal tasks found")
    from mission.logs import progress

    rows = []
    with progress("trials", len(tasks)) as bar:
        for i, task in enumerate(tasks):
            res = run_lattice_goal(world, cm, task, seed=args.seed * 1000 + i)
            res.update(trial=i, start=list(task["start"]), goal=list(task["goal"]), wall_distance=task["wall_distance"])
            res["ok"] = bool(res["err_cm"] <= LG_XY_CM and res["err_deg"] <= LG_YAW_DEG and res["contacts"] == 0)
            rows.append(res)
            bar.advance(note=f"{sum(r['ok'] for r in rows)} ok of {len(rows)}")
    for i, res in enumerate(rows):  # after the bar: results go to stdout, the bar to stderr
        if not args.json:
            print(f"  {i:>3}: {'ok  ' if res['ok'] else 'MISS'} true error {res['err_cm']:5.2f} cm {res['err_deg']:5.2f} deg"
                  f" | filter error {res['est_err_cm']:5.2f} cm {res['est_err_deg']:5.2f} deg"
                  f" | on estimate {res['ctrl_err_cm']:5.2f} cm {res['ctrl_err_deg']:5.2f} deg"
                  f" | {res['time_s']:5.1f} s{'' if res['succeeded'] else ' (budget)'} contacts {res['contacts']}")
    n = len(rows)
    rate = sum(r["ok"] for r in rows) / n if n else 0.0
    summary = {"trials": n, "success_rate": rate, "contacts": sum(r["contacts"] for r in rows),
               "median_err_cm": statistics.median(r["err_cm"] for r in rows) if n else None,
               "median_err_deg": statistics.median(r["err_deg"] for r in rows) if n else None,
               "median_filter_err_cm": statistics.median(r["est_err_cm"] for r in rows) if n else None,
               "max_err_cm": max(r["err_cm"] for r in rows) if n else None,
               "max_err_deg": max(r["err_deg"] for r in rows) if n else None}
    if args.json:
        print(json.dumps({"world": world.path, "trials": rows, "summary": summary}, indent=2))
        return EXIT_OK
    print(f"lattice goals beside walls ({world.name}): {n} trials, poses {0.40:.2f}-{0.42:.2f} m from a wall, "
          f"starts 1-3 m away; control on the particle filter's estimate")
    print(f"  within {LG_XY_CM:g} cm and {LG_YAW_DEG:g} deg with no contact: {sum(r['ok'] for r in rows)}/{n} "
          f"({100 * rate:.0f}%); contacts {summary['contacts']}")
    print(f"  true error median {summary['median_err_cm']:.2f} cm {summary['median_err_deg']:.2f} deg, worst "
          f"{summary['max_err_cm']:.2f} cm {summary['max_err_deg']:.2f} deg; filter error median "
          f"{summary['median_filter_err_cm']:.2f} cm")
    print("targets:")
    print(f"  success rate >= {100 * LG_RATE:g}%: {100 * rate:.0f}%  {'PASS' if rate >= LG_RATE else 'FAIL'}")
    print(f"  wall contacts == 0: {summary['contacts']}  {'PASS' if summary['contacts'] == 0 else 'FAIL'}")
    return EXIT_OK


def add_parser(bsub) -> None:
    """Add ``mission bench lattice-goals`` to the ``mission bench`` subparsers."""
    p = bsub.add_parser("lattice-goals", help="fine approaches to poses beside walls in the simulator",
                        description="Trials of reaching lattice goals 0.40-0.42 m from a wall (right side to it) "
                                    "from 1-3 m away: lattice plan, pure pursuit, final-pose controller on the "
                                    "particle filter's estimate; true final error and wall contacts.")
    p.add_argument("--trials", type=int, default=50, help="number of trials (default 50)")
    p.add_argument("--seed", type=int, default=1, help="seed of the task draw and the simulations (default 1)")
    p.add_argument("--world", default=None, help="world file (default: the bundled default world)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_lattice_goals)
