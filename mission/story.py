"""The story (Gargamel's matchmaker) as guarded jobs for the priority selector.

Each job is ``Sequence[guard, action]``: the guard (a condition on the blackboard) says whether
the job is what the story needs now; the action approaches, talks, uses the arm. Jobs are tried in
priority order every tick (later story stages first), so the robot always does the most advanced
step it can, and falls back to exploring when what it needs is still unknown.

No single failed step ends a target: every action is wrapped in ``behaviours.nodes.Attempts``
(spaced retries, set aside, taken up again, given up with what was tried). What the jobs ask of
the robot's beliefs is in ``mission.beliefs``; goal geometry in ``mission.goals``.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import py_trees

from behaviours import keys, recovery
from behaviours.connect import Connected
from behaviours.nodes import Attempts, Decide, Guard, is_aside, log, update_entry
from behaviours.arm import TIP_REACH, DropRing, HangRing, PickRing, StowArm, TossCoin
from behaviours.greet import Ask, Show
from behaviours.language import parse_colour, parse_hair_colour, parse_hair_length, parse_yes_no
from behaviours.motion import Approach, Look
from mission import goals
from mission.beliefs import (COIN_JOB, PICK_JOB, face_of, favourite, gargamel, her_ring, her_well, objects_of, subject_face,
                             woman)

Access = py_trees.common.Access
Status = py_trees.common.Status



# ------------------------------------------------------------------ what the robot knows


class WhoIsWho(Connected, py_trees.behaviour.Behaviour):
    """Reads the gallery once: who is Gargamel (by role, not by name). Always FAILURE (the
    selector goes on to the jobs).

    Blackboard:
        GARGAMEL [w]
    """

    def __init__(self, name: str = "Who is who"):
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.GARGAMEL, access=Access.WRITE)

    def update(self) -> Status:
        if self.bb.get(keys.GARGAMEL) is None:
            names = [g.name for g in self.robot.gallery() if g.role == "gargamel"]
            self.bb.set(keys.GARGAMEL, names[0] if names else "gargamel")
            self.feedback_message = f"gargamel is {self.bb.get(keys.GARGAMEL)}"
        return Status.FAILURE


def progress_summary(bb) -> str:
    """What the robot was at and what it had tried, for a reason given when time runs out."""
    parts = []
    w = bb.get(keys.WOMAN)
    if w is not None:
        parts.append(f"courting {w}" + (f" ({favourite(bb)})" if favourite(bb) else ""))
    elif bb.get(keys.PREFS) is None:
        parts.append("gargamel not found yet" if face_of(bb, gargamel(bb)) is None else "learning gargamel's taste")
    aside = [f"{k.replace('|', ' for ')} ({e['reasons'][-1]})" for k, e in bb.get(keys.ATTEMPTS).items() if e["aside"]]
    if aside:
        parts.append("set aside: " + "; ".join(aside))
    out = {n: r for n, r in bb.get(keys.REJECTED).items()}
    if out:
        parts.append("out: " + "; ".join(f"{n}: {r}" for n, r in out.items()))
    rec = recovery.counts(bb.get(keys.RECOVERIES))
    if rec:
        parts.append("recoveries: " + ", ".join(f"{k} x{n}" for k, n in rec.items()))
    return "; ".join(parts)


def fail(bb, robot, reason: str) -> None:
    if bb.get(keys.OUTCOME) is None:
        bb.set(keys.OUTCOME, ("failure", reason))
        log(bb, robot, f"mission failed: {reason}")


def reject(bb, robot, name: str, reason: str) -> None:
    rejected = dict(bb.get(keys.REJECTED))
    rejected[name] = reason
    bb.set(keys.REJECTED, rejected)
    if bb.get(keys.WOMAN) == name:
        bb.set(keys.WOMAN, None)
    if bb.get(keys.APPROVED) == name:
        bb.set(keys.APPROVED, None)
    log(bb, robot, f"{name} is out: {reason}")


# ------------------------------------------------------------------ goals


def face_goal(name_fn: Callable):
    """Candidate poses in front of the face of ``name_fn(bb)`` (mission.goals.face_candidates)."""
    def goal(bb, services=None):
        f = face_of(bb, name_fn(bb))
        return None if f is None else goals.face_candidates(f, services, bb.get(keys.POSE))
    return goal


def well_goal(bb, services):
    """Poses beside the well of her favourite colour, right side toward it, from the robot's side
    around (mission.goals.well_candidates)."""
    well = her_well(bb)
    return None if well is None else goals.well_candidates(well.position, services, bb.get(keys.POSE))


#: After a pick that found no ring on the hook, the next tries shift the tine: (m along the wall,
#: m deeper past the ring's plane, m higher); a miss is an estimate off by a few cm.
PICK_SEARCH = ((0.0, 0.0, 0.0), (0.0, 0.02, 0.0), (0.02, 0.01, 0.0), (-0.02, 0.01, 0.0), (0.0, 0.01, 0.015),
               (0.035, 0.01, 0.0), (-0.035, 0.01, 0.0), (0.0, 0.01, -0.015))
def pick_offset(bb) -> tuple[float, float, float]:
    e = bb.get(keys.ATTEMPTS).get(f"{PICK_JOB}|{favourite(bb)}")
    misses = e.get("misses", 0) if e else 0
    return PICK_SEARCH[misses % len(PICK_SEARCH)]


def pick_target(bb, services=None):
    """Her ring's centre (x, y, z) to put the tine through, shifted by the search after misses,
    and the wall normal it hangs on; None when unknown."""
    r = her_ring(bb)
    if r is None:
        return None
    pose = bb.get(keys.POSE)
    if r.approach is not None:
        n = (-math.sin(r.approach[2]), math.cos(r.approach[2]))  # the pick pose's right vector is -normal
    elif services is not None:
        n = goals.object_normal(r, services.grid, pose[:2])
    else:
        n = None
    along, deeper, up = pick_offset(bb)
    x, y, z = (float(v) for v in r.position)
    if n is not None:
        t = (-n[1], n[0])
        x, y = x + along * t[0] - deeper * n[0], y + along * t[1] - deeper * n[1]
    return (x, y, z + up), n


def ring_goal(bb, services=None):
    """Pick poses for her ring (mission.goals.ring_candidates), shifted with the search."""
    r = her_ring(bb)
    if r is None or services is None:
        return None
    along, _, _ = pick_offset(bb)
    return goals.ring_candidates(r.position, services, bb.get(keys.POSE), approach=r.approach, along=along)


# ------------------------------------------------------------------ the jobs


#: Re-asks of a question whose answer is heard twice before the story acts on it (Ask's ``check``):
#: every answer that decides whom to court, which ring to fetch, or whether she is out is checked,
#: since a misheard answer acted on costs a trip across the arena or the woman who would say yes.
CHECKED_RETRIES = 3


def ask_gargamel_job() -> py_trees.behaviour.Behaviour:
    def known(bb):
        prefs = bb.get(keys.PREFS)
        return (prefs is None or None in prefs) and face_of(bb, gargamel(bb)) is not None

    def got_length(bb, value, text):
        bb.set(keys.PREFS, (value, None))

    def got_colour(bb, value, text):
        bb.set(keys.PREFS, (bb.get(keys.PREFS)[0], value))

    approach = Approach("Go to Gargamel", face_goal(gargamel), extra_keys=(keys.FACES, keys.GARGAMEL))
    ask_len = Ask("Ask hair length", "Hello Gargamel! I am your matchmaker. Do you like women with long or short hair?",
                  parse_hair_length, got_length, retries=CHECKED_RETRIES, write_keys=(keys.PREFS,),
                  check=lambda bb, v: f"Did I hear you right: you like women with {v} hair?")
    ask_col = Ask("Ask hair colour", "And do you like dark or bright hair?", parse_hair_colour, got_colour,
                  retries=CHECKED_RETRIES, write_keys=(keys.PREFS,),
                  check=lambda bb, v: f"Did I hear you right: you like {v} hair?")

    def give_up(bb, robot, target, reason):
        fail(bb, robot, f"could not learn what gargamel likes ({reason})")

    action = Attempts("Talk to Gargamel", py_trees.composites.Sequence("Gargamel", memory=True,
                                                                         children=[approach, ask_len, ask_col]),
                      target=gargamel, give_up=give_up, subject=subject_face(gargamel))
    return py_trees.composites.Sequence("Learn his taste", memory=False,
                                        children=[Guard("Gargamel seen, taste unknown?", known), action])


def choose_woman(bb, robot):
    prefs = bb.get(keys.PREFS)
    gallery = {g.name: g for g in robot.gallery()}
    pose = bb.get(keys.POSE)
    cands = []
    for f in bb.get(keys.FACES):
        g = gallery.get(getattr(f, "identity", None))
        if g is None or g.role != "woman" or g.name in bb.get(keys.REJECTED):
            continue
        if (g.hair_length, g.hair_colour) != tuple(prefs):
            continue
        cands.append((math.hypot(f.position[0] - pose[0], f.position[1] - pose[1]), g.name))
    if not cands:
        return False
    _, name = min(cands)
    bb.set(keys.WOMAN, name)
    log(bb, robot, f"chose {name} (nearest matching woman)")
    return True


def choose_woman_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        prefs = bb.get(keys.PREFS)
        return prefs is not None and None not in prefs and bb.get(keys.WOMAN) is None
    return py_trees.composites.Sequence("Choose a woman", memory=False,
                                        children=[Guard("Taste known, nobody chosen?", ready),
                                                  Decide("Pick the nearest match", choose_woman)])


def ask_colour_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        return w is not None and w not in bb.get(keys.FAVOURITE) and face_of(bb, w) is not None

    def got(bb, value, text):
        fav = dict(bb.get(keys.FAVOURITE))
        fav[bb.get(keys.WOMAN)] = value
        bb.set(keys.FAVOURITE, fav)

    seq = py_trees.composites.Sequence("Her colour", memory=True, children=[
        Approach("Go to her", face_goal(woman), extra_keys=(keys.FACES, keys.WOMAN)),
        Ask("Ask her colour", lambda bb: f"Hello {bb.get(keys.WOMAN)}! What is your favourite colour?", parse_colour,
            got, retries=CHECKED_RETRIES, write_keys=(keys.FAVOURITE,), extra_keys=(keys.WOMAN,),
            check=lambda bb, v: f"Did I hear you right: your favourite colour is {v}?"),
    ])
    action = Attempts("Ask her favourite colour", seq, target=woman, subject=subject_face(woman),
                      give_up=lambda bb, robot, t, reason: reject(bb, robot, t, f"could not ask her ({reason})"))
    return py_trees.composites.Sequence("Learn her colour", memory=False, children=[Guard("Chosen, colour unknown?", ready), action])


def infeasible_job() -> py_trees.behaviour.Behaviour:
    """Once the arena is explored, a woman whose colour has no ring or no well cannot be courted."""
    def stuck(bb):
        w, c = bb.get(keys.WOMAN), favourite(bb)
        if w is None or c is None or not bb.get(keys.EXPLORED):
            return False
        return (not objects_of(bb, keys.RINGS, c) and bb.get(keys.RING) != c) or \
               (not objects_of(bb, keys.CYLINDERS, c) and bb.get(keys.COIN) != c)

    def act(bb, robot):
        c = favourite(bb)
        what = "ring" if not objects_of(bb, keys.RINGS, c) and bb.get(keys.RING) != c else "well"
        lost = any(kind == "ring_lost" and f"the {c} ring" in why for _, kind, why in bb.get(keys.RECOVERIES))
        if what == "ring" and lost:
            reject(bb, robot, bb.get(keys.WOMAN), f"her {c} ring fell off the hook and no other {c} ring is in the arena")
        else:
            reject(bb, robot, bb.get(keys.WOMAN), f"no {what} of colour {c} in the arena")
    return py_trees.composites.Sequence("Cannot court her", memory=False,
                                        children=[Guard("Explored, her ring or well missing?", stuck), Decide("Next candidate", act)])


def approval_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        return (w is not None and favourite(bb) is not None and bb.get(keys.APPROVED) != w
                and face_of(bb, gargamel(bb)) is not None)

    def picture(bb):
        f = face_of(bb, bb.get(keys.WOMAN))
        img = getattr(f, "image", None) if f is not None else None
        return None if img is None else np.asarray(img)

    def got(bb, value, text):
        if value:
            bb.set(keys.APPROVED, bb.get(keys.WOMAN))
        else:
            rejected = dict(bb.get(keys.REJECTED))
            rejected[bb.get(keys.WOMAN)] = "gargamel does not like her"
            bb.set(keys.REJECTED, rejected)
            bb.set(keys.WOMAN, None)

    seq = py_trees.composites.Sequence("Show Gargamel", memory=True, children=[
        Approach("Back to Gargamel", face_goal(gargamel), extra_keys=(keys.FACES, keys.GARGAMEL)),
        Show("Show her picture", picture, extra_keys=(keys.FACES, keys.WOMAN)),
        Ask("Ask approval", lambda bb: f"This is {bb.get(keys.WOMAN)}. Do you like her?", parse_yes_no, got,
            retries=CHECKED_RETRIES, write_keys=(keys.APPROVED, keys.REJECTED, keys.WOMAN), extra_keys=(keys.WOMAN,),
            check=lambda bb, v: f"Just to be sure: do you like {bb.get(keys.WOMAN)}?"),
    ])
    action = Attempts("Gargamel's approval", seq, target=woman, subject=subject_face(gargamel),
                      give_up=lambda bb, robot, t, reason: reject(bb, robot, t, f"no approval ({reason})"))
    return py_trees.composites.Sequence("Gargamel approves?", memory=False, children=[Guard("Her colour known, not approved?", ready), action])


TOSS_CHECK_DISTANCES = (1.1, 1.0, 1.25, 0.9)  # m from the well's centre: the floor around it is in view
STRAY_COIN = (0.03, 1.2)  # m beyond the well's rim, and at most from its centre: a coin that missed


def _dist_to_toss(bb, coin) -> float:
    toss = bb.get(keys.TOSS)
    return math.hypot(coin.position[0] - toss[2][0], coin.position[1] - toss[2][1])


def coins_beside_the_well(bb) -> list:
    """Coins seen on the floor since the last toss, beside its well (not at its foot)."""
    toss = bb.get(keys.TOSS)
    if toss is None:
        return []
    _, _, _, before = toss
    return [o for o in bb.get(keys.COINS) if o.id not in before
            and goals.WELL_RADIUS + STRAY_COIN[0] <= _dist_to_toss(bb, o) <= STRAY_COIN[1]]


def toss_view_goal(offset: float):
    """Poses facing the tossed-at well from ``TOSS_CHECK_DISTANCES``, at ``offset`` rad around
    it from the robot's side (then further round), to see the floor beside it."""
    def goal(bb, services):
        toss, pose = bb.get(keys.TOSS), bb.get(keys.POSE)
        if toss is None or pose is None:
            return None
        wx, wy = toss[2]
        base = math.atan2(pose[1] - wy, pose[0] - wx) + offset
        out = []
        for d in TOSS_CHECK_DISTANCES:
            for k in range(12):
                a = base + (k + 1) // 2 * (1 if k % 2 else -1) * math.pi / 12
                x, y = wx + d * math.cos(a), wy + d * math.sin(a)
                if services.clearance(x, y) >= goals.ROBOT_RADIUS + 0.05:
                    out.append((x, y, math.atan2(wy - y, wx - x)))
        return out
    return goal


def toward_well(bb):
    """Headings at the tossed-at well and either side of it (the floor around it)."""
    toss, pose = bb.get(keys.TOSS), bb.get(keys.POSE)
    if toss is None or pose is None:
        return ()
    a = math.atan2(toss[2][1] - pose[1], toss[2][0] - pose[0])
    return (a, a + 0.45, a - 0.45)


def coin_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        c = favourite(bb)
        # the hook must be free (the coin leaves where a held ring hangs); a ring of her colour on
        # the hook means her well has a coin already (the ring is picked only after the coin)
        return (w is not None and bb.get(keys.APPROVED) == w and c is not None and bb.get(keys.COIN) != c
                and bb.get(keys.RING) is None and bool(objects_of(bb, keys.CYLINDERS, c)))

    def well_centre(bb):
        well = her_well(bb)
        return None if well is None else (well.position[0], well.position[1])

    def remember(bb, robot):
        well = her_well(bb)
        if well is None:
            return False
        bb.set(keys.TOSS, (robot.now(), favourite(bb), (float(well.position[0]), float(well.position[1])),
                           frozenset(o.id for o in bb.get(keys.COINS))))
        return True

    def done(bb, robot):
        c = favourite(bb)
        bb.set(keys.TOSSED, list(bb.get(keys.TOSSED)) + [c])
        strays = coins_beside_the_well(bb)
        if strays:  # the coin bounced out: the toss is to be done again (while coins are left)
            x, y = strays[0].position[0], strays[0].position[1]
            log(bb, robot, f"a coin lies beside the {c} well at ({x:.2f}, {y:.2f}): toss again")
            recovery.record(bb, robot.now(), "re_toss", f"a coin seen on the floor {_dist_to_toss(bb, strays[0]):.2f} m "
                                                        f"from the {c} well's centre after the toss")
            bb.set(keys.TOSS, None)
            return
        bb.set(keys.COIN, c)
        log(bb, robot, f"coin tossed into the {c} well")

    well_keys = (keys.CYLINDERS, keys.WOMAN, keys.FAVOURITE, keys.TOSS, keys.ATTEMPTS)
    check = py_trees.decorators.FailureIsSuccess(name="Check the toss (best effort)", child=py_trees.composites.Sequence(
        "Check the toss", memory=True, children=[
            Approach("Step back from the well", toss_view_goal(0.0), extra_keys=well_keys),
            Look("Look at the floor by the well", toward_well, dwell=1.0, extra_keys=well_keys),
            Approach("Round the well", toss_view_goal(2 * math.pi / 3), extra_keys=well_keys),
            Look("Look at the floor there", toward_well, dwell=1.0, extra_keys=well_keys)]))
    seq = py_trees.composites.Sequence("Wishing well", memory=True, children=[
        StowArm("Stow"),
        Approach("Go to the well", well_goal, mode="fine", extra_keys=well_keys),
        Decide("Remember the toss", remember),
        TossCoin("Toss a coin", well_centre, extra_keys=well_keys),
        check,
        Decide("Coin done", done),
    ])
    def give_up(bb, robot, t, reason):
        if "no coins left" in reason and t in bb.get(keys.TOSSED):
            # a coin went over her well before and the check judged it a miss (a coin seen on the
            # floor beside it, which may be a false sighting): going on with it is her only chance
            bb.set(keys.COIN, t)
            log(bb, robot, f"no coins left; a coin went over the {t} well before (judged a miss): going on with it")
            return
        reject(bb, robot, bb.get(keys.WOMAN), f"could not toss a coin into the {t} well ({reason})")

    action = Attempts(COIN_JOB, seq, target=favourite, subject=her_well, final=lambda why: "no coins left" in why,
                      give_up=give_up)
    return py_trees.composites.Sequence("Toss a coin", memory=False, children=[Guard("Approved, coin not tossed?", ready), action])


def ring_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        c = favourite(bb)
        return (w is not None and bb.get(keys.APPROVED) == w and c is not None and bb.get(keys.COIN) == c
                and bb.get(keys.RING) != c and bool(objects_of(bb, keys.RINGS, c)))

    def ring_centre(bb):
        got = pick_target(bb)
        return None if got is None else got[0]

    def done(bb, robot):
        bb.set(keys.RING, favourite(bb))
        r = her_ring(bb)
        if r is not None:  # that ring has left the wall: not to be picked there again (unless hung back)
            bb.set(keys.DROPPED, list(bb.get(keys.DROPPED)) + [(r.position[0], r.position[1])])
            bb.set(keys.RING_HOME, (favourite(bb), tuple(float(v) for v in r.position),
                                    None if r.approach is None else tuple(float(v) for v in r.approach)))

    def view_goal(bb, services):
        r = her_ring(bb)
        return None if r is None else goals.view_candidates(r, services, bb.get(keys.POSE), distances=RING_VIEW_DISTANCES)

    def toward(bb):
        r, pose = her_ring(bb), bb.get(keys.POSE)
        return () if r is None else (math.atan2(r.position[1] - pose[1], r.position[0] - pose[0]),)

    ring_keys = (keys.RINGS, keys.WOMAN, keys.FAVOURITE, keys.DROPPED, keys.ATTEMPTS)
    # the hole is 11 cm across: the pick needs the ring's centre to about 2 cm, so the robot first
    # looks at it from close in front, still, and the close, frontal detections (weighted by
    # quality) refine the estimate the pick pose comes from; after a miss it looks again
    close_look = py_trees.decorators.FailureIsSuccess(name="Close look (best effort)", child=py_trees.composites.Sequence(
        "Close look", memory=True, children=[
            Approach("Go before the ring", view_goal, extra_keys=ring_keys),
            Look("Look at the ring", toward, dwell=RING_LOOK_DWELL, extra_keys=ring_keys)]))
    seq = py_trees.composites.Sequence("Ring", memory=True, children=[
        StowArm("Stow"),
        close_look,
        Approach("Go to the ring", ring_goal, mode="fine", extra_keys=ring_keys),
        PickRing("Pick the ring", ring_centre, extra_keys=ring_keys),
        Decide("Ring done", done),
    ])
    action = Attempts(PICK_JOB, seq, target=favourite, subject=her_ring,
                      give_up=lambda bb, robot, t, reason: reject(bb, robot, bb.get(keys.WOMAN),
                                                                  f"could not pick the {t} ring ({reason})"))
    return py_trees.composites.Sequence("Get the ring", memory=False, children=[Guard("Coin in, ring not held?", ready), action])


def propose_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        c = favourite(bb)
        return w is not None and bb.get(keys.APPROVED) == w and c is not None and bb.get(keys.RING) == c

    def got(bb, value, text):
        bb.set(keys.ANSWER, text)
        if value:
            bb.set(keys.OUTCOME, ("success", f"{bb.get(keys.WOMAN)} said yes"))
        else:
            rejected = dict(bb.get(keys.REJECTED))
            rejected[bb.get(keys.WOMAN)] = "she refused"
            bb.set(keys.REJECTED, rejected)
            bb.set(keys.WOMAN, None)
            bb.set(keys.APPROVED, None)

    seq = py_trees.composites.Sequence("Proposal", memory=True, children=[
        Approach("Go to her with the ring", face_goal(woman), extra_keys=(keys.FACES, keys.WOMAN)),
        Ask("Propose", "Will you marry Gargamel?", parse_yes_no, got, retries=CHECKED_RETRIES,
            write_keys=(keys.ANSWER, keys.OUTCOME, keys.REJECTED, keys.WOMAN, keys.APPROVED),
            check=lambda bb, v: "Just to be sure: will you marry Gargamel?"),
    ])
    action = Attempts("Propose", seq, target=woman, subject=subject_face(woman),
                      give_up=lambda bb, robot, t, reason: reject(bb, robot, t, f"could not propose ({reason})"))
    return py_trees.composites.Sequence("Propose", memory=False, children=[Guard("Ring in hand?", ready), action])


MISSING = ("no ring of colour", "no well of colour")


def _missing(reason: str) -> bool:
    return reason.startswith(MISSING)


def second_pass(bb, robot) -> bool:
    """The story would end (whatever the reason: a woman or Gargamel never met, women put out
    because their ring or well was never seen). Once a mission, explore the arena again on a
    denser tour (``behaviours.wander.SECOND_PASS``: every wall seen from nearer and more head-on,
    where the detectors are surest) to search for what the first tour missed; True when it starts."""
    if bb.get(keys.EXPLORE_PASS) >= 2:
        return False
    who = {n: r for n, r in bb.get(keys.REJECTED).items() if _missing(r)}
    what = "; ".join(f"{n}: {r}" for n, r in who.items()) or give_up_reason(bb, robot)
    bb.set(keys.EXPLORE_PASS, 2)
    bb.set(keys.EXPLORE_TOUR, None)  # the wander job computes the second tour from here
    bb.set(keys.EXPLORE_INDEX, 0)
    bb.set(keys.EXPLORED, False)
    recovery.record(bb, robot.now(), "reconsider", f"second exploration pass ({what})")
    log(bb, robot, f"exploring the arena again to search for what the first tour missed ({what})")
    return True


def found_again_job() -> py_trees.behaviour.Behaviour:
    """A woman put out because her ring or well was never seen: once both are known (the second
    tour found what was missing), she is back in the story."""
    def back(bb):
        return [n for n, r in bb.get(keys.REJECTED).items() if _missing(r) and _courtable(bb, bb.get(keys.FAVOURITE).get(n))]

    def act(bb, robot):
        rejected = dict(bb.get(keys.REJECTED))
        for n in back(bb):
            log(bb, robot, f"{n} is back in the story: her {bb.get(keys.FAVOURITE).get(n)} ring and well are known now")
            rejected.pop(n)
        bb.set(keys.REJECTED, rejected)
    return py_trees.composites.Sequence("She is back", memory=False, children=[
        Guard("Her missing ring or well found?", lambda bb: bool(back(bb))), Decide("Back in the story", act)])


def _courtable(bb, c) -> bool:
    return c is not None and (bool(objects_of(bb, keys.RINGS, c)) or bb.get(keys.RING) == c) and \
        (bool(objects_of(bb, keys.CYLINDERS, c)) or bb.get(keys.COIN) == c)


def give_up_reason(bb, robot) -> str:
    """Why the story cannot go on once everything is explored and nothing is left to try."""
    if face_of(bb, gargamel(bb)) is None:
        return "gargamel not found"
    if bb.get(keys.PREFS) is None or None in bb.get(keys.PREFS):
        return "could not learn what gargamel likes"
    rejected = bb.get(keys.REJECTED)
    reasons = list(rejected.values())
    if any(r == "she refused" for r in reasons):
        return "no willing woman"
    for r in reasons:
        if r.startswith("no ring of colour") or r.startswith("no well of colour"):
            return r
    if any(r == "gargamel does not like her" for r in reasons):
        return "gargamel approves of no woman"
    if reasons:  # every candidate out for a technical reason: say each, with what was tried
        return "could not court any woman: " + "; ".join(f"{n}: {r}" for n, r in rejected.items())
    return "no matching woman found"


# ------------------------------------------------------------------ active perception

VIEW_DISTANCES = (1.0, 0.8, 1.3)  # m in front of a sighting to look at it from
RING_VIEW_DISTANCES = (0.7, 0.85, 1.0)  # m: the close look at a ring before picking it
RING_LOOK_DWELL = 2.0  # s still there: 10 frames at the camera's 5 Hz


LOOK_JOB = "Look closer"


def _open_sightings(bb):
    """Objects worth a closer look, once each: tracks seen but not confirmed, and confirmed faces
    whose identity is not known (seen only obliquely or far: a frontal look names them)."""
    checked = bb.get(keys.CHECKED)
    unnamed = [f for f in bb.get(keys.FACES) if getattr(f, "identity", None) in (None, "unknown")]
    return [t for t in list(bb.get(keys.SIGHTINGS)) + unnamed if t.id not in checked]


def _next_sighting(bb):
    """The sighting to look at next: the nearest one not set aside, else the nearest one."""
    pose = bb.get(keys.POSE)
    opens = _open_sightings(bb)
    if not opens or pose is None:
        return None
    return min(opens, key=lambda o: (is_aside(bb, LOOK_JOB, o.id),
                                     math.hypot(o.position[0] - pose[0], o.position[1] - pose[1])))


def _sighting(bb, track_id):
    return next((o for o in _open_sightings(bb) if o.id == track_id), None)


def look_closer_job() -> py_trees.behaviour.Behaviour:
    """An object seen once or twice but not confirmed: go and look at it from the front, still,
    so that it is confirmed (or rejected) instead of missed. One that cannot be looked at is set
    aside, and looked at again when something new is known."""
    def pick(bb, robot):
        t = _next_sighting(bb)
        if t is None:
            return False
        bb.set(keys.LOOK_TARGET, t)
        return True

    def goal(bb, services):
        t = bb.get(keys.LOOK_TARGET)
        return None if t is None else goals.view_candidates(t, services, bb.get(keys.POSE))

    def heading(bb):
        t, pose = bb.get(keys.LOOK_TARGET), bb.get(keys.POSE)
        return (math.atan2(t.position[1] - pose[1], t.position[0] - pose[0]),) if t is not None else ()

    def done(bb, robot):
        t = bb.get(keys.LOOK_TARGET)
        if t is not None:
            bb.set(keys.CHECKED, set(bb.get(keys.CHECKED)) | {t.id})
            bb.set(keys.LOOK_TARGET, None)

    def give_up(bb, robot, target, reason):
        bb.set(keys.CHECKED, set(bb.get(keys.CHECKED)) | {target})
        log(bb, robot, f"sighting {target} not looked at: {reason}")

    def target(bb):
        t = _next_sighting(bb)
        return None if t is None else t.id

    seq = py_trees.composites.Sequence("Closer look", memory=True, children=[
        Decide("Nearest sighting", pick),
        Approach("Go in front of it", goal, extra_keys=(keys.LOOK_TARGET,)),
        Look("Look at it", heading, dwell=2.0, extra_keys=(keys.LOOK_TARGET,)),
        Decide("Looked", done),
    ])
    action = Attempts(LOOK_JOB, seq, target=target, give_up=give_up, limit=1,
                      subject=lambda bb: _sighting(bb, target(bb)))
    return py_trees.composites.Sequence("Check a sighting", memory=False,
                                        children=[Guard("Unconfirmed sighting?", lambda bb: bool(_open_sightings(bb))), action])


def look_again_job() -> py_trees.behaviour.Behaviour:
    """A target set aside (its approach, pick or toss failed): go and look at it again from the
    front, so that fresh detections re-estimate it; once per round. New detections of it then
    bring it back (``Attempts``)."""
    def candidates(bb):
        out = []
        for k, e in bb.get(keys.ATTEMPTS).items():
            if e["aside"] and e.get("where") is not None and e.get("relooked", -1) < e["rounds"]:
                out.append(k)
        return out

    def pick(bb, robot):
        ks = candidates(bb)
        if not ks:
            return False
        pose = bb.get(keys.POSE)
        entries = bb.get(keys.ATTEMPTS)
        k = min(ks, key=lambda k: math.hypot(entries[k]["where"][0][0] - pose[0], entries[k]["where"][0][1] - pose[1]))
        bb.set(keys.RELOOK_TARGET, k)
        update_entry(bb, k, relooked=entries[k]["rounds"])
        recovery.record(bb, robot.now(), "re_look", f"{k.replace('|', ' for ')}: set aside, looking at it again")
        return True

    def where(bb):
        e = bb.get(keys.ATTEMPTS).get(bb.get(keys.RELOOK_TARGET))
        return None if e is None else _Seen(tuple(e["where"][0]), e["where"][1])

    def goal(bb, services):
        obj = where(bb)
        return None if obj is None else goals.view_candidates(obj, services, bb.get(keys.POSE))

    def heading(bb):
        obj, pose = where(bb), bb.get(keys.POSE)
        return () if obj is None else (math.atan2(obj.position[1] - pose[1], obj.position[0] - pose[0]),)

    seq = py_trees.composites.Sequence("Look again", memory=True, children=[
        Decide("A set-aside target", pick),
        py_trees.decorators.FailureIsSuccess(name="Best effort", child=py_trees.composites.Sequence(
            "Go and look", memory=True, children=[
                Approach("Go in front of it", goal, extra_keys=(keys.RELOOK_TARGET, keys.ATTEMPTS)),
                Look("Look at it again", heading, dwell=2.0, extra_keys=(keys.RELOOK_TARGET, keys.ATTEMPTS))])),
    ])
    return py_trees.composites.Sequence("Look again at a set-aside target", memory=False,
                                        children=[Guard("Set aside, not looked at again?", lambda bb: bool(candidates(bb))),
                                                  seq])


class _Seen:
    """Where a set-aside target was (a stand-in with the fields the goal functions read)."""

    def __init__(self, position, approach):
        self.position, self.approach = position, approach


def _wrong_ring(bb) -> bool:
    """A ring on the hook that the woman now courted does not want (the last one refused), and
    she can be courted to the end: approved, her well and her ring both known (the coin needs a
    free hook). Freed any earlier and she may turn out infeasible while a later woman wants the
    very ring just put away."""
    ring, w, c = bb.get(keys.RING), bb.get(keys.WOMAN), favourite(bb)
    return (ring is not None and w is not None and c is not None and ring != c and bb.get(keys.APPROVED) == w
            and (bb.get(keys.COIN) == c or bool(objects_of(bb, keys.CYLINDERS, c)))
            and bool(objects_of(bb, keys.RINGS, c)))


def _home(bb):
    """Where the ring on the hook hung before it was picked, or None (unknown, or given up)."""
    home = bb.get(keys.RING_HOME)
    return None if home is None or home[0] != bb.get(keys.RING) else home


def hang_back_job() -> py_trees.behaviour.Behaviour:
    """The wrong ring on the hook goes back on the peg it was taken from (the pick in reverse,
    from a pick pose), so that a later woman who wants it can still have it: a ring dropped on the
    floor is lost to the hook. After every try has failed, the hook is freed on the floor instead
    (``drop_ring_job``)."""
    def ready(bb):
        return _wrong_ring(bb) and _home(bb) is not None

    def peg(bb):
        home = _home(bb)
        return None if home is None else home[1]

    def goal(bb, services):
        home = _home(bb)
        if home is None or services is None:
            return None
        return goals.ring_candidates(home[1], services, bb.get(keys.POSE), approach=home[2])

    def done(bb, robot):
        colour, (x, y, _), _ = _home(bb)
        bb.set(keys.RING, None)
        bb.set(keys.RING_HOME, None)
        bb.set(keys.DROPPED, [d for d in bb.get(keys.DROPPED) if math.hypot(d[0] - x, d[1] - y) > 0.05])
        recovery.record(bb, robot.now(), "rehang", f"the {colour} ring back on its peg at ({x:.2f}, {y:.2f}) "
                                                   f"for a later woman, not dropped on the floor")
        log(bb, robot, f"hung the {colour} ring back at ({x:.2f}, {y:.2f})")

    def give_up(bb, robot, t, reason):
        bb.set(keys.RING_HOME, None)  # the hook is freed on the floor instead
        log(bb, robot, f"could not hang the {t} ring back ({reason}): putting it down")

    home_keys = (keys.RING_HOME, keys.RING)
    seq = py_trees.composites.Sequence("Hang it back", memory=True, children=[
        Approach("Go to its peg", goal, mode="fine", extra_keys=home_keys),
        HangRing("Hang the ring on its peg", peg, extra_keys=home_keys),
        Decide("Ring hung back", done)])
    action = Attempts("Hang the ring back", seq, target=lambda bb: bb.get(keys.RING), give_up=give_up)
    return py_trees.composites.Sequence("Hang the old ring back", memory=False,
                                        children=[Guard("Wrong ring on the hook, its peg known?", ready), action])


def drop_ring_job() -> py_trees.behaviour.Behaviour:
    """A wrong ring on the hook whose peg is unknown, or that would not hang back: drop it on the
    floor, so the hook is free for her ring."""
    def ready(bb):
        return _wrong_ring(bb) and _home(bb) is None

    def done(bb, robot):
        bb.set(keys.RING, None)
        pose = bb.get(keys.POSE)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        drops = list(bb.get(keys.DROPPED))
        reach = TIP_REACH + robot.arm.limits()["arm_extend"][1]  # DropRing puts it down at full extension
        drops.append((pose[0] + reach * s, pose[1] - reach * c))  # it lies under the tine, right of the base
        bb.set(keys.DROPPED, drops)

    seq = py_trees.composites.Sequence("Free the hook", memory=True, children=[DropRing("Drop the ring"),
                                                                              Decide("Hook free", done)])
    action = Attempts("Drop the ring", seq, target=lambda bb: bb.get(keys.RING),
                      give_up=lambda bb, robot, t, reason: reject(bb, robot, bb.get(keys.WOMAN),
                                                                  f"could not free the hook of the {t} ring ({reason})"))
    return py_trees.composites.Sequence("Drop the old ring", memory=False, children=[Guard("Wrong ring on the hook?", ready), action])
