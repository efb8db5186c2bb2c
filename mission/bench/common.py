"""What more than one benchmark uses: the laser keyword arguments of a particle-filter update
and the PASS/FAIL lines of figures against targets."""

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
