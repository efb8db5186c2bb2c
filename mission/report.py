"""Scoring against ground truth, the one place where belief meets truth (MISSION.md section 5).

``score_perception`` matches the robot's confirmed objects to the simulator's true objects;
``score_story`` judges the story from the simulator's state alone (where the coin lies, what each
person actually said, with the ring on the hook and the picture shown as they said it, the
simulator's clock) and ``judge`` turns it into the mission's success; ``write_map_png`` draws the map, both trajectories and the objects.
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


def _says(spoken, topic: str):
    """The value ``spoken`` (a ``sim.people.Spoken``) gives ``topic``, or None where it does not answer it."""
    return next((v for k, v in (spoken.meaning or ()) if k == topic), None)


def score_story(sim, belief: dict) -> dict:
    """Judge the story from ground truth alone (MISSION.md section 5): what the people actually
    said (``SimTruth.said``: speaker, meaning, the ring on the hook, the picture shown to the
    speaker), where the coin lies, the world's people and the simulator's clock.

    Success: a woman said yes to the proposal (her reply, she the speaker) with the ring of her
    favourite colour on the hook as she said it, at most ``time_budget`` s of simulated time after
    the start; she matches Gargamel's preference and is willing; Gargamel's last reply about her
    before her yes approved her, and a picture had been shown to him (the robot standing in front
    of him) within ``SHOWN_WINDOW`` s before he was asked; a coin lies inside the well of her
    favourite colour. ``judged_reasons`` says what truth shows against each condition that fails.

    ``belief`` is the robot's side (woman, favourite colour, approved, final answer): reported
    next to the truth, never judged. The woman judged is the one who said yes; without one, the
    robot's woman."""
    world = sim.world
    garg = world.gargamel
    said = sim.truth.said
    women = {p.name: p for p in world.women}
    budget = float(world.time_budget)
    yeses = [u for u in said if u.speaker in women and _says(u, "marry") is True]
    yes = next((u for u in yeses if u.ring == women[u.speaker].favourite_colour), yeses[0] if yeses else None)
    woman = yes.speaker if yes is not None else belief.get("woman")
    person = women.get(woman)
    fav_true = person.favourite_colour if person else None
    coin_wells = sim.truth.coin_wells()
    matches = bool(person and person.hair == garg.prefers)
    willing = bool(person and person.will_marry)
    until = yes.stamp if yes is not None else float("inf")
    about_her = [u for u in said if u.speaker == garg.name and u.about == woman and _says(u, "approve") is not None
                 and u.stamp <= until]
    last = about_her[-1] if about_her else None
    approved = bool(last is not None and _says(last, "approve") and last.shown_at is not None)

    reasons = []
    if person is None:
        reasons.append("no woman said yes" + (f" ({woman!r} is no woman of this world)" if woman else ""))
    elif yes is None:
        answers = [_says(u, "marry") for u in said if u.speaker == woman and _says(u, "marry") is not None]
        reasons.append(f"{woman} said no" if answers else f"{woman} never answered a proposal")
    else:
        if yes.ring != fav_true:
            reasons.append(f"the ring on the hook was {yes.ring or 'none'} when {woman} said yes, not {fav_true}")
        if yes.stamp > budget:
            reasons.append(f"{woman} said yes at {yes.stamp:.1f} s of simulated time, past the {budget:g} s budget")
    if person is not None:
        if not matches:
            reasons.append(f"{woman} does not match Gargamel's preference")
        if not willing:
            reasons.append(f"{woman} is not willing")
        if last is None:
            reasons.append(f"Gargamel never answered whether he likes {woman}")
        elif not _says(last, "approve"):
            reasons.append(f"Gargamel said no to {woman}")
        elif last.shown_at is None:
            reasons.append(f"Gargamel approved {woman} without a picture shown to him")
        if fav_true not in coin_wells:
            reasons.append(f"no coin lies in the {fav_true} well")
    ok = not reasons
    return {
        "gargamel_found": belief.get("gargamel_found", False),
        "woman": woman,
        "woman_believed": belief.get("woman"),
        "favourite_colour": belief.get("favourite_colour"),
        "favourite_colour_true": fav_true,
        "approved": belief.get("approved"),
        "coin_in_well": fav_true is not None and fav_true in coin_wells,
        "coins_in_wells": coin_wells,
        "ring_held_colour": yes.ring if yes is not None else sim.truth.held_ring_colour(),
        "final_answer": belief.get("final_answer"),
        "said_yes_truth": yes is not None,
        "said_yes_at_s": round(yes.stamp, 3) if yes is not None else None,
        "matches_preference": matches,
        "approved_by_gargamel_truth": approved,
        "approval_at_s": round(last.stamp, 3) if approved else None,
        "picture_shown_to_gargamel_at_s": round(last.shown_at, 3) if approved else None,
        "willing_truth": willing,
        "within_budget_truth": yes is not None and yes.stamp <= budget,
        "judged_success": ok,
        "judged_reasons": reasons,
    }


def judge(robot_outcome, story: dict) -> tuple[bool, str]:
    """The mission's success and reason. Success needs the truth's judgement (``score_story``); the
    robot's own outcome can fail a mission (it must also have stopped with success) but never pass
    one. A robot that believed it succeeded where truth disagrees gets a reason saying what truth
    shows."""
    status, reason = robot_outcome
    if status == "success" and not story["judged_success"]:
        # the details in brackets: reason_head groups these failures under one head across missions
        return False, f"the robot believed it succeeded, but the ground truth disagrees ({'; '.join(story['judged_reasons'])})"
    return status == "success" and bool(story["judged_success"]), reason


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
