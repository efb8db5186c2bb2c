"""``mission bench perception``: per-frame cost of each detector on rendered scenes at 320x240
and 640x480 (the harness's viewing poses of every face, ring, well and poster in the default
world and a generated one), and, on the same voxelized clouds of the frames that look at a
well, our cylinder fit (plane removal + circle RANSAC) beside a BASELINE: pyransac3d's
``Plane().fit`` to remove planes and ``Cylinder().fit``, 1,000 iterations each, with the centre
error of both against the true well.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from pathlib import Path

from mission.bench.common import frame_at, verdict_lines
from mission.commands.common import EXIT_OK, InputError

PERC_TARGETS = {  # figure -> (comparison, bound)
    "all_detectors_ms_320x240": ("<=", 15.0),
    "cylinder_fit_speedup_320x240": (">=", 100.0),
}
PERC_RESOLUTIONS = ((320, 240), (640, 480))


def perception_frames(world, width, height, *, seed=0):
    """Rendered RGB-D frames (default noise) at the perceive harness's viewing poses, with the
    true base pose and, for views of a well, the well's true centre in the base frame."""
    from mission.commands.perceive import PerceiveParams, viewing_poses
    from mission.report import world_targets
    from sim.config import CameraConfig, RobotConfig, SimConfig
    from sim.simulator import Simulation

    cfg = SimConfig(robot=RobotConfig(camera=CameraConfig(width=width, height=height)))
    frames = []
    with Simulation(world, seed=seed, noise="default", config=cfg) as sim:
        r = sim.robot
        info, grid, gallery = r.camera_info(), r.static_map(), r.gallery()
        for v in viewing_poses(world, world_targets(sim), PerceiveParams(), mount_x=info.mount_xyz[0]):
            rgb, depth = frame_at(sim, v["pose"])
            x, y, yaw = sim.truth.robot_pose()
            well = None
            if v["kind"] == "cylinder":
                dx, dy = v["position"][0] - x, v["position"][1] - y
                well = (math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy)
            frames.append({"rgb": rgb.data, "depth": depth.data, "pose": (x, y, yaw), "kind": v["kind"], "well": well})
    return frames, info, grid, gallery


def baseline_pyransac3d_cylinder(points, *, plane_threshold=0.03, min_plane_inliers=300, max_planes=5,
                                 floor_cut=0.03, threshold=0.012, iterations=1000):
    """BASELINE: pyransac3d plane removal (``Plane().fit``) then ``Cylinder().fit`` on what is
    left above the floor; returns the axis point at mid-height (x, y) in the cloud's frame, or
    None. pyransac3d draws from Python's global ``random`` (the caller seeds it)."""
    import numpy as np
    import pyransac3d as pyrsc

    pts = np.asarray(points, dtype=float)
    keep = np.ones(len(pts), dtype=bool)
    for _ in range(max_planes):
        idx = np.flatnonzero(keep)
        if len(idx) < min_plane_inliers:
            break
        _eq, inl = pyrsc.Plane().fit(pts[idx], thresh=plane_threshold, minPoints=min_plane_inliers,
                                     maxIteration=iterations)
        if len(inl) < min_plane_inliers:
            break
        keep[idx[np.asarray(inl, dtype=int)]] = False
    rest = pts[keep & (pts[:, 2] > floor_cut)]
    if len(rest) < 3:
        return None
    try:
        centre, axis, _radius, inl = pyrsc.Cylinder().fit(rest, thresh=threshold, maxIteration=iterations)
    except (ValueError, ZeroDivisionError, FloatingPointError, IndexError):
        return None
    if len(inl) == 0 or not np.all(np.isfinite(centre)) or not np.all(np.isfinite(axis)):
        return None
    centre, axis = np.asarray(centre, dtype=float).ravel(), np.asarray(axis, dtype=float).ravel()
    if abs(axis[2]) < 1e-6:
        return (float(centre[0]), float(centre[1]))
    t = (0.2 - centre[2]) / axis[2]  # the axis at mid-height of a 0.4 m well
    return (float(centre[0] + t * axis[0]), float(centre[1] + t * axis[1]))


def bench_perception_resolution(frames, info, grid, gallery, *, baseline_frames, iterations, seed):
    import random

    import numpy as np

    from perception.cylinders import CylinderDetector
    from perception.faces import FaceDetector
    from perception.rings import RingDetector

    dets = {"face": FaceDetector(info, grid, gallery), "ring": RingDetector(info, grid),
            "cylinder": CylinderDetector(info, grid)}
    for d in dets.values():  # warm-up (caches, cascade load)
        d.detect(frames[0]["rgb"], frames[0]["depth"], frames[0]["pose"])
    times = {k: [] for k in dets}
    ring_before = dets["ring"].stats()
    for f in frames:
        for k, d in dets.items():
            t = time.perf_counter()
            d.detect(f["rgb"], f["depth"], f["pose"])
            times[k].append(time.perf_counter() - t)
    per_frame = [sum(times[k][i] for k in dets) for i in range(len(frames))]
    out = {"width": info.width, "height": info.height, "frames": len(frames)}
    for k in dets:
        out[f"{k}_ms"] = 1e3 * statistics.median(times[k])
    out["all_ms"] = 1e3 * statistics.median(per_frame)
    ring_after = dets["ring"].stats()  # the ring filters' rejections on these frames, by named step
    out["ring_detected"] = ring_after["detected"] - ring_before["detected"]
    out["ring_rejected"] = {k: n - ring_before["rejected"].get(k, 0) for k, n in ring_after["rejected"].items()
                            if n - ring_before["rejected"].get(k, 0)}

    cyl = dets["cylinder"]
    well_frames = [f for f in frames if f["well"] is not None][:baseline_frames]
    random.seed(seed)
    ours_t, base_t, ours_e, base_e = [], [], [], []
    ours_miss = base_miss = 0
    for f in well_frames:
        pts, _pix = cyl.point_cloud(f["depth"])
        truth = np.asarray(f["well"])
        t = time.perf_counter()
        wells = cyl.fit(pts)
        ours_t.append(time.perf_counter() - t)
        errs = [float(np.hypot(*(np.asarray(w["centre"]) - truth))) for w in wells]
        if errs:  # the fitted well nearest the true one
            ours_e.append(min(errs))
        else:
            ours_miss += 1
        t = time.perf_counter()
        c = baseline_pyransac3d_cylinder(pts, iterations=iterations)
        base_t.append(time.perf_counter() - t)
        if c is not None:
            base_e.append(float(np.hypot(c[0] - truth[0], c[1] - truth[1])))
        else:
            base_miss += 1
    if well_frames:
        out.update(
            cylinder_clouds=len(well_frames), cloud_points_median=int(statistics.median(
                len(cyl.point_cloud(f["depth"])[0]) for f in well_frames)),
            cylinder_fit_ms=1e3 * statistics.median(ours_t), baseline_fit_ms=1e3 * statistics.median(base_t),
            cylinder_fit_speedup=statistics.median(base_t) / statistics.median(ours_t),
            cylinder_err_median_cm=100 * statistics.median(ours_e) if ours_e else None,
            cylinder_err_p90_cm=100 * float(np.percentile(ours_e, 90)) if ours_e else None,
            cylinder_misses=ours_miss,
            baseline_err_median_cm=100 * statistics.median(base_e) if base_e else None,
            baseline_err_p90_cm=100 * float(np.percentile(base_e, 90)) if base_e else None,
            baseline_misses=base_miss,
            cylinder_within_5cm=sum(e <= 0.05 for e in ours_e), baseline_within_5cm=sum(e <= 0.05 for e in base_e))
    return out


def cmd_bench_perception(args) -> int:
    import tempfile

    from sim.assets import default_world_path
    from sim.generator import generate_world
    from sim.world_file import load_world

    if args.min_frames < 50:
        raise InputError(f"--min-frames {args.min_frames}: expected at least 50 (the bench reports medians)")
    if args.iterations < 1:
        raise InputError(f"--iterations {args.iterations}: expected at least 1")
    if args.baseline_frames < 1:
        raise InputError(f"--baseline-frames {args.baseline_frames}: expected at least 1")
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: expected an integer >= 0")
    try:
        import pyransac3d  # noqa: F401
    except ImportError:
        raise InputError("the BASELINE needs pyransac3d: pip install -e '.[test]' (or pip install pyransac3d)") from None
    from mission.logs import progress

    results = []
    # per resolution: the frames rendered (one step per world), then the timings (one step)
    with tempfile.TemporaryDirectory(prefix="bench-perc-") as tmp, progress("perception", len(PERC_RESOLUTIONS)) as bar:
        worlds = [load_world(default_world_path())]
        seed = 1
        for (w, h) in PERC_RESOLUTIONS:
            frames, info, grid, gallery = [], None, None, None
            k = 0
            while True:
                if k >= len(worlds):
                    worlds.append(load_world(generate_world(seed, Path(tmp) / f"world-{seed}")))
                    seed += 1
                bar.update(note=f"{w}x{h}: rendering {worlds[k].name} ({len(frames)} of {args.min_frames} frames)")
                fr, info_k, grid_k, gallery_k = perception_frames(worlds[k], w, h)
                if info is None:
                    info, grid, gallery = info_k, grid_k, gallery_k
                # detectors are built for one map and gallery: frames of other worlds only time them
                frames += [dict(f, pose=f["pose"]) for f in fr] if k == 0 else fr
                k += 1
                if len(frames) >= args.min_frames:
                    break
            bar.update(note=f"{w}x{h}: timing the detectors and the cylinder fits on {len(frames)} frames")
            r = bench_perception_resolution(frames, info, grid, gallery, baseline_frames=args.baseline_frames,
                                            iterations=args.iterations, seed=args.seed)
            r["worlds"] = [wd.name for wd in worlds[:k]]
            results.append(r)
            bar.advance()
    if not args.json:  # after the bar: results go to stdout, the bar to stderr
        for r in results:
            _print_perception(r, args.iterations)
    figures = {}
    for r in results:
        tag = f"{r['width']}x{r['height']}"
        figures[f"all_detectors_ms_{tag}"] = r["all_ms"]
        if "cylinder_fit_speedup" in r:
            figures[f"cylinder_fit_speedup_{tag}"] = r["cylinder_fit_speedup"]
    r0 = results[0]
    err_ok = (r0.get("cylinder_err_median_cm") is not None and
              (r0.get("baseline_err_median_cm") is None or r0["cylinder_err_median_cm"] <= r0["baseline_err_median_cm"])
              and r0.get("cylinder_within_5cm", 0) >= r0.get("baseline_within_5cm", 0))
    if args.json:
        print(json.dumps({"results": results, "figures": figures, "cylinder_error_no_worse_than_baseline": err_ok},
                         indent=2))
        return EXIT_OK
    print("targets:")
    print("\n".join(verdict_lines(figures, PERC_TARGETS)))
    print(f"  {'cylinder centre error <= BASELINE (320x240)':<24}: ours {r0.get('cylinder_err_median_cm') or float('nan'):.2f} cm "
          f"median, BASELINE {r0.get('baseline_err_median_cm') or float('nan'):.2f} cm  {'PASS' if err_ok else 'FAIL'}")
    return EXIT_OK


def _print_perception(r, iterations) -> None:
    print(f"{r['width']}x{r['height']}: {r['frames']} rendered frames ({', '.join(r['worlds'])}), median ms per frame:")
    print(f"  faces {r['face_ms']:7.2f}   rings {r['ring_ms']:7.2f}   cylinders {r['cylinder_ms']:7.2f}   "
          f"all together {r['all_ms']:7.2f}")
    rej = ", ".join(f"{k} {n}" for k, n in sorted(r["ring_rejected"].items(), key=lambda kv: -kv[1])) or "none"
    print(f"  rings: {r['ring_detected']} detections; candidates rejected by step: {rej}")
    if "cylinder_fit_ms" not in r:
        print("  no frame looks at a well: no cylinder fit comparison")
        return

    def cm(v):
        return "-" if v is None else f"{v:.2f}"

    print(f"  cylinder fit on {r['cylinder_clouds']} well clouds ({r['cloud_points_median']} voxels median), median:")
    print(f"    ours (plane RANSAC + circle RANSAC + Gauss-Newton)   {r['cylinder_fit_ms']:9.2f} ms  centre error "
          f"median {cm(r['cylinder_err_median_cm'])} cm, p90 {cm(r['cylinder_err_p90_cm'])} cm, within 5 cm "
          f"{r['cylinder_within_5cm']}, no fit {r['cylinder_misses']}")
    print(f"    BASELINE pyransac3d Plane+Cylinder, {iterations} iterations {r['baseline_fit_ms']:9.2f} ms  centre error "
          f"median {cm(r['baseline_err_median_cm'])} cm, p90 {cm(r['baseline_err_p90_cm'])} cm, within 5 cm "
          f"{r['baseline_within_5cm']}, no fit {r['baseline_misses']}")
    print(f"    ours {r['cylinder_fit_speedup']:.0f}x faster")


def add_parser(bsub) -> None:
    """Add ``mission bench perception`` to the ``mission bench`` subparsers."""
    p = bsub.add_parser("perception", help="per-frame cost of the detectors; cylinder fit beside pyransac3d",
                        description="Median per-frame cost of the face, ring and cylinder detectors on rendered "
                                    "scenes (the perceive harness's viewing poses) at 320x240 and 640x480; on the "
                                    "same voxelized clouds of the views of wells, our cylinder fit beside a "
                                    "BASELINE pyransac3d plane removal + Cylinder().fit, with both centre errors.")
    p.add_argument("--min-frames", type=int, default=60, help="rendered frames per resolution (>= 50, default 60)")
    p.add_argument("--baseline-frames", type=int, default=16,
                   help="well clouds given to both cylinder fits (default 16)")
    p.add_argument("--iterations", type=int, default=1000, help="BASELINE RANSAC iterations (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the BASELINE's random module (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_perception)
