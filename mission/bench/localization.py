"""``mission bench localization``: particle-filter update time on a real simulated scan, beside a
BASELINE (a plain vectorized-numpy likelihood-field update of the same model), and accuracy in
the simulator: the localization spin on generated worlds and tracking while driving.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from pathlib import Path

from mission.bench.common import scan_kwargs, verdict_lines
from mission.commands.common import EXIT_OK, InputError
from robot_api.geometry import wrap_angle

LOC_TARGETS = {  # figure -> (comparison, bound)
    "update_ms_2000": ("<=", 5.0),
    "spin_median_err_cm": ("<=", 5.0),
    "spin_median_err_deg": ("<=", 3.0),
    "drive_worst_err_cm": ("<=", 10.0),
}


def _box_world_doc(start=(1.2, 0.8, 0.0)) -> dict:
    """A 4 m x 3 m room (inner walls at x = 0.1, 3.9 and y = 0.1, 2.9) with the story's minimum."""
    res, w, h = 0.05, 80, 60
    rows = "\n".join("".join("#" if (r < 2 or r >= h - 2 or c < 2 or c >= w - 2) else "." for c in range(w))
                     for r in range(h)) + "\n"
    return {
        "format": 1, "name": "bench-box",
        "grid": {"resolution": res, "origin": [0.0, 0.0, 0.0], "rows": rows},
        "robot": {"start": {"x": start[0], "y": start[1], "yaw": start[2]}},
        "people": [
            {"name": "gargamel", "face": 3, "at": {"x": 3.7, "y": 1.5}, "role": "gargamel",
             "prefers": {"hair_length": "long", "hair_colour": "dark"}},
            {"name": "anna", "face": 40, "at": {"x": 2.0, "y": 2.7}, "hair": {"length": "long", "colour": "dark"},
             "favourite_colour": "green", "will_marry": True},
        ],
        "rings": [{"colour": "green", "at": {"x": 1.0, "y": 0.3}}],
        "cylinders": [{"colour": "green", "at": {"x": 2.5, "y": 1.2}}],
        "posters": [{"image": "ring:red", "at": {"x": 3.0, "y": 2.7}}],
    }


def _load_doc(doc: dict, directory: Path):
    import yaml

    from sim.world_file import load_world

    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "world.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return load_world(path)


class BaselineParticleUpdate:
    """BASELINE: a straightforward vectorized-numpy update of the same model as
    :class:`navigation.localization.ParticleFilter` (same likelihood field and beam subsampling,
    log-likelihood sum tempered by ``beam_temper``, low-variance resampling to a fixed count);
    without KLD adaptation or recovery particles. Not for the robot."""

    def __init__(self, pf, particles, weights):
        self.field = pf.field
        self.params = pf.params
        self.origin = pf.grid.origin
        self.rng = pf.rng
        self.particles = particles.copy()
        self.weights = weights.copy()

    def loglik(self, r, a, mount_xy):
        import numpy as np

        f = self.field
        ox, oy, oyaw = self.origin
        bx = r * np.cos(a) + mount_xy[0]
        by = r * np.sin(a) + mount_xy[1]
        px, py, th = self.particles[:, 0:1], self.particles[:, 1:2], self.particles[:, 2:3]
        c, s = np.cos(th), np.sin(th)
        ex = px - ox + c * bx - s * by
        ey = py - oy + s * bx + c * by
        gx = math.cos(oyaw) * ex + math.sin(oyaw) * ey
        gy = -math.sin(oyaw) * ex + math.cos(oyaw) * ey
        rows, cols = f.p.shape
        col = np.floor(gx / f.resolution).astype(np.int64)
        row = rows - 1 - np.floor(gy / f.resolution).astype(np.int64)
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        pz = np.where(inside, f.p[np.clip(row, 0, rows - 1), np.clip(col, 0, cols - 1)], f.outside)
        return np.log(pz).sum(axis=1)

    def update(self, ranges, angles, *, range_max, range_min=0.0, mount_xy=(0.0, 0.0)):
        import numpy as np

        r = np.asarray(ranges, dtype=float)
        a = np.asarray(angles, dtype=float)
        step = max(1, int(math.ceil(len(r) / self.params.max_beams)))
        r, a = r[::step], a[::step]
        ok = np.isfinite(r) & (r < range_max) & (r > range_min)
        ll = self.loglik(r[ok], a[ok], mount_xy) / self.params.beam_temper
        w = self.weights * np.exp(ll - ll.max())
        w /= w.sum()
        n = len(w)
        cum = np.cumsum(w)
        cum[-1] = 1.0
        idx = np.searchsorted(cum, (self.rng.random() + np.arange(n)) / n)
        self.particles = self.particles[idx]
        self.weights = np.full(n, 1.0 / n)


def loc_timing(counts, repeats, seed, *, step=None):
    """Update times per particle count; ``step(what)`` (optional) after each count."""
    import numpy as np

    from navigation.localization import ParticleFilter, ParticleFilterParams, beam_weights
    from sim.assets import default_world_path
    from sim.simulator import Simulation
    from sim.world_file import load_world

    world = load_world(default_world_path())
    with Simulation(world, seed=seed, noise="default") as sim:
        sim.step(0.3)
        scan = sim.robot.read_scans()[-1]
        true = sim.truth.robot_pose()
    kw = scan_kwargs(scan)
    rows = []
    for n in counts:
        prm = ParticleFilterParams(min_particles=n, max_particles=n)
        pf = ParticleFilter(world.grid, np.random.default_rng(seed), prm, range_max=scan.range_max)
        pf.initialise(true, sigma_xy=0.1, sigma_yaw=math.radians(5), n=n)
        p0, w0 = pf.particles.copy(), pf.weights.copy()
        base = BaselineParticleUpdate(pf, p0, w0)
        pf.update(scan.ranges, scan.angles, force=True, **kw)  # compiles; first-update bookkeeping
        pf.particles, pf.weights = p0.copy(), w0.copy()
        times, btimes = [], []
        for _ in range(repeats):
            t = time.perf_counter()
            pf.update(scan.ranges, scan.angles, force=True, **kw)
            times.append(time.perf_counter() - t)
            t = time.perf_counter()
            base.update(scan.ranges, scan.angles, **kw)
            btimes.append(time.perf_counter() - t)
        beams = int(np.count_nonzero(np.isfinite(scan.ranges[::max(1, math.ceil(len(scan.ranges) / prm.max_beams))])))
        # the baseline scores the same model: compare log-likelihoods on one particle set
        r = np.asarray(scan.ranges)[::max(1, math.ceil(len(scan.ranges) / prm.max_beams))]
        a = np.asarray(scan.angles)[::max(1, math.ceil(len(scan.angles) / prm.max_beams))]
        ok = np.isfinite(r) & (r < scan.range_max) & (r > scan.range_min)
        base.particles = pf.particles.copy()
        ref = base.loglik(r[ok], a[ok], scan.mount_xy)
        ours = beam_weights(pf.particles[:, 0].copy(), pf.particles[:, 1].copy(), pf.particles[:, 2].copy(),
                        np.ascontiguousarray(r[ok]), np.ascontiguousarray(a[ok]), float(scan.mount_xy[0]),
                        float(scan.mount_xy[1]), world.grid.origin[0], world.grid.origin[1],
                        math.cos(world.grid.origin[2]), math.sin(world.grid.origin[2]), pf.field.resolution,
                        pf.field.p.shape[0], pf.field.p.shape[1], pf.field.p, pf.field.outside)
        rows.append({"particles": n, "beams": int(ok.sum()), "beams_in_scan": len(scan.ranges),
                     "update_ms": statistics.median(times) * 1e3, "baseline_ms": statistics.median(btimes) * 1e3,
                     "speedup": statistics.median(btimes) / statistics.median(times),
                     "loglik_max_abs_diff": float(np.max(np.abs(ours - ref))), "updates": repeats})
        del beams
        if step is not None:
            step(f"timing: {n} particles")
    return rows


def _spin(world, guess, seed):
    """The localization spin of tests/navigation/test_localization.py::run_spin; returns (cm, deg)."""
    import numpy as np

    from navigation.localization import ParticleFilter
    from sim.simulator import Simulation

    with Simulation(world, seed=seed, noise="default") as sim:
        r = sim.robot
        pf = ParticleFilter(world.grid, np.random.default_rng(seed))
        pf.initialise(guess)
        r.cmd_vel(0.0, 0.8)
        while sim.time < 2 * math.pi / 0.8 + 0.5:
            sim.step(0.1)
            pf.predict(r.read_odometry()[-1].pose)
            for s in r.read_scans():
                pf.update_scan(s)
        r.cmd_vel(0.0, 0.0)
        sim.step(0.5)
        pf.predict(r.read_odometry()[-1].pose)
        for _ in range(3):
            sim.step(0.1)
            s = r.read_scans()[-1]
            pf.update_scan(s, force=True)
        est, true = pf.estimate(), sim.truth.robot_pose()
    return (100 * math.hypot(est[0] - true[0], est[1] - true[1]),
            abs(math.degrees(wrap_angle(est[2] - true[2]))))


def loc_spins(seeds, workdir, *, step=None):
    """The spin on each seed's generated world; ``step(what)`` (optional) after each."""
    from sim.generator import generate_world
    from sim.world_file import load_world

    out = []
    for seed in seeds:
        world = load_world(generate_world(seed, workdir / f"world-{seed}"))
        x, y, yaw = world.start
        ang = 2.0 * seed  # the offset's direction varies with the seed
        guess = (x + 0.5 * math.cos(ang), y + 0.5 * math.sin(ang), yaw + math.radians(20))
        cm, deg = _spin(world, guess, seed)
        out.append({"seed": seed, "err_cm": cm, "err_deg": deg})
        if step is not None:
            step(f"spin: seed {seed}")
    return out


def loc_drive(distance_m, workdir, seed=5):
    """Circles of radius 0.7 m in a 4 x 3 m box with the default odometry drift."""
    import numpy as np

    from navigation.localization import ParticleFilter
    from sim.simulator import Simulation

    world = _load_doc(_box_world_doc(), workdir / "box")
    with Simulation(world, seed=seed, noise="default") as sim:
        r = sim.robot
        pf = ParticleFilter(world.grid, np.random.default_rng(seed))
        pf.initialise((1.25, 0.75, 0.05), sigma_xy=0.1, sigma_yaw=0.1)
        worst = worst_deg = 0.0
        errs = []
        r.cmd_vel(0.5, 0.5 / 0.7)
        first = None
        o = None
        while sim.truth.distance < distance_m:
            sim.step(0.1)
            o = r.read_odometry()[-1]
            pf.predict(o.pose)
            for s in r.read_scans():
                pf.update_scan(s)
            if sim.time > 3.0:  # after the first few updates
                est, true = pf.estimate(), sim.truth.robot_pose()
                e = math.hypot(est[0] - true[0], est[1] - true[1])
                errs.append(e)
                worst = max(worst, e)
                worst_deg = max(worst_deg, abs(math.degrees(wrap_angle(est[2] - true[2]))))
                if first is None:
                    first = (true, o.pose)
        true = sim.truth.robot_pose()
        t0, o0 = first
        c, s_ = math.cos(t0[2] - o0[2]), math.sin(t0[2] - o0[2])
        ox = t0[0] + c * (o.pose[0] - o0[0]) - s_ * (o.pose[1] - o0[1])
        oy = t0[1] + s_ * (o.pose[0] - o0[0]) + c * (o.pose[1] - o0[1])
        return {"distance_m": sim.truth.distance, "worst_err_cm": 100 * worst, "worst_err_deg": worst_deg,
                "median_err_cm": 100 * statistics.median(errs), "odometry_err_cm": 100 * math.hypot(ox - true[0], oy - true[1]),
                "contacts": sim.truth.contacts}


def cmd_bench_localization(args) -> int:
    import tempfile

    if args.updates < 50:
        raise InputError(f"--updates {args.updates}: expected at least 50 (the bench reports medians)")
    if args.worlds < 0:
        raise InputError(f"--worlds {args.worlds}: expected an integer >= 0")
    if not (math.isfinite(args.distance) and args.distance > 0):
        raise InputError(f"--distance {args.distance:g}: expected a number of metres > 0")
    from mission.logs import progress

    counts = (500, 2000, 5000)
    with progress("localization", len(counts) + args.worlds + 1) as bar:
        def step(what):
            bar.advance(note=f"{what} done")

        timing = loc_timing(counts, args.updates, seed=0, step=step)
        with tempfile.TemporaryDirectory(prefix="bench-loc-") as tmp:
            spins = loc_spins(range(1, args.worlds + 1), Path(tmp), step=step) if args.worlds > 0 else []
            bar.update(note=f"driving {args.distance:g} m")
            drive = loc_drive(args.distance, Path(tmp))
            step("drive")
    figures = {"drive_worst_err_cm": drive["worst_err_cm"]}
    for row in timing:
        figures[f"update_ms_{row['particles']}"] = row["update_ms"]
    if spins:
        figures["spin_median_err_cm"] = statistics.median(s["err_cm"] for s in spins)
        figures["spin_median_err_deg"] = statistics.median(s["err_deg"] for s in spins)
    if args.json:
        print(json.dumps({"timing": timing, "spin": spins, "drive": drive, "figures": figures}, indent=2))
        return EXIT_OK
    print(f"particle filter update on a real scan (default world), median of {args.updates} updates:")
    print(f"  {'particles':>9} {'beams':>5}  {'ours ms':>8}  {'BASELINE numpy ms':>17}  {'speedup':>7}  loglik |diff|")
    for r in timing:
        print(f"  {r['particles']:>9} {r['beams']:>5}  {r['update_ms']:8.2f}  {r['baseline_ms']:17.2f}  "
              f"{r['speedup']:6.1f}x  {r['loglik_max_abs_diff']:.1e}")
    if spins:
        print("localization spin (2 pi at 0.8 rad/s, then 3 forced updates) from a guess 0.5 m and 20 deg off:")
        print("  " + "  ".join(f"s{s['seed']}: {s['err_cm']:.1f} cm {s['err_deg']:.2f} deg" for s in spins))
        print(f"  median over {len(spins)} generated worlds: {figures['spin_median_err_cm']:.2f} cm, "
              f"{figures['spin_median_err_deg']:.2f} deg; worst {max(s['err_cm'] for s in spins):.2f} cm, "
              f"{max(s['err_deg'] for s in spins):.2f} deg")
    print(f"driving {drive['distance_m']:.1f} m in circles (box world, default odometry drift): worst error "
          f"{drive['worst_err_cm']:.2f} cm / {drive['worst_err_deg']:.2f} deg, median {drive['median_err_cm']:.2f} cm; "
          f"odometry alone {drive['odometry_err_cm']:.1f} cm off at the end; contacts {drive['contacts']}")
    print("targets:")
    print("\n".join(verdict_lines(figures, LOC_TARGETS)))
    return EXIT_OK


def add_parser(bsub) -> None:
    """Add ``mission bench localization`` to the ``mission bench`` subparsers."""
    p = bsub.add_parser("localization", help="particle filter update time and accuracy in the simulator",
                        description="Update time for 500/2000/5000 particles x 60 beams on a real simulated scan "
                                    "beside a BASELINE vectorized-numpy update of the same model; error after the "
                                    "localization spin on generated worlds from a guess 0.5 m and 20 deg off; worst "
                                    "error while driving circles with the default odometry drift.")
    p.add_argument("--updates", type=int, default=60, help="timed updates per particle count (>= 50, default 60)")
    p.add_argument("--worlds", type=int, default=10, help="generated worlds (seeds 1..N) for the spin (default 10)")
    p.add_argument("--distance", type=float, default=50.0, help="metres to drive for tracking (default 50)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_bench_localization)
