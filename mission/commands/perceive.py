"""``mission perceive``: a perception harness.

The harness visits every object of a world (faces, rings, wells and the posters that could be
mistaken for them): for each it picks viewing poses from ground truth (0.8-1.5 m out in front of
a wall object, around a well, in free space with clearance and a clear line of sight), visits them
in a short (greedy nearest-neighbour) order by teleporting the base, re-localizes the particle
filter there from a small cloud around a perturbed pose by forced scan updates, and then stands
still for ``dwell`` seconds with the camera on (5 Hz, as ``behaviours.sense.Sense`` streams it).

Perception gets only what it gets on the robot: sensors and the particle filter's estimate; the
frames go through ``behaviours.sense.Sense`` (RGB-D pairing with poses, the pair registration
check, all three detectors, the robustifier) exactly as in a mission. Ground truth is used to
drive and, at the end, to score (``mission.report.score_perception``).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from robot_api.geometry import wrap_angle

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2

#: acceptance targets of issue 3: (type, figure) -> (comparison, bound)
TARGETS = {
    ("faces", "position_error_median_m"): ("<=", 0.05),
    ("faces", "position_error_p90_m"): ("<=", 0.10),
    ("rings", "position_error_median_m"): ("<=", 0.03),
    ("cylinders", "position_error_median_m"): ("<=", 0.03),
    ("faces", "identity_accuracy"): (">=", 0.98),
    ("rings", "colour_accuracy"): (">=", 1.0),
    ("cylinders", "colour_accuracy"): (">=", 1.0),
}
CONFIRMED_SHARE = 0.95


@dataclass(frozen=True)
class PerceiveParams:
    """Parameters of the harness (metres, seconds, radians).

    Attributes:
        distances: viewing distances tried for wall objects (camera to object, first fitting wins).
        offsets: viewing angles off the wall normal tried, in order (rad).
        well_distances: viewing distances from a well's centre.
        views_per_object: viewing poses per object (each from a different angle where possible).
        dwell: seconds standing still per view with the camera on.
        tick: seconds between Sense ticks (the mission's 10 Hz).
        clearance: least clearance of a viewing pose to walls and wells (robot radius + margin).
        relocalize_steps: forced particle-filter updates (one scan each, 0.1 s apart) after a move.
        init_offset_sigma: the re-initialisation cloud is centred this far (sigma, m) off the true pose,
        init_yaw_sigma: and this far (sigma, rad) off its heading,
        init_spread_xy, init_spread_yaw: with this spread (m, rad).
    """

    distances: tuple[float, ...] = (1.0, 1.2, 0.9, 1.4, 0.8, 1.5)
    offsets: tuple[float, ...] = (0.0, math.radians(15), math.radians(-15), math.radians(30), math.radians(-30),
                                  math.radians(40), math.radians(-40))
    well_distances: tuple[float, ...] = (1.0, 1.2, 0.8, 1.4)
    views_per_object: int = 2
    dwell: float = 1.5
    tick: float = 0.1
    clearance: float = 0.25
    relocalize_steps: int = 6
    init_offset_sigma: float = 0.03
    init_yaw_sigma: float = math.radians(1.5)
    init_spread_xy: float = 0.05
    init_spread_yaw: float = math.radians(3.0)


# ================================================================================ route
def _segment_clear(world, a, b, *, skip_end: float, wells, skip_well=None) -> bool:
    """No occupied map cell on the segment a -> b (less its last ``skip_end`` m), no well within it."""
    g = world.grid
    ax, ay = a
    bx, by = b
    length = math.hypot(bx - ax, by - ay)
    if length <= skip_end:
        return True
    n = max(2, int((length - skip_end) / (g.resolution / 2)))
    t = np.linspace(0.0, (length - skip_end) / length, n)
    xs, ys = ax + t * (bx - ax), ay + t * (by - ay)
    r, c = g.world_to_cell(xs, ys)
    if not np.all(g.in_bounds(r, c)) or g.occupied[r, c].any():
        return False
    for i, w in enumerate(wells):
        if i == skip_well:
            continue
        # distance from the well's centre to the segment
        px, py = w.at[0] - ax, w.at[1] - ay
        dx, dy = bx - ax, by - ay
        s = max(0.0, min(1.0, (px * dx + py * dy) / (length * length)))
        if math.hypot(px - s * dx, py - s * dy) < w.radius + 0.03:
            return False
    return True


def _pose_ok(world, x, y, clearance, wells) -> bool:
    g = world.grid
    r, c = g.world_to_cell(x, y)
    if not g.in_bounds(r, c) or not g.free[r, c]:
        return False
    if world.wall_clearance(x, y) < clearance:
        return False
    return all(math.hypot(x - w.at[0], y - w.at[1]) >= w.radius + clearance for w in wells)


def _facing(x, y, target, mount_x):
    """The base pose at (x, y) whose camera (``mount_x`` ahead of the centre) looks at ``target``."""
    yaw = math.atan2(target[1] - y, target[0] - x)
    return (x, y, yaw), (x + mount_x * math.cos(yaw), y + mount_x * math.sin(yaw))


def viewing_poses(world, targets, params: PerceiveParams, *, mount_x: float) -> list[dict]:
    """Viewing poses for each target ``{"kind", "position", "normal" or None, "well" index or None}``.

    Wall objects: out along the normal turned by each of ``offsets`` at each of ``distances``;
    wells: around the centre. A pose needs ``clearance`` to walls and wells and a clear line of
    sight from the camera. Up to ``views_per_object`` poses per target, each from a different
    angle. Returns one dict per view: ``kind``, ``target`` (index), ``pose``, ``position``.
    """
    p = params
    wells = world.cylinders
    views = []
    for k, t in enumerate(targets):
        pos = t["position"]
        if t["normal"] is not None:
            base = math.atan2(t["normal"][1], t["normal"][0])
            candidates = [(base + a, d) for a in p.offsets for d in p.distances]
        else:
            candidates = [(math.radians(a), d) for a in range(0, 360, 20) for d in p.well_distances]
        chosen: list[float] = []
        for ang, d in candidates:
            if len(chosen) >= p.views_per_object:
                break
            if any(abs(wrap_angle(ang - a)) < math.radians(14) for a in chosen):
                continue
            cx, cy = pos[0] + d * math.cos(ang), pos[1] + d * math.sin(ang)  # the camera
            yaw = ang + math.pi
            bx, by = cx - mount_x * math.cos(yaw), cy - mount_x * math.sin(yaw)  # the base centre
            if not _pose_ok(world, bx, by, p.clearance, wells):
                continue
            skip = 0.12 if t["normal"] is not None else 0.0
            if not _segment_clear(world, (cx, cy), (pos[0], pos[1]), skip_end=skip, wells=wells,
                                  skip_well=t["well"]):
                continue
            chosen.append(ang)
            views.append({"kind": t["kind"], "target": k, "pose": (bx, by, wrap_angle(yaw)),
                          "position": tuple(pos)})
    return views


def route(views: list[dict], start) -> list[dict]:
    """Greedy nearest-neighbour order from ``start`` (x, y, ...)."""
    left = list(views)
    out = []
    x, y = start[0], start[1]
    while left:
        i = min(range(len(left)), key=lambda j: math.hypot(left[j]["pose"][0] - x, left[j]["pose"][1] - y))
        v = left.pop(i)
        out.append(v)
        x, y = v["pose"][0], v["pose"][1]
    return out


# ================================================================================ timing
class TimedDetector:
    """Wraps a detector; records the wall-clock time (s) of each ``detect`` call."""

    def __init__(self, detector, name: str):
        self.detector = detector
        self.name = name
        self.times: list[float] = []

    def detect(self, rgb, depth, pose, **kw):
        t = time.perf_counter()
        out = self.detector.detect(rgb, depth, pose, **kw)
        self.times.append(time.perf_counter() - t)
        return out


def _ms(values) -> dict:
    if not values:
        return {"median_ms": None, "p90_ms": None, "frames": 0}
    a = np.asarray(values) * 1e3
    return {"median_ms": round(float(np.median(a)), 3), "p90_ms": round(float(np.percentile(a, 90)), 3),
            "frames": int(len(a))}


# ================================================================================ the run
def perceive(world, *, seed: int = 0, noise: str = "default", params: PerceiveParams | None = None,
             progress: Callable[[int, int], None] | None = None, faults: str = "none", mission_params=None) -> dict:
    """Run the harness on a loaded world; returns the result dict (see the module docstring).
    ``mission_params``: the robot's parameters (``mission.params.MissionParams``, from ``--params``;
    None: the defaults); ``params`` are the harness's own."""
    import py_trees

    from behaviours import keys
    from behaviours.sense import Sense
    from behaviours.services import RobotServices
    from mission import report as scoring
    from mission.run import build_perception
    from mission.tree import init_blackboard
    from perception.sync import FrameSync
    from sim.simulator import Simulation

    p = params or PerceiveParams()
    wall0 = time.perf_counter()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
    with Simulation(world, seed=seed, noise=noise, faults=faults) as sim:
        robot = sim.robot
        robot_params = mission_params.robot if mission_params is not None else None
        detectors, tracker = build_perception(robot, robot_params.perception if robot_params else None)
        timed = [TimedDetector(d, n) for d, n in zip(detectors, ("face", "ring", "cylinder", "coin"), strict=True)]
        services = RobotServices(robot, rng=np.random.default_rng(np.random.SeedSequence([seed, 1])),
                                 detectors=timed, tracker=tracker, robot_params=robot_params)
        init_blackboard()
        bb = py_trees.blackboard.Client(name="perceive")
        for k in keys.ALL:
            bb.register_key(key=k, access=py_trees.common.Access.WRITE)
        sense = Sense()
        py_trees.trees.setup(sense, robot=robot, services=services)
        pf = services.pf
        pf.recovery = False

        targets = scoring.world_targets(sim)
        mount_x = robot.camera_info().mount_xyz[0]
        views = route(viewing_poses(world, targets, p, mount_x=mount_x), world.start)
        covered = {v["target"] for v in views}
        unviewed = [{"kind": t["kind"], "position": list(t["position"][:2])} for i, t in enumerate(targets)
                    if i not in covered]

        loc_err, loc_yaw = [], []
        ticks = max(1, int(round(p.dwell / p.tick)))
        for n_view, v in enumerate(views):
            if progress is not None:
                progress(n_view, len(views))
            pose = v["pose"]
            sim.place_robot(pose)
            # re-localize: a small cloud around a perturbed pose, forced updates on fresh scans
            bb.set(keys.LOCALIZED, False)
            guess = (pose[0] + rng.normal(0.0, p.init_offset_sigma), pose[1] + rng.normal(0.0, p.init_offset_sigma),
                     pose[2] + rng.normal(0.0, p.init_yaw_sigma))
            pf.initialise(guess, sigma_xy=p.init_spread_xy, sigma_yaw=p.init_spread_yaw)
            for _ in range(p.relocalize_steps):
                sim.step(p.tick)
                odoms = robot.read_odometry()
                if odoms:
                    pf.predict(odoms[-1].pose)
                for s in robot.read_scans():
                    pf.update_scan(s, force=True)
                robot.read_images()  # frames taken before the filter settled are not used
                if odoms:
                    sense.take_odometry(odoms[-1])
            services.sync = FrameSync(services.sync.params)
            est = pf.estimate()
            true = sim.truth.robot_pose()
            loc_err.append(math.hypot(est[0] - true[0], est[1] - true[1]))
            loc_yaw.append(abs(wrap_angle(est[2] - true[2])))
            # stand still with the camera on, as a look does (the full standing rate for the dwell);
            # Sense pairs, detects and tracks
            bb.set(keys.LOCALIZED, True)
            services.frames_wanted_until = sim.time + p.dwell
            for _ in range(ticks):
                sim.step(p.tick)
                sense.tick_once()
        if progress is not None:
            progress(len(views), len(views))

        confirmed = {"face": tracker.confirmed("face"), "ring": tracker.confirmed("ring"),
                     "cylinder": tracker.confirmed("cylinder")}
        perception = scoring.score_perception(sim, confirmed)
        frames = len(timed[0].times)
        per_frame = [sum(d.times[i] for d in timed) for i in range(frames)]
        cost = {d.name: _ms(d.times) for d in timed}
        cost["all"] = _ms(per_frame)
        result = {
            "world": world.name,
            "world_file": str(world.path),
            "seed": seed,
            "noise": noise,
            "resolution": [robot.camera_info().width, robot.camera_info().height],
            "views": len(views),
            "objects": {k: sum(1 for t in targets if t["kind"] == k) for k in ("face", "ring", "cylinder", "poster")},
            "unviewed": unviewed,
            "frames": frames,
            "detections": services.detections,
            # no coin lies in a world before a toss: every coin the robot confirms here is a false one
            "false_coins": len(tracker.confirmed("coin")),
            "sim_time_s": round(sim.time, 3),
            "wall_time_s": round(time.perf_counter() - wall0, 3),
            "localization": {
                "error_median_m": round(float(np.median(loc_err)), 4) if loc_err else None,
                "error_p90_m": round(float(np.percentile(loc_err, 90)), 4) if loc_err else None,
                "yaw_error_median_deg": round(math.degrees(float(np.median(loc_yaw))), 3) if loc_yaw else None,
            },
            "perception": perception,
            "cost_ms": cost,
            "confirmed": {kind: [_describe(o) for o in objs] for kind, objs in confirmed.items()},
        }
        result["targets"] = verdicts(result)
    return result


def _describe(o) -> dict:
    label = o.identity if o.type == "face" else o.colour
    return {"id": o.id, "position": [round(float(v), 3) for v in o.position[:2]], "label": label, "count": o.count}


def verdicts(result: dict) -> dict:
    """Each acceptance target: ``{"value", "bound", "pass"}``."""
    out = {}
    per = result["perception"]
    for (kind, key), (op, bound) in TARGETS.items():
        v = per[kind].get(key)
        ok = v is not None and (v <= bound if op == "<=" else v >= bound)
        if v is None and per[kind]["true"] == 0:
            ok = True  # nothing of this type in the world
        out[f"{kind}.{key}"] = {"value": v, "bound": f"{op} {bound:g}", "pass": bool(ok)}
    false = sum(e["false"] for e in per.values())
    out["false_confirmations"] = {"value": false, "bound": "== 0", "pass": false == 0}
    true = sum(e["true"] for e in per.values())
    matched = sum(e["matched"] for e in per.values())
    share = matched / true if true else 1.0
    out["confirmed_share"] = {"value": round(share, 4), "bound": f">= {CONFIRMED_SHARE:g}",
                              "pass": share >= CONFIRMED_SHARE}
    vals = [(e["approach_valid"], e["matched"]) for e in per.values() if e["approach_valid"] is not None]
    av = sum(a * m for a, m in vals) / sum(m for _, m in vals) if vals else None
    out["approach_valid"] = {"value": None if av is None else round(av, 4), "bound": ">= 1",
                             "pass": av is None or av >= 1.0 - 1e-9}
    return out


# ================================================================================ the command
def add_perceive_parser(sub) -> None:
    """Add ``perceive`` to the ``mission`` subparsers."""
    r = sub.add_parser("perceive", help="perception harness: visit every object, score detections",
                       description="Visit every face, ring, well and poster of a world (viewing poses from ground "
                                   "truth, the particle filter re-localized at each), run the three detectors and "
                                   "the robustifier on the paired RGB-D frames as a mission does, and score the "
                                   "confirmed objects against ground truth; per-frame cost of each detector.")
    r.add_argument("--world", default="default", help="world YAML file, or 'default' (the bundled world)")
    r.add_argument("--seed", type=int, default=0, help="random seed (sensor noise, filter) (default 0)")
    r.add_argument("--noise", choices=("none", "default"), default="default", help="sensor noise profile")
    r.add_argument("--faults", default="none", metavar="SPEC",
                   help="simulator faults (camera faults matter here): a preset or name=intensity,... (README: Faults)")
    r.add_argument("--json", action="store_true", help="print JSON")
    from mission.commands.params import add_params_option

    add_params_option(r)
    r.set_defaults(func=cmd_perceive)


def cmd_perceive(args) -> int:
    from mission.commands.common import InputError, load_world_arg

    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    world = load_world_arg(args.world)
    from mission.fault_matrix import parse_faults_arg

    parse_faults_arg(args.faults)
    from mission.commands.params import load_params_arg
    from mission.logs import progress

    mission_params = load_params_arg(args)
    with progress("views", None) as bar:
        result = perceive(world, seed=args.seed, noise=args.noise, faults=args.faults, mission_params=mission_params,
                          progress=lambda done, total: bar.update(completed=done, total=total))
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print(result)
    return EXIT_OK


def _print(r: dict) -> None:
    print(f"{r['world']} (seed {r['seed']}, noise {r['noise']}): {r['views']} views, {r['frames']} frame pairs, "
          f"{r['detections']} detections, sim {r['sim_time_s']:.1f} s, wall {r['wall_time_s']:.1f} s")
    loc = r["localization"]
    print(f"  localization at the views: error median {100 * (loc['error_median_m'] or 0):.1f} cm, "
          f"p90 {100 * (loc['error_p90_m'] or 0):.1f} cm, yaw median {loc['yaw_error_median_deg']:.2f} deg")
    if r["unviewed"]:
        print(f"  no viewing pose for: {', '.join(u['kind'] for u in r['unviewed'])}")
    print(f"  {'type':<10}{'true':>5}{'conf':>6}{'match':>6}{'false':>6}{'miss':>5}{'err med cm':>11}"
          f"{'err p90 cm':>11}{'approach':>9}{'label':>7}")
    def cm(v):
        return "-" if v is None else f"{100 * v:.1f}"

    def pct(v):
        return "-" if v is None else f"{100 * v:.0f}%"

    for kind, e in r["perception"].items():
        acc = e.get("identity_accuracy", e.get("colour_accuracy"))
        print(f"  {kind:<10}{e['true']:>5}{e['confirmed']:>6}{e['matched']:>6}{e['false']:>6}{e['missed']:>5}"
              f"{cm(e['position_error_median_m']):>11}{cm(e['position_error_p90_m']):>11}"
              f"{pct(e['approach_valid']):>9}{pct(acc):>7}")
    c = r["cost_ms"]
    print("  cost per frame (median ms): " + ", ".join(
        f"{k} " + ("-" if v["median_ms"] is None else f"{v['median_ms']:.1f}") for k, v in c.items()))
    print("targets:")
    for k, v in r["targets"].items():
        print(f"  {k:<42} {v['bound']:<8} {v['value']!s:<8} {'PASS' if v['pass'] else 'FAIL'}")
