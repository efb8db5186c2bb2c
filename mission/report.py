"""Scoring against ground truth, the one place where belief meets truth (MISSION.md section 5).

``score_perception`` matches the robot's confirmed objects to the simulator's true objects;
``score_story`` judges the story from the simulator's state (where the coin lies, which ring hangs
on the hook, what was said); ``write_map_png`` draws the map, both trajectories and the objects.
"""

from __future__ import annotations

import numpy as np
from robot_api.platform import ROBOT_RADIUS

MATCH_RADIUS = {"face": 0.5, "ring": 0.35, "cylinder": 0.35}  # m: farther is a false confirmation


def true_objects(sim) -> dict[str, list[dict]]:
    t = sim.truth
    faces = [{"label": f["name"], "position": tuple(f["position"]), "normal": tuple(f["normal"])} for f in t.faces()]
    # rings are scored where they hung (a taken ring has moved with the hook)
    rings = [{"label": r["colour"], "position": tuple(body.centre), "normal": tuple(r["normal"])}
             for r, body in zip(t.rings(), sim.scene.rings)]
    wells = [{"label": w["colour"], "position": tuple(w["position"]), "normal": None} for w in t.wells()]
    return {"face": faces, "ring": rings, "cylinder": wells}


def _label(obj, kind):
    return getattr(obj, "identity", None) if kind == "face" else getattr(obj, "colour", None)


def approach_ok(grid, dist_field, approach, obj_pos, normal, clearance: float) -> bool:
    """The approach pose lies in free space with ``clearance`` to the walls, on the object's free side."""
    if approach is None:
        return False
    x, y = approach[0], approach[1]
    r, c = grid.world_to_cell(x, y)
    if not grid.in_bounds(r, c) or not grid.free[r, c]:
        return False
    if dist_field[r, c] < clearance:
        return False
    if normal is not None and (x - obj_pos[0]) * normal[0] + (y - obj_pos[1]) * normal[1] <= 0:
        return False
    return True


def match_objects(claimed, true, radius: float) -> list[tuple[int, int, float]]:
    """The best one-to-one matching of ``claimed`` positions to ``true`` positions (x, y; z is
    ignored): the assignment with the least total floor-plane distance among those that match the
    most pairs closer than ``radius`` (``scipy.optimize.linear_sum_assignment`` on the distance
    matrix, each pair farther than ``radius`` costing more than any set of gated pairs can). Returns
    ``(claimed index, true index, distance)`` triples, by claimed index; the result does not depend
    on the order of either list (ties of exactly equal distances aside)."""
    from scipy.optimize import linear_sum_assignment

    if not len(claimed) or not len(true):
        return []
    a = np.asarray([(p[0], p[1]) for p in claimed], dtype=float)
    b = np.asarray([(p[0], p[1]) for p in true], dtype=float)
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    gated = d > radius
    # a gated pair costs more than all the gated-in pairs together: the solver first maximises the
    # number of matches within the radius, then minimises their total distance
    big = radius * (min(d.shape) + 1) + 1.0
    rows, cols = linear_sum_assignment(np.where(gated, big, d))
    return [(int(i), int(j), float(d[i, j])) for i, j in zip(rows, cols) if not gated[i, j]]


def score_perception(sim, confirmed: dict[str, list]) -> dict:
    """Per type, each confirmed object matched to at most one true object by ``match_objects``
    (optimal, gated at ``MATCH_RADIUS``; unmatched confirmations are false, unmatched true objects
    missed): true, confirmed, matched, false, missed, position error median and p90 (m, in the
    floor plane), approach validity, colour or identity accuracy."""
    from scipy import ndimage

    grid = sim.world.grid
    occ = grid.occupied
    dist = ndimage.distance_transform_edt(~occ) * grid.resolution - grid.resolution / 2
    truth = true_objects(sim)
    out = {}
    for kind in ("face", "ring", "cylinder"):
        tr = truth[kind]
        objs = list(confirmed.get(kind, []))
        pairs = match_objects([o.position for o in objs], [t["position"] for t in tr], MATCH_RADIUS[kind])
        errors, labels_ok, approach_valid = [], [], []
        for i, j, d in pairs:
            o = objs[i]
            errors.append(d)
            labels_ok.append(_label(o, kind) == tr[j]["label"])
            approach_valid.append(approach_ok(grid, dist, getattr(o, "approach", None), tr[j]["position"],
                                              tr[j]["normal"], ROBOT_RADIUS + 0.05))
        matched = len(pairs)
        false = len(objs) - matched
        e = np.array(errors)
        entry = {
            "true": len(tr), "confirmed": len(objs), "matched": matched, "false": false,
            "missed": len(tr) - matched,
            "position_error_median_m": round(float(np.median(e)), 4) if len(e) else None,
            "position_error_p90_m": round(float(np.percentile(e, 90)), 4) if len(e) else None,
            "approach_valid": round(float(np.mean(approach_valid)), 4) if approach_valid else None,
        }
        key = "identity_accuracy" if kind == "face" else "colour_accuracy"
        entry[key] = round(float(np.mean(labels_ok)), 4) if labels_ok else None
        out[kind + "s"] = entry
    return out


def score_story(sim, bb_story: dict) -> dict:
    """Judge the story from ground truth: the coin in her well, her ring on the hook when she said
    yes, she matches his taste, he approved her, she is willing."""
    world = sim.world
    woman = bb_story.get("woman")
    person = next((p for p in world.women if p.name == woman), None)
    garg = world.gargamel
    fav_true = person.favourite_colour if person else None
    coin_wells = sim.truth.coin_wells()
    held = sim.truth.held_ring_colour()
    matches = bool(person and person.hair == garg.prefers)
    approved_truth = bool(person and (person.name in garg.approves if garg.approves is not None else matches))
    said_yes = bool(bb_story.get("said_yes"))
    ok = bool(person and fav_true in coin_wells and held == fav_true and matches and approved_truth
              and person.will_marry and said_yes)
    return {
        "gargamel_found": bb_story.get("gargamel_found", False),
        "woman": woman,
        "favourite_colour": bb_story.get("favourite_colour"),
        "favourite_colour_true": fav_true,
        "approved": bb_story.get("approved"),
        "coin_in_well": fav_true is not None and fav_true in coin_wells,
        "coins_in_wells": coin_wells,
        "ring_held_colour": held,
        "final_answer": bb_story.get("final_answer"),
        "matches_preference": matches,
        "approved_by_gargamel_truth": approved_truth,
        "willing_truth": bool(person and person.will_marry),
        "judged_success": ok,
    }


def write_map_png(path, sim, true_traj, est_traj, confirmed: dict[str, list]) -> None:
    """Map, true and estimated trajectories, confirmed objects against the true ones."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from sim.meshes import PAINT

    grid = sim.world.grid
    fig = Figure(figsize=(8, 8), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    img = np.full(grid.shape, 0.93)
    img[grid.occupied] = 0.15
    img[grid.unknown] = 0.7
    xmin, xmax, ymin, ymax = grid.extent()
    ax.imshow(img, cmap="gray", vmin=0, vmax=1, extent=(xmin, xmax, ymin, ymax), origin="upper", interpolation="nearest")
    if len(true_traj):
        t = np.asarray(true_traj)
        ax.plot(t[:, 0], t[:, 1], "-", color="tab:blue", lw=1.2, label="true path")
    if len(est_traj):
        e = np.asarray(est_traj)
        ax.plot(e[:, 0], e[:, 1], "--", color="tab:orange", lw=1.0, label="estimated path")
    truth = true_objects(sim)
    for kind, marker in (("face", "s"), ("ring", "o"), ("cylinder", "D")):
        for t in truth[kind]:
            colour = PAINT.get(t["label"], (0.5, 0.2, 0.6))
            ax.plot(t["position"][0], t["position"][1], marker, mfc="none", mec="k", ms=11, mew=1.0)
            ax.plot(t["position"][0], t["position"][1], marker, mfc="none", mec=colour, ms=9, mew=1.5)
        for o in confirmed.get(kind, []):
            lab = _label(o, kind)
            colour = PAINT.get(lab, (0.5, 0.2, 0.6))
            ax.plot(o.position[0], o.position[1], "x", color=colour, ms=8, mew=2)
            if kind == "face" and lab:
                ax.annotate(lab, (o.position[0], o.position[1]), fontsize=7, xytext=(4, 4), textcoords="offset points")
    ax.plot([], [], "s", mfc="none", mec="k", label="true object")
    ax.plot([], [], "x", color="k", label="confirmed (robot's belief)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{sim.world.name}: trajectory and objects")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_aspect("equal")
    fig.savefig(str(path))


def world_targets(sim) -> list[dict]:
    """Every object of the world from the simulator's truth: kind, position, wall normal (faces,
    rings, posters) and well index (cylinders)."""
    t = sim.truth
    out = [{"kind": "face", "position": f["position"], "normal": f["normal"], "well": None} for f in t.faces()]
    out += [{"kind": "ring", "position": r["position"], "normal": r["normal"], "well": None} for r in t.rings()]
    out += [{"kind": "poster", "position": q["position"], "normal": q["normal"], "well": None} for q in t.posters()]
    out += [{"kind": "cylinder", "position": w["position"], "normal": None, "well": i} for i, w in enumerate(t.wells())]
    return out
