"""What more than one benchmark uses: the laser keyword arguments of a particle-filter update,
one RGB-D frame pair from a pose the bench puts the robot at, and the PASS/FAIL lines of figures
against targets."""

from __future__ import annotations


def scan_kwargs(s) -> dict:
    """The laser keyword arguments of ``ParticleFilter.update`` for the scan ``s``."""
    return {"range_max": s.range_max, "range_min": s.range_min, "mount_xy": s.mount_xy}


def verdict_lines(figures, targets):
    """One PASS/FAIL line per ``key -> (comparison, bound)`` of ``targets`` ('not measured' when absent)."""
    lines = []
    for key, (op, bound) in targets.items():
        v = figures.get(key)
        if v is None:
            lines.append(f"  {key:<24} {op} {bound:g}: not measured")
            continue
        ok = v <= bound if op == "<=" else v >= bound
        lines.append(f"  {key:<24} {op} {bound:g}: {v:.2f}  {'PASS' if ok else 'FAIL'}")
    return lines


def frame_at(sim, pose, *, settle: float = 0.25):
    """Put the simulated robot at ``pose`` (x, y, yaw), let the camera take a frame for ``settle``
    s of simulated time, and return ``(rgb, depth)`` (the camera's stamped images)."""
    r = sim.robot
    sim.place_robot(pose)
    r.set_camera_rate(5.0)
    sim.step(settle)
    r.set_camera_rate(0.0)
    ims = r.read_images()
    return next(i for i in ims if i.data.ndim == 3), next(i for i in ims if i.data.ndim == 2)
