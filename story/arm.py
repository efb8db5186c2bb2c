"""The arm's part of the story: the coin into her well, her ring off its peg, a wrong ring hung
back on its peg (or put down), each as a guarded job for the priority selector (see
``story.people``), with the goal geometry each one needs.

A pick or a toss that misses is noticed (no ring on the hook; a coin on the floor beside the well)
and tried again from an adjusted pose; every action is wrapped in ``behaviours.nodes.Attempts``.
"""

from __future__ import annotations

import logging

import math

import py_trees

from behaviours import keys, recovery
from behaviours.arm import TIP_REACH, DropRing, HangRing, PickRing, StowArm, TossCoin
from behaviours.motion import approach, look
from behaviours.nodes import log
from story.library import story_action
from story import goals
from story.beliefs import COIN_JOB, PICK_JOB, favourite, has_coin, her_ring, her_well, objects_of, ring_known, well_known
from story.people import REJECT_WRITES, reject


def well_goal(bb, services):
    """Poses beside the well of her favourite colour, right side toward it, from the robot's side
    around (story.goals.well_candidates)."""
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
    """Pick poses for her ring (story.goals.ring_candidates) for the point the tine goes
    through: shifted with the search along the wall and deeper, so that the poses kept are the
    ones from which the arm reaches that point (a pose at the edge of reach for the ring's centre
    cannot reach 2 cm past it: fresh seed 809 failed 8 picks in a row so, never searching on)."""
    r = her_ring(bb)
    if r is None or services is None:
        return None
    got = pick_target(bb, services)
    if got is not None and got[1] is not None:
        return goals.ring_candidates(got[0], services, bb.get(keys.POSE), approach=r.approach, along=0.0)
    along, _, _ = pick_offset(bb)
    return goals.ring_candidates(r.position, services, bb.get(keys.POSE), approach=r.approach, along=along)


RING_VIEW_DISTANCES = (0.7, 0.85, 1.0)  # m: the close look at a ring before picking it
RING_LOOK_DWELL = 2.0  # s still there: 10 frames at the camera's 5 Hz


TOSS_CHECK_DISTANCES = (1.1, 1.0, 1.25, 0.9)  # m from the well's centre: the floor around it is in view
#: The views of the floor around a well after a toss, each this far round the well from where the
#: robot stands before it (the first from the robot's side). A coin out of the well lies about
#: 0.5 m from its centre, in any direction: from a view 1.1 m out the floor nearer than about 0.7 m
#: is below the camera's field and a strip behind the well is hidden by it, so two views leave gaps
#: (seed 3 under coin_bounce=0.5: a coin 0.54 m in front of the second view, unseen); from three,
#: 120 degrees apart, every direction is in view.
TOSS_VIEWS = (("Step back from the well", 0.0), ("Round the well", 2 * math.pi / 3),
              ("Further round", 2 * math.pi / 3))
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


def coin_due(bb) -> bool:
    """Approved, no coin in her well yet, the hook free, her well and her ring known."""
    w = bb.get(keys.WOMAN)
    c = favourite(bb)
    # the hook must be free (the coin leaves where a held ring hangs); a ring of her colour on
    # the hook means her well has a coin already (the ring is picked only after the coin)
    # her ring known first: a coin tossed for a ring never found is a coin and a trip lost
    return (w is not None and bb.get(keys.APPROVED) == w and c is not None and not has_coin(bb, c)
            and bb.get(keys.RING) is None and bool(objects_of(bb, keys.CYLINDERS, c)) and ring_known(bb, c))


def coin_parts() -> dict:
    """Stow, go beside her well, toss a coin, look at the floor around it (a coin that bounced out
    is tossed again)."""
    def well_centre(bb):
        well = her_well(bb)
        return None if well is None else (well.position[0], well.position[1])

    well_keys = (keys.CYLINDERS, keys.WOMAN, keys.FAVOURITE, keys.TOSS, keys.ATTEMPTS)

    def view(name, offset):  # each view best effort on its own: one that cannot be reached skips only itself
        return py_trees.decorators.FailureIsSuccess(name=f"{name} (best effort)", child=py_trees.composites.Sequence(
            name, memory=True, children=[
                approach(f"{name}: go", toss_view_goal(offset), extra_keys=well_keys),
                look(f"{name}: look at the floor", toward_well, dwell=1.0, extra_keys=well_keys)]))
    check = py_trees.composites.Sequence("Check the toss", memory=True,
                                         children=[view(name, off) for name, off in TOSS_VIEWS])
    seq = py_trees.composites.Sequence("Wishing well", memory=True, children=[
        StowArm("Stow"),
        approach("Go to the well", well_goal, mode="fine", extra_keys=well_keys),
        RememberTheToss.create("Remember the toss"),
        TossCoin("Toss a coin", well_centre, extra_keys=well_keys),
        check,
        CoinDone.create("Coin done"),
    ])
    def give_up(bb, robot, t, reason):
        if "no coins left" in reason and t in bb.get(keys.TOSSED):
            # a coin went over her well before and the check judged it a miss (a coin seen on the
            # floor beside it, which may be a false sighting): going on with it is her only chance
            bb.set(keys.COIN, t)
            log(bb, robot, f"no coins left; a coin went over the {t} well before (judged a miss): going on with it", level=logging.WARNING)
            return
        reject(bb, robot, bb.get(keys.WOMAN), f"could not toss a coin into the {t} well ({reason})")

    return dict(child=seq, target=favourite, subject=her_well, final=lambda why: "no coins left" in why,
                writes=(keys.COIN, *REJECT_WRITES), give_up=give_up)


def ring_due(bb) -> bool:
    """Approved, a coin in her well, her ring known and not on the hook."""
    w = bb.get(keys.WOMAN)
    c = favourite(bb)
    return (w is not None and bb.get(keys.APPROVED) == w and c is not None and has_coin(bb, c)
            and bb.get(keys.RING) != c and bool(objects_of(bb, keys.RINGS, c)))


def ring_parts() -> dict:
    """Stow, a close look at her ring, the pick pose, the pick."""
    def ring_centre(bb):
        got = pick_target(bb)
        return None if got is None else got[0]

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
            approach("Go before the ring", view_goal, extra_keys=ring_keys),
            look("Look at the ring", toward, dwell=RING_LOOK_DWELL, extra_keys=ring_keys)]))
    seq = py_trees.composites.Sequence("Ring", memory=True, children=[
        StowArm("Stow"),
        close_look,
        approach("Go to the ring", ring_goal, mode="fine", extra_keys=ring_keys),
        PickRing("Pick the ring", ring_centre, extra_keys=ring_keys),
        RingDone.create("Ring done"),
    ])
    return dict(child=seq, target=favourite, subject=her_ring, writes=REJECT_WRITES,
                give_up=lambda bb, robot, t, reason: reject(bb, robot, bb.get(keys.WOMAN),
                                                            f"could not pick the {t} ring ({reason})"))


def _wrong_ring(bb) -> bool:
    """A ring on the hook that the woman now courted does not want (the last one refused), and
    she can be courted to the end: approved, her well and her ring both known (the coin needs a
    free hook). Freed any earlier and she may turn out infeasible while a later woman wants the
    very ring just put away."""
    ring, w, c = bb.get(keys.RING), bb.get(keys.WOMAN), favourite(bb)
    return (ring is not None and w is not None and c is not None and ring != c and bb.get(keys.APPROVED) == w
            and well_known(bb, c) and bool(objects_of(bb, keys.RINGS, c)))


def _home(bb):
    """Where the ring on the hook hung before it was picked, or None (unknown, or given up)."""
    home = bb.get(keys.RING_HOME)
    return None if home is None or home[0] != bb.get(keys.RING) else home


def _spare_ring(bb) -> bool:
    """A ring on the hook that the woman courted now does not want: her favourite colour is known
    and another one. Known as soon as she has said it (before Gargamel is asked about her, before
    her well): from then on, carried about, it is only exposed (a ring rests on the tine by
    friction, and every turn pushes it toward the tip). Until her colour is known it stays on the
    hook: she may want the very same colour (the ring is then hers without another pick)."""
    ring, w, c = bb.get(keys.RING), bb.get(keys.WOMAN), favourite(bb)
    return ring is not None and w is not None and c is not None and c != ring


def spare_ring_with_home(bb) -> bool:
    """A ring on the hook the woman courted does not want, and its peg known."""
    return _spare_ring(bb) and _home(bb) is not None


def hang_back_parts() -> dict:
    """A ring on the hook that the next woman does not want (``_spare_ring``: as soon as her
    colour is known, not only once she is approved and the hook is needed) goes back on the peg it
    was taken from (the pick in reverse, from a pick pose), so that a later woman who wants it can
    still have it and it is not carried meanwhile: a ring that slides off onto the floor, or is
    dropped there, is lost to the hook. After every try has failed, it stays on the hook until the
    hook is needed, and is then freed on the floor instead (``drop_ring_job``)."""
    def peg(bb):
        home = _home(bb)
        return None if home is None else home[1]

    def goal(bb, services):
        home = _home(bb)
        if home is None or services is None:
            return None
        return goals.ring_candidates(home[1], services, bb.get(keys.POSE), approach=home[2])

    def give_up(bb, robot, t, reason):
        bb.set(keys.RING_HOME, None)  # the hook is freed on the floor instead
        log(bb, robot, f"could not hang the {t} ring back ({reason}): putting it down", level=logging.WARNING)

    home_keys = (keys.RING_HOME, keys.RING)
    seq = py_trees.composites.Sequence("Hang it back", memory=True, children=[
        approach("Go to its peg", goal, mode="fine", extra_keys=home_keys),
        HangRing("Hang the ring on its peg", peg, extra_keys=home_keys),
        RingHungBack.create("Ring hung back")])
    return dict(child=seq, target=lambda bb: bb.get(keys.RING), give_up=give_up, writes=(keys.RING_HOME,))


def wrong_ring_no_home(bb) -> bool:
    """A wrong ring on the hook (``_wrong_ring``) whose peg is unknown, or that would not hang back."""
    return _wrong_ring(bb) and _home(bb) is None


def drop_ring_parts() -> dict:
    """Drop the wrong ring on the floor, so the hook is free for her ring."""
    seq = py_trees.composites.Sequence("Free the hook", memory=True, children=[DropRing("Drop the ring"),
                                                                              HookFree.create("Hook free")])
    return dict(child=seq, target=lambda bb: bb.get(keys.RING), writes=REJECT_WRITES,
                give_up=lambda bb, robot, t, reason: reject(bb, robot, bb.get(keys.WOMAN),
                                                            f"could not free the hook of the {t} ring ({reason})"))


# ------------------------------------------------------------------ the jobs' steps with ports


def remember_toss(bb, robot):
    """Where the toss goes (her well) and the coins on the floor before it."""
    well = her_well(bb)
    if well is None:
        return False
    bb.set(keys.TOSS, (robot.now(), favourite(bb), (float(well.position[0]), float(well.position[1])),
                       frozenset(o.id for o in bb.get(keys.COINS))))
    return True


def coin_done(bb, robot):
    """The toss judged: a coin beside the well is a miss (toss again), else the coin is in."""
    c = favourite(bb)
    bb.set(keys.TOSSED, list(bb.get(keys.TOSSED)) + [c])
    strays = coins_beside_the_well(bb)
    if strays:  # the coin bounced out: the toss is to be done again (while coins are left)
        x, y = strays[0].position[0], strays[0].position[1]
        log(bb, robot, f"a coin lies beside the {c} well at ({x:.2f}, {y:.2f}): toss again", level=logging.WARNING)
        recovery.record(bb, robot.now(), "re_toss", f"a coin seen on the floor {_dist_to_toss(bb, strays[0]):.2f} m "
                                                    f"from the {c} well's centre after the toss")
        bb.set(keys.TOSS, None)
        return
    bb.set(keys.COIN, c)
    bb.set(keys.COINED, list(bb.get(keys.COINED)) + [c])
    log(bb, robot, f"coin tossed into the {c} well")


def ring_done(bb, robot):
    """Her ring on the hook: the place it hung is remembered, and not picked from again."""
    bb.set(keys.RING, favourite(bb))
    r = her_ring(bb)
    if r is not None:  # that ring has left the wall: not to be picked there again (unless hung back)
        bb.set(keys.DROPPED, list(bb.get(keys.DROPPED)) + [(r.position[0], r.position[1])])
        bb.set(keys.RING_HOME, (favourite(bb), tuple(float(v) for v in r.position),
                                None if r.approach is None else tuple(float(v) for v in r.approach)))


def ring_hung_back(bb, robot):
    """The ring back on its peg: the hook free, the peg a place to pick from again. FAILURE where
    nothing is known of where the ring on the hook hung (its job's guard keeps that from coming)."""
    home = _home(bb)
    if home is None:
        return False
    colour, (x, y, _), _ = home
    bb.set(keys.RING, None)
    bb.set(keys.RING_HOME, None)
    bb.set(keys.DROPPED, [d for d in bb.get(keys.DROPPED) if math.hypot(d[0] - x, d[1] - y) > 0.05])
    recovery.record(bb, robot.now(), "rehang", f"the {colour} ring back on its peg at ({x:.2f}, {y:.2f}) "
                                               f"for a later woman, not dropped on the floor")
    log(bb, robot, f"hung the {colour} ring back at ({x:.2f}, {y:.2f})")


def hook_free(bb, robot):
    """The ring put down under the tine: the hook free, that place not picked from."""
    bb.set(keys.RING, None)
    pose = bb.get(keys.POSE)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    drops = list(bb.get(keys.DROPPED))
    reach = TIP_REACH + robot.arm.limits()["arm_extend"][1]  # DropRing puts it down at full extension
    drops.append((pose[0] + reach * s, pose[1] - reach * c))  # it lies under the tine, right of the base
    bb.set(keys.DROPPED, drops)



_HER_WELL = (keys.ATTEMPTS, keys.CYLINDERS, keys.FAVOURITE, keys.WOMAN, keys.POSE)
RememberTheToss = story_action("RememberTheToss", remember_toss, "where the toss goes (her well) and the coins on the floor before it",
                               reads=(*_HER_WELL, keys.COINS), writes=(keys.TOSS,))
CoinDone = story_action("CoinDone", coin_done, "the toss judged: a coin seen beside the well is a miss (toss again), else the coin is in",
                        reads=(keys.FAVOURITE, keys.WOMAN, keys.COINS), writes=(keys.TOSSED, keys.TOSS, keys.COIN, keys.COINED))
RingDone = story_action("RingDone", ring_done, "her ring on the hook; where it hung remembered, not to be picked there again",
                        reads=(keys.ATTEMPTS, keys.RINGS, keys.FAVOURITE, keys.WOMAN, keys.POSE),
                        writes=(keys.RING, keys.DROPPED, keys.RING_HOME))
RingHungBack = story_action("RingHungBack", ring_hung_back, "the ring back on its peg: the hook free, the peg a place to pick from again",
                            reads=(), writes=(keys.RING, keys.RING_HOME, keys.DROPPED))
HookFree = story_action("HookFree", hook_free, "the ring put down under the tine: the hook free, that place not picked from",
                        reads=(keys.POSE,), writes=(keys.RING, keys.DROPPED))
#: the arm's steps as node types (``story.nodes`` registers them)
STEPS = (RememberTheToss, CoinDone, RingDone, RingHungBack, HookFree)
