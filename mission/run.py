"""The deterministic run loop: step the simulator by a fixed dt, tick the tree; then the report.

``run_mission(world, seed=...)`` runs one mission and returns the report (a dict, also written as
``report.json`` with ``map.png``, ``tree.dot`` and the face crop shown to Gargamel when a report
directory is given). Same world + same seed = the same run, byte for byte in the report (the
wall-clock figures aside).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable

import numpy as np
import py_trees

from behaviours import keys, recovery
from behaviours.params import PerceptionParams, RobotParams
from behaviours.services import RobotServices
from mission import report as scoring
from mission.flight.why import STEP_KEYS, StepTracker, explain
from mission.params import MissionParams, RunParams, to_dict
from mission.tree import create_root, init_blackboard, tree_dot

REPORT_VERSION = 1


def build_perception(robot, params: PerceptionParams | None = None):
    """The robot's detectors and robustifier (faces, rings, cylinders, coins), from its sensors'
    info, static map and gallery only; ``params``: theirs (default: the mission's)."""
    from perception.coins import FloorCoinDetector
    from perception.cylinders import CylinderDetector
    from perception.faces import FaceDetector
    from perception.rings import RingDetector
    from perception.robustifier import Robustifier

    p = params or PerceptionParams()
    info, grid, gallery = robot.camera_info(), robot.static_map(), robot.gallery()
    detectors = [FaceDetector(info, grid, gallery, params=p.faces), RingDetector(info, grid, params=p.rings),
                 CylinderDetector(info, grid, params=p.cylinders), FloorCoinDetector(info, params=p.coins)]
    return detectors, Robustifier(p.robustifier)


def run_mission(world, *, seed: int = 0, noise: str = "default", gui: bool = False, report_dir: Path | None = None,
                params=None, progress: Callable[[dict], None] | None = None,
                perception: Callable | None = build_perception, faults="none", record: Path | None = None,
                listener=None, substitute=None, mission=None) -> dict:
    """Run one mission; returns the report dict.

    ``record``: write the flight recording there (``mission.flight.recorder``; None: no recording).
    ``mission``: the mission file (a path, or a name in ``missions/``; None: the matchmaker).
    ``listener``: handed to the recorder, which shows it every message it writes (the live web
    view of ``mission run --serve``; it needs ``record``).

    ``params``: a ``mission.params.MissionParams`` (``--params FILE``: the run loop and the robot's
    parameter set), or a ``RunParams`` (the run loop alone); None: the mission's defaults. A
    ``perception`` builder is called as ``perception(robot, params)`` with the perception part.

    ``faults`` is a fault spec for the simulator (``sim/faults/spec.py``); the robot side never sees
    it. A malformed spec raises ``sim.faults.FaultSpecError`` before anything runs or is written.

    ``substitute``: node substitution rules (``mission.substitute``: a ``Rules`` or a rules
    document; ``--substitute FILE``) applied to the tree where it is built; the report lists
    what they replaced (``substituted``).
    """
    from sim.simulator import Simulation

    recorded_params = None  # in the recording's /meta where they are not the defaults (for replay --rerun)
    if params is None or isinstance(params, RunParams):
        p, robot_params = params or RunParams(), RobotParams()
    else:
        p, robot_params = params.run, params.robot
        if params != MissionParams():
            recorded_params = to_dict(params)
    wall0 = time.perf_counter()
    with Simulation(world, seed=seed, noise=noise, gui=gui, faults=faults) as sim:
        robot = sim.robot
        detectors, tracker = perception(robot, robot_params.perception) if perception is not None else ((), None)
        recorder = None
        if record is not None:
            from mission.flight.recorder import FlightRecorder

            Path(record).parent.mkdir(parents=True, exist_ok=True)
            recorder = FlightRecorder(record, robot, listener=listener)
            detectors = recorder.detectors(detectors)
        services = RobotServices(robot, rng=np.random.default_rng(np.random.SeedSequence([seed, 1])),
                                 detectors=detectors, tracker=tracker, robot_params=robot_params)
        init_blackboard()
        root = create_root(time_budget=world.time_budget, mission=mission)
        substituted = None
        if substitute is not None:
            from mission.substitute import parse_rules, substitute as apply_rules

            rules = parse_rules(substitute, known_keys=keys.ALL)
            root = apply_rules(root, rules)
            substituted = [[path, was, rule] for path, was, rule in rules.applied]
        tree = py_trees.trees.BehaviourTree(root)
        tree.setup(timeout=15.0, robot=recorder.robot if recorder else robot, services=services)
        if recorder is not None:
            recorder.watch_sync(services.sync)
            meta = {"seed": seed, "time_budget": world.time_budget, "tick_s": p.tick}
            if mission is not None:  # replay --rerun builds the same tree
                meta["mission"] = str(Path(mission).resolve())
            if recorded_params is not None:
                meta["params"] = recorded_params
            recorder.start(tree, world.grid, faults=faults, meta=meta, truth_objects=[
                {"kind": o["kind"], "position": o["position"]} for o in scoring.world_targets(sim)])
        bb = py_trees.blackboard.Client(name="run")
        for k in keys.ALL:
            bb.register_key(key=k, access=py_trees.common.Access.READ)
        true_traj, est_traj = [], []
        steps = StepTracker()
        hard_stop = world.time_budget + p.grace
        stopped_by_loop = False
        try:
            while True:
                tree.tick()
                if recorder is not None:
                    recorder.tick(sim.time, true_pose=sim.truth.robot_pose(), faults=sim.truth.faults)
                steps.update(sim.time, {k: bb.get(k) for k in STEP_KEYS})
                x, y, _ = sim.truth.robot_pose()
                true_traj.append((x, y))
                pose = bb.get(keys.POSE)
                if pose is not None:
                    est_traj.append((pose[0], pose[1]))
                if progress is not None:
                    progress({"sim_time": sim.time, "phase": _phase(root), "confirmed": _counts(bb),
                              "outcome": bb.get(keys.OUTCOME)})
                if bb.get(keys.OUTCOME) is not None:  # (a job finishing makes the root SUCCESS for a tick: not the end)
                    break
                if sim.time >= hard_stop:
                    stopped_by_loop = True
                    break
                sim.step(p.tick)
        finally:
            if recorder is not None:
                recorder.close()
        robot.cmd_vel(0.0, 0.0)
        outcome = bb.get(keys.OUTCOME) or ("failure", "time budget exceeded")
        wall = time.perf_counter() - wall0
        confirmed = {"face": bb.get(keys.FACES), "ring": bb.get(keys.RINGS), "cylinder": bb.get(keys.CYLINDERS)}
        story_belief = {
            "gargamel_found": any(getattr(f, "identity", None) == bb.get(keys.GARGAMEL) for f in bb.get(keys.FACES)),
            "woman": bb.get(keys.WOMAN) or _last_woman(bb),
            "favourite_colour": bb.get(keys.FAVOURITE).get(bb.get(keys.WOMAN) or _last_woman(bb)),
            "approved": bb.get(keys.APPROVED) is not None,
            "final_answer": bb.get(keys.ANSWER),
        }
        story = scoring.score_story(sim, story_belief)
        success, reason = scoring.judge(outcome, story)
        report = {
            "version": REPORT_VERSION,
            "world": world.name,
            "world_file": str(world.path),
            "seed": seed,
            "noise": noise,
            "success": bool(success),
            "reason": reason,
            "robot_outcome": list(outcome),
            "sim_time_s": round(sim.time, 3),
            "time_budget_s": world.time_budget,
            "wall_time_s": round(wall, 3),
            "real_time_factor": round(sim.time / wall, 3) if wall > 0 else None,
            "distance_m": round(sim.truth.distance, 3),
            "collisions": sim.truth.contacts,
            "collisions_at": [[round(t, 2), e] for t, e in sim.truth.contact_events],  # ground truth: where it bumped
            "stopped_by_run_loop": stopped_by_loop,
            "story": story,
            "perception": scoring.score_perception(sim, confirmed),
            "detections": services.detections,
            "frames": services.sync.stats(),  # RGB-D pairs handed to the detectors, and the frames dropped by reason
            "events": [[round(t, 2), e] for t, e in bb.get(keys.EVENTS)],
            "recoveries": {"counts": recovery.counts(bb.get(keys.RECOVERIES)),
                           "list": [[round(t, 2), kind, trigger] for t, kind, trigger in bb.get(keys.RECOVERIES)]},
            "transcript": [[round(t, 2), who, text] for t, who, text in sim.truth.transcript],
            "faults": sim.truth.fault_report(),
            "why": explain(outcome, rejected=bb.get(keys.REJECTED), attempts=bb.get(keys.ATTEMPTS),
                           recoveries=recovery.counts(bb.get(keys.RECOVERIES)), steps=steps.steps,
                           at=round(sim.time, 2)),
        }
        if substituted is not None:  # not the mission as it is: say so
            report["substituted"] = substituted
        if recorder is not None:
            report["recording"] = {"file": str(record), "bytes": Path(record).stat().st_size,
                                   "messages": dict(sorted(recorder.counts.items()))}
        if report_dir is not None:
            _write_outputs(Path(report_dir), report, sim, root, true_traj, est_traj, confirmed)
    return report


def _last_woman(bb):
    rejected = bb.get(keys.REJECTED)
    return next(reversed(rejected), None) if rejected else None


def _counts(bb) -> dict:
    return {"faces": len(bb.get(keys.FACES)), "rings": len(bb.get(keys.RINGS)), "cylinders": len(bb.get(keys.CYLINDERS))}


def _phase(root) -> str:
    """The deepest running job under Priorities (for the status line)."""
    tip = root.tip()
    if tip is None:
        return "-"
    node, names = tip, []
    while node is not None and node.name not in ("Priorities", "Matchmaker"):
        names.append(node.name)
        node = node.parent
    return names[-1] if names else tip.name


def _write_outputs(out: Path, report: dict, sim, root, true_traj, est_traj, confirmed) -> None:
    import cv2

    out.mkdir(parents=True, exist_ok=True)
    shown = sim.truth.shown
    if shown:
        img = np.asarray(shown[-1][1])
        if img.dtype != np.uint8:
            img = np.clip(img, 0, 255).astype(np.uint8)
        big = cv2.resize(img, (img.shape[1] * 4, img.shape[0] * 4), interpolation=cv2.INTER_NEAREST)
        cv2.imwrite(str(out / "shown_to_gargamel.png"), big if big.ndim == 2 else cv2.cvtColor(big, cv2.COLOR_RGB2BGR))
        report["shown_picture"] = "shown_to_gargamel.png"
    scoring.write_map_png(out / "map.png", sim, true_traj, est_traj, confirmed)
    (out / "tree.dot").write_text(tree_dot(root))
    tmp = out / "report.json.tmp"
    tmp.write_text(json.dumps(report, indent=2))
    tmp.replace(out / "report.json")
