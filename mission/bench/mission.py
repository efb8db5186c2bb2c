"""``mission bench mission``: one full mission with its wall time broken down by part, beside a
physics floor measured in the same run.

Every part is a ``time.perf_counter`` accumulator around the functions that do that work
(physics ``stepSimulation``, the laser, ``getCameraImage``, capture and noise, each detector, the
robustifier, localization, planning, the behaviour tree's own Python, ...), installed for the run
and removed after it. Parts nest (a tree tick calls the particle filter, a physics step the
laser): each part counts only its own time, its callees' time going to theirs, so the parts add up
to the mission's wall time; what no part claims (the run loop's own lines) is shown as
``unattributed``. The floor is bare pybullet stepping of the same world (robot standing) for the
same number of physics steps, right after the mission.
"""

from __future__ import annotations

import json
import os
import time
from collections import defaultdict
from contextlib import contextmanager

from mission.commands.common import EXIT_FAILURE, EXIT_OK, InputError, resolve_world_path

COVERAGE_TARGET = 0.95  # the named parts cover at least this share of the wall time
RTF_TARGET = 12.0  # issue 9: real-time factor on the default world, 2 cores, nothing else running


class PartTimer:
    """Exclusive wall-time accumulators for nested parts.

    ``wrap(label, fn)`` returns ``fn`` timed under ``label``; time spent in wrapped callees is
    taken off the caller's part.
    """

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._stack: list[list[float]] = []

    def wrap(self, label: str, fn):
        stack, seconds, calls, clock = self._stack, self.seconds, self.calls, time.perf_counter

        def timed(*args, **kwargs):
            frame = [0.0]
            stack.append(frame)
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = clock() - t0
                stack.pop()
                seconds[label] += elapsed - frame[0]
                calls[label] += 1
                if stack:
                    stack[-1][0] += elapsed

        timed.__wrapped__ = fn
        return timed

    def wrap_as(self, label: str):
        """``wrap`` as a decorator."""
        return lambda fn: self.wrap(label, fn)

    @property
    def total_calls(self) -> int:
        return sum(self.calls.values())


def _targets():
    """``(owner, attribute, part)`` for every function timed (owners: modules and classes)."""
    import py_trees

    import behaviours.wander as wander
    import mission.run as run_module
    from behaviours.services import RobotServices
    from mission import report as scoring
    from navigation.costmap import ObstacleLayer
    from navigation.follower import BackUp, FinalPose, ProgressChecker, PurePursuit, Spin, Wait
    from navigation.lattice import LatticePlanner
    from navigation.localization import ParticleFilter
    from navigation.lost import LostDetector
    from navigation.planner2d import GridPlanner
    from perception.sync import FrameSync
    from sim._bullet import pb
    from sim.robot import SimArm, SimRobot
    from sim.simulator import Simulation

    t = [(pb, "stepSimulation", "physics: pybullet stepSimulation"),
         (pb, "getCameraImage", "camera: rendering (getCameraImage)"),
         (pb, "rayTestBatch", "laser: rayTestBatch (fallback)"),
         (SimRobot, "_scan", "laser: plane model"),
         (SimRobot, "_capture", "camera: capture and noise"),
         (SimRobot, "_before_physics", "sim: per-step Python (drive, odometry, contacts)"),
         (SimRobot, "_after_physics", "sim: per-step Python (drive, odometry, contacts)"),
         (Simulation, "__init__", "setup: world build"),
         (py_trees.trees.BehaviourTree, "setup", "setup: tree and services"),
         (RobotServices, "__init__", "setup: tree and services"),
         (run_module, "create_root", "setup: tree and services"),
         (run_module, "init_blackboard", "setup: tree and services"),
         (run_module, "_write_outputs", "report: scoring"),
         (py_trees.trees.BehaviourTree, "tick", "tree: ticks (behaviours' own Python)"),
         (RobotServices, "costmap", "navigation: costmap inflation"),
         (ObstacleLayer, "update", "navigation: obstacle layer (scan marking)"),
         (GridPlanner, "plan", "navigation: planning"),
         (LatticePlanner, "plan", "navigation: planning"),
         (wander, "coverage_points", "navigation: exploration points"),
         (scoring, "score_story", "report: scoring"),
         (scoring, "score_perception", "report: scoring")]
    for cls in (PurePursuit, FinalPose, BackUp, Spin, Wait):
        t.append((cls, "step", "navigation: path following"))
    t.append((ProgressChecker, "check", "navigation: path following"))
    for name in ("predict", "update", "resample", "estimate", "spread", "converged", "initialise",
                 "initialise_global", "start_recovery", "moved_enough", "agree_fraction", "through_fraction"):
        if hasattr(ParticleFilter, name):
            t.append((ParticleFilter, name, "localization: particle filter"))
    for name in ("score", "update"):
        t.append((LostDetector, name, "localization: lost detector"))
    for name in ("add", "add_rgb", "add_depth", "add_pose", "pop_pairs", "drop"):
        if hasattr(FrameSync, name):
            t.append((FrameSync, name, "perception: RGB-D pairing"))
    for name in ("state", "command", "release_coin", "drop_ring"):
        t.append((SimArm, name, "sim: arm"))
    for name in ("say", "listen"):
        t.append((SimRobot, name, "sim: speech"))
    for name in ("read_odometry", "read_scans", "read_images"):  # the robot's message queues
        t.append((SimRobot, name, "sim: sensor queues"))
    from mission.flight import recorder as flight

    for name in ("start", "tick", "record", "log", "command", "scan", "close"):
        t.append((flight.FlightRecorder, name, "recording: flight recorder"))
    for name in ("read_odometry", "read_scans", "listen", "say", "cmd_vel"):
        t.append((flight.RecordingRobot, name, "recording: flight recorder"))
    t.append((flight.RecordingDetector, "detect", "recording: flight recorder"))
    return t


@contextmanager
def instrumented(timer: PartTimer):
    """Time every target under its part for the duration; the originals come back after."""
    saved = []
    try:
        for owner, attr, label in _targets():
            own = attr in vars(owner)  # (a class may inherit the method: put nothing back then)
            fn = getattr(owner, attr)
            saved.append((owner, attr, vars(owner)[attr] if own else None))
            setattr(owner, attr, timer.wrap(label, fn))
        yield timer
    finally:
        for owner, attr, fn in reversed(saved):
            if fn is None:
                delattr(owner, attr)
            else:
                setattr(owner, attr, fn)


def timed_perception(timer: PartTimer):
    """``run_mission``'s ``perception`` builder with each detector and the robustifier timed."""
    from mission.run import build_perception

    @timer.wrap_as("setup: perception")
    def build(robot, params=None):
        detectors, tracker = build_perception(robot, params)
        for det in detectors:
            det.detect = timer.wrap(f"perception: {type(det).__name__}", det.detect)
        for name in ("add", "update", "tracks", "confirmed", "get"):
            setattr(tracker, name, timer.wrap("perception: robustifier", getattr(tracker, name)))
        return detectors, tracker

    return build


def wrapper_overhead_s(timer: PartTimer, samples: int = 200_000) -> float:
    """Seconds one timed call costs beyond the call itself (measured on a no-op)."""
    def noop():
        return None

    probe = PartTimer()
    wrapped = probe.wrap("probe", noop)
    t0 = time.perf_counter()
    for _ in range(samples):
        noop()
    bare = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(samples):
        wrapped()
    return max(0.0, (time.perf_counter() - t0 - bare) / samples)


def physics_floor(world, steps: int, *, seed: int, noise: str) -> float:
    """Wall seconds of ``steps`` bare ``stepSimulation`` calls on the same world (robot standing)."""
    from sim._bullet import pb
    from sim.simulator import Simulation

    with Simulation(world, seed=seed, noise=noise) as sim:
        c = sim.client
        t0 = time.perf_counter()
        for _ in range(steps):
            pb.stepSimulation(physicsClientId=c)
        return time.perf_counter() - t0


def bench_mission(world, *, seed: int = 0, noise: str = "default", record: bool = True, params=None,
                  progress=None) -> dict:
    """Run one mission instrumented (with its flight recording, as ``mission run --report``
    makes it, unless ``record`` is False), then the physics floor; returns the figures (JSON-ready).
    ``params``: the mission's parameters (``mission.params.MissionParams``; None: the defaults).
    ``progress(sim_time, what)`` (optional): called on each tick of the mission, then once before
    the floor."""
    import tempfile
    from pathlib import Path

    from mission.run import run_mission

    load_before = _load()
    timer = PartTimer()
    with instrumented(timer), tempfile.TemporaryDirectory(prefix="bench-mission-") as tmp:
        run = timer.wrap("unattributed (run loop)", run_mission)
        flight = Path(tmp) / "flight.mcap" if record else None
        t0 = time.perf_counter()
        status = (lambda s: progress(s["sim_time"], "mission")) if progress is not None else None
        report = run(world, seed=seed, noise=noise, perception=timed_perception(timer), record=flight, params=params,
                     progress=status)
        wall = time.perf_counter() - t0
        recording_bytes = flight.stat().st_size if flight is not None else None
    sim_time = float(report["sim_time_s"])
    hz = _physics_hz()
    steps = int(round(sim_time * hz))
    if progress is not None:
        progress(sim_time, f"physics floor: {steps} bare steps")
    floor = physics_floor(world, steps, seed=seed, noise=noise)
    load_after = _load()
    parts = sorted(({"part": k, "wall_s": v, "share": v / wall if wall > 0 else 0.0, "calls": timer.calls[k],
                     "ms_per_call": 1e3 * v / timer.calls[k] if timer.calls[k] else 0.0}
                    for k, v in timer.seconds.items()), key=lambda p: -p["wall_s"])
    named = sum(p["wall_s"] for p in parts if not p["part"].startswith("unattributed"))
    per_call = wrapper_overhead_s(timer)
    return {
        "world": world.name, "world_file": str(world.path), "seed": seed, "noise": noise,
        "success": report["success"], "reason": report["reason"],
        "sim_time_s": sim_time, "wall_time_s": wall, "real_time_factor": sim_time / wall if wall > 0 else None,
        "physics_steps": steps, "physics_hz": hz,
        # what the mission stepped: long steps while nothing needs the fine rate (sim/simulator.py)
        "mission_physics_steps": timer.calls.get("physics: pybullet stepSimulation", 0),
        "physics_floor_s": floor, "physics_floor_rtf": sim_time / floor if floor > 0 else None,
        "mission_over_floor": wall / floor if floor > 0 else None,
        "parts": parts, "parts_sum_s": sum(p["wall_s"] for p in parts), "named_parts_s": named,
        "named_share": named / wall if wall > 0 else 0.0,
        "timed_calls": timer.total_calls, "timing_overhead_s": per_call * timer.total_calls,
        "recording_bytes": recording_bytes,
        "load": {"cpus": os.cpu_count(), "loadavg_before": load_before, "loadavg_after": load_after},
    }


def _physics_hz() -> float:
    from sim.config import SimConfig

    return float(SimConfig().physics_hz)


def _load():
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        return None


# ============================================================================ command line


def add_parser(bsub) -> None:
    """Add ``mission bench mission`` to the ``mission bench`` subparsers."""
    p = bsub.add_parser("mission", help="one full mission: wall time by part beside a physics floor",
                        description="Run one full mission with its wall time broken down by part (physics, laser, "
                                    "rendering, capture and noise, each detector, robustifier, localization, "
                                    "planning, tree ticks, ...), the simulated time and real-time factor, beside "
                                    "a floor measured in the same run: bare pybullet stepping of the same world "
                                    "for the same simulated time.")
    p.add_argument("--world", default="default", help="world file, or 'default' (the bundled world; the default)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--noise", default="default", choices=("none", "default", "harsh"),
                   help="sensor noise profile (default: default)")
    p.add_argument("--no-record", action="store_true", help="without the flight recording (default: recorded, "
                                                            "as mission run --report records)")
    p.add_argument("--json", action="store_true", help="print JSON")
    from mission.commands.params import add_params_option

    add_params_option(p)
    p.set_defaults(func=cmd_bench_mission)


def cmd_bench_mission(args) -> int:
    from sim.world_file import load_world

    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    from mission.commands.params import load_params_arg

    params = load_params_arg(args)
    world = load_world(resolve_world_path(args.world))
    from mission.logs import progress

    with progress("mission", world.time_budget, unit="s of sim time") as bar:
        res = bench_mission(world, seed=args.seed, noise=args.noise, record=not args.no_record, params=params,
                            progress=(lambda t, what: bar.update(completed=t, description=what))
                            if bar.shown else None)  # off the terminal: not even the callback (it is timed)
    ok = res["named_share"] >= COVERAGE_TARGET
    if args.json:
        print(json.dumps(res, indent=2))
        return EXIT_OK if ok else EXIT_FAILURE
    load = res["load"]
    print(f"mission bench: world {res['world']}, seed {res['seed']}, noise {res['noise']}; "
          f"{load['cpus']} CPUs, load average {_fmt_load(load['loadavg_before'])} before, "
          f"{_fmt_load(load['loadavg_after'])} after")
    print(f"  outcome: {'success' if res['success'] else 'failure'} ({res['reason']})")
    print(f"  simulated {res['sim_time_s']:.1f} s in {res['wall_time_s']:.1f} s wall: "
          f"real-time factor {res['real_time_factor']:.2f}")
    print(f"  physics floor: bare stepSimulation of the same world, {res['physics_steps']} steps "
          f"({res['sim_time_s']:.1f} s simulated at {res['physics_hz']:g} Hz): {res['physics_floor_s']:.1f} s "
          f"(real-time factor {res['physics_floor_rtf']:.1f})")
    print(f"  the mission's own physics: {res['mission_physics_steps']} pybullet steps for its {res['physics_steps']} "
          f"ticks (multi-rate: long steps while nothing needs {res['physics_hz']:g} Hz)")
    print(f"  mission wall / physics floor: {res['mission_over_floor']:.2f}")
    print(f"  {'part':<52} {'wall s':>8} {'share':>7} {'calls':>9} {'ms/call':>9}")
    for p in res["parts"]:
        print(f"  {p['part']:<52} {p['wall_s']:8.2f} {100 * p['share']:6.1f}% {p['calls']:9d} {p['ms_per_call']:9.3f}")
    print(f"  {'sum of the parts':<52} {res['parts_sum_s']:8.2f} "
          f"{100 * res['parts_sum_s'] / res['wall_time_s']:6.1f}%")
    print(f"  named parts cover {100 * res['named_share']:.1f} % of the wall time (target >= "
          f"{100 * COVERAGE_TARGET:g} %): {'PASS' if ok else 'FAIL'}; timing cost about "
          f"{res['timing_overhead_s']:.2f} s for {res['timed_calls']} timed calls (in the figures)")
    rec = next((p for p in res["parts"] if p["part"].startswith("recording")), None)
    if res["recording_bytes"] is not None:
        share = 100 * rec["share"] if rec else 0.0
        print(f"  flight recording: {res['recording_bytes'] / 1e6:.1f} MB, {share:.1f} % of the wall time "
              f"(targets <= 30 MB, <= 5 %): {'PASS' if share <= 5 and res['recording_bytes'] <= 30e6 else 'FAIL'}")
    rtf = res["real_time_factor"] or 0.0
    print(f"  real-time factor >= {RTF_TARGET:g} (default world, 2 cores, nothing else running): {rtf:.2f}  "
          f"{'PASS' if rtf >= RTF_TARGET else 'FAIL'}")
    return EXIT_OK if ok else EXIT_FAILURE


def _fmt_load(v) -> str:
    return "/".join(f"{x:.2f}" for x in v) if v else "n/a"

