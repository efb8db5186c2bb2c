"""The story (Gargamel's matchmaker) as guarded jobs for the priority selector.

Each job is ``Sequence[guard, action]``: the guard (a condition on the blackboard) says whether
the job is what the story needs now; the action approaches, talks, uses the arm. Jobs are tried in
priority order every tick (later story stages first), so the robot always does the most advanced
step it can, and falls back to exploring when what it needs is still unknown. A job that keeps
failing for the same target gives that target up after a few attempts, so nothing loops forever.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import py_trees

from behaviours import keys
from behaviours.arm import DropRing, PickRing, StowArm, TossCoin
from behaviours.greet import Ask, Show
from behaviours.language import parse_colour, parse_hair_colour, parse_hair_length, parse_yes_no
from behaviours.motion import Approach, Look

Access = py_trees.common.Access
Status = py_trees.common.Status

WELL_STANDOFF = 0.36  # m from a well's centre to the base centre for the coin toss (right side to it)
ATTEMPTS = 3  # failures of one job for one target before giving that target up
STORY_KEYS = (keys.POSE, keys.FACES, keys.RINGS, keys.CYLINDERS, keys.EXPLORED, keys.PREFS, keys.WOMAN,
              keys.REJECTED, keys.FAVOURITE, keys.APPROVED, keys.COIN, keys.RING, keys.ANSWER, keys.OUTCOME,
              keys.EVENTS, keys.LOCALIZED, keys.SIGHTINGS, keys.CHECKED, keys.LOOK_TARGET, keys.DROPPED, keys.RETRY)


# ------------------------------------------------------------------ what the robot knows


def face_of(bb, name: str):
    for f in bb.get(keys.FACES):
        if getattr(f, "identity", None) == name:
            return f
    return None


def objects_of(bb, key: str, colour: str) -> list:
    objs = [o for o in bb.get(key) if getattr(o, "colour", None) == colour]
    if key == keys.RINGS:  # not the rings the robot put down itself
        drops = bb.get(keys.DROPPED)
        objs = [o for o in objs if all(math.hypot(o.position[0] - x, o.position[1] - y) > 0.5 for x, y in drops)]
    return objs


def nearest(objs, pose):
    if not objs:
        return None
    return min(objs, key=lambda o: math.hypot(o.position[0] - pose[0], o.position[1] - pose[1]))


def log(bb, robot, text: str) -> None:
    bb.get(keys.EVENTS).append((robot.now(), text))


class Guard(py_trees.behaviour.Behaviour):
    """SUCCESS when ``predicate(bb)`` holds, else FAILURE (a condition node)."""

    def __init__(self, name: str, predicate: Callable):
        super().__init__(name)
        self.predicate = predicate
        self.bb = self.attach_blackboard_client(name=name)
        for k in STORY_KEYS:
            self.bb.register_key(key=k, access=Access.READ)

    def update(self) -> Status:
        return Status.SUCCESS if self.predicate(self.bb) else Status.FAILURE


class Decide(py_trees.behaviour.Behaviour):
    """Apply ``action(bb, robot)`` to the story state; SUCCESS (or FAILURE if it returns False)."""

    def __init__(self, name: str, action: Callable):
        super().__init__(name)
        self.action = action
        self.bb = self.attach_blackboard_client(name=name)
        for k in STORY_KEYS:
            self.bb.register_key(key=k, access=Access.WRITE)
        self.robot = None

    def setup(self, **kwargs) -> None:
        self.robot = kwargs["robot"]

    def update(self) -> Status:
        return Status.FAILURE if self.action(self.bb, self.robot) is False else Status.SUCCESS


class Attempts(py_trees.decorators.Decorator):
    """Counts the child's failures per target (``target(bb)``); after ``limit`` failures calls
    ``give_up(bb, robot, target, reason)`` (which changes the story so the job's guard no longer
    holds). The child's FAILURE passes through."""

    def __init__(self, name: str, child, target: Callable, give_up: Callable, limit: int = ATTEMPTS):
        super().__init__(name=name, child=child)
        self.target, self.give_up, self.limit = target, give_up, limit
        self.bb = self.attach_blackboard_client(name=name)
        for k in STORY_KEYS:
            self.bb.register_key(key=k, access=Access.WRITE)
        self.counts: dict = {}
        self.robot = None

    def setup(self, **kwargs) -> None:
        self.robot = kwargs["robot"]

    def update(self) -> Status:
        status = self.decorated.status
        if status == Status.FAILURE:
            self.bb.set(keys.RETRY, self.robot.now())
            t = self.target(self.bb)
            self.counts[t] = self.counts.get(t, 0) + 1
            reason = self._reason(self.decorated)
            log(self.bb, self.robot, f"{self.decorated.name} failed for {t}: {reason}")
            if self.counts[t] >= self.limit:
                self.give_up(self.bb, self.robot, t, reason)
        return status

    @staticmethod
    def _reason(node) -> str:
        for n in node.iterate():
            if n.status == Status.FAILURE and n.feedback_message and not n.children:
                return n.feedback_message
        return node.feedback_message or "failed"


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
    def goal(bb, services=None):
        f = face_of(bb, name_fn(bb))
        return tuple(f.approach) if f is not None and f.approach is not None else None
    return goal


def well_goal(bb, services):
    """Pose beside the well of her favourite colour: base centre WELL_STANDOFF from the well's
    centre, right side toward it, on the free side nearest the robot."""
    colour = _fav(bb)
    well = nearest(objects_of(bb, keys.CYLINDERS, colour), bb.get(keys.POSE))
    if well is None:
        return None
    pose = bb.get(keys.POSE)
    wx, wy = well.position[0], well.position[1]
    base = math.atan2(pose[1] - wy, pose[0] - wx)
    best = None
    for k in range(16):  # from the robot's side around the well
        a = base + (k + 1) // 2 * (1 if k % 2 else -1) * math.pi / 8
        x, y = wx + WELL_STANDOFF * math.cos(a), wy + WELL_STANDOFF * math.sin(a)
        if services.clearance(x, y) >= 0.18 + 0.03 and _clear_of_well(services, x, y, wx, wy):
            best = (x, y, math.remainder(a + math.pi + math.pi / 2, 2 * math.pi))  # right side to the well
            break
    return best


def _clear_of_well(services, x, y, wx, wy) -> bool:
    # the well itself is in the costmap; the base clears the static walls by the costmap distance
    return services.static_distance()[services.grid.world_to_cell(x, y)] >= 0.18 + 0.05


def ring_goal(bb, services=None):
    ring = nearest(objects_of(bb, keys.RINGS, _fav(bb)), bb.get(keys.POSE))
    return tuple(ring.approach) if ring is not None and ring.approach is not None else None


def _woman(bb):
    return bb.get(keys.WOMAN)


def _fav(bb):
    return bb.get(keys.FAVOURITE).get(bb.get(keys.WOMAN))


# ------------------------------------------------------------------ the jobs


def ask_gargamel_job() -> py_trees.behaviour.Behaviour:
    def known(bb):
        prefs = bb.get(keys.PREFS)
        return (prefs is None or None in prefs) and face_of(bb, "gargamel") is not None

    def got_length(bb, value, text):
        bb.set(keys.PREFS, (value, None))

    def got_colour(bb, value, text):
        bb.set(keys.PREFS, (bb.get(keys.PREFS)[0], value))

    approach = Approach("Go to Gargamel", face_goal(lambda bb: "gargamel"), extra_keys=(keys.FACES,))
    ask_len = Ask("Ask hair length", "Hello Gargamel! I am your matchmaker. Do you like women with long or short hair?",
                  parse_hair_length, got_length, write_keys=(keys.PREFS,))
    ask_col = Ask("Ask hair colour", "And do you like dark or bright hair?", parse_hair_colour, got_colour,
                  write_keys=(keys.PREFS,))

    def give_up(bb, robot, target, reason):
        fail(bb, robot, f"could not learn what gargamel likes ({reason})")

    action = Attempts("Talk to Gargamel", py_trees.composites.Sequence("Gargamel", memory=True,
                                                                         children=[approach, ask_len, ask_col]),
                      target=lambda bb: "gargamel", give_up=give_up)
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
        Approach("Go to her", face_goal(_woman), extra_keys=(keys.FACES, keys.WOMAN)),
        Ask("Ask her colour", lambda bb: f"Hello {bb.get(keys.WOMAN)}! What is your favourite colour?", parse_colour,
            got, write_keys=(keys.FAVOURITE,), extra_keys=(keys.WOMAN,)),
    ])
    action = Attempts("Ask her favourite colour", seq, target=_woman,
                      give_up=lambda bb, robot, t, reason: reject(bb, robot, t, f"could not ask her ({reason})"))
    return py_trees.composites.Sequence("Learn her colour", memory=False, children=[Guard("Chosen, colour unknown?", ready), action])


def infeasible_job() -> py_trees.behaviour.Behaviour:
    """Once the arena is explored, a woman whose colour has no ring or no well cannot be courted."""
    def stuck(bb):
        w, c = bb.get(keys.WOMAN), _fav(bb)
        if w is None or c is None or not bb.get(keys.EXPLORED):
            return False
        return (not objects_of(bb, keys.RINGS, c) and bb.get(keys.RING) != c) or \
               (not objects_of(bb, keys.CYLINDERS, c) and bb.get(keys.COIN) != c)

    def act(bb, robot):
        c = _fav(bb)
        what = "ring" if not objects_of(bb, keys.RINGS, c) and bb.get(keys.RING) != c else "well"
        reject(bb, robot, bb.get(keys.WOMAN), f"no {what} of colour {c} in the arena")
    return py_trees.composites.Sequence("Cannot court her", memory=False,
                                        children=[Guard("Explored, her ring or well missing?", stuck), Decide("Next candidate", act)])


def approval_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        return (w is not None and _fav(bb) is not None and bb.get(keys.APPROVED) != w
                and face_of(bb, "gargamel") is not None)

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
        Approach("Back to Gargamel", face_goal(lambda bb: "gargamel"), extra_keys=(keys.FACES,)),
        Show("Show her picture", picture, extra_keys=(keys.FACES, keys.WOMAN)),
        Ask("Ask approval", lambda bb: f"This is {bb.get(keys.WOMAN)}. Do you like her?", parse_yes_no, got,
            write_keys=(keys.APPROVED, keys.REJECTED, keys.WOMAN), extra_keys=(keys.WOMAN,)),
    ])
    action = Attempts("Gargamel's approval", seq, target=_woman,
                      give_up=lambda bb, robot, t, reason: reject(bb, robot, t, f"no approval ({reason})"))
    return py_trees.composites.Sequence("Gargamel approves?", memory=False, children=[Guard("Her colour known, not approved?", ready), action])


def coin_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        c = _fav(bb)
        # the hook must be free (the coin leaves where a held ring hangs); a ring of her colour on
        # the hook means her well has a coin already (the ring is picked only after the coin)
        return (w is not None and bb.get(keys.APPROVED) == w and c is not None and bb.get(keys.COIN) != c
                and bb.get(keys.RING) is None and bool(objects_of(bb, keys.CYLINDERS, c)))

    def well_centre(bb):
        well = nearest(objects_of(bb, keys.CYLINDERS, _fav(bb)), bb.get(keys.POSE))
        return None if well is None else (well.position[0], well.position[1])

    def done(bb, robot):
        bb.set(keys.COIN, _fav(bb))
        log(bb, robot, f"coin tossed into the {_fav(bb)} well")

    seq = py_trees.composites.Sequence("Wishing well", memory=True, children=[
        StowArm("Stow"),
        Approach("Go to the well", well_goal, mode="fine", extra_keys=(keys.CYLINDERS, keys.WOMAN, keys.FAVOURITE)),
        TossCoin("Toss a coin", well_centre, extra_keys=(keys.CYLINDERS, keys.WOMAN, keys.FAVOURITE)),
        Decide("Coin done", done),
    ])
    action = Attempts("Toss the coin", seq, target=_fav,
                      give_up=lambda bb, robot, t, reason: fail(bb, robot, f"could not toss a coin into the {t} well ({reason})"))
    return py_trees.composites.Sequence("Toss a coin", memory=False, children=[Guard("Approved, coin not tossed?", ready), action])


def ring_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        c = _fav(bb)
        return (w is not None and bb.get(keys.APPROVED) == w and c is not None and bb.get(keys.COIN) == c
                and bb.get(keys.RING) != c and bool(objects_of(bb, keys.RINGS, c)))

    def ring_centre(bb):
        r = nearest(objects_of(bb, keys.RINGS, _fav(bb)), bb.get(keys.POSE))
        return None if r is None else tuple(r.position)

    def done(bb, robot):
        bb.set(keys.RING, _fav(bb))
        r = nearest(objects_of(bb, keys.RINGS, _fav(bb)), bb.get(keys.POSE))
        if r is not None:  # that ring has left the wall: never to be picked there again
            bb.set(keys.DROPPED, list(bb.get(keys.DROPPED)) + [(r.position[0], r.position[1])])

    def view_goal(bb, services):
        r = nearest(objects_of(bb, keys.RINGS, _fav(bb)), bb.get(keys.POSE))
        return None if r is None or r.approach is None else view_pose(r, services, distances=RING_VIEW_DISTANCES)

    def toward(bb):
        r, pose = nearest(objects_of(bb, keys.RINGS, _fav(bb)), bb.get(keys.POSE)), bb.get(keys.POSE)
        return () if r is None else (math.atan2(r.position[1] - pose[1], r.position[0] - pose[0]),)

    ring_keys = (keys.RINGS, keys.WOMAN, keys.FAVOURITE, keys.DROPPED)
    # the hole is 11 cm across: the pick needs the ring's centre to about 2 cm, so the robot first
    # looks at it from close in front, still, and the close, frontal detections (weighted by
    # quality) refine the estimate the pick pose comes from
    close_look = py_trees.decorators.FailureIsSuccess(name="Close look (best effort)", child=py_trees.composites.Sequence(
        "Close look", memory=True, children=[
            Approach("Go before the ring", view_goal, extra_keys=ring_keys),
            Look("Look at the ring", toward, dwell=RING_LOOK_DWELL, extra_keys=ring_keys)]))
    seq = py_trees.composites.Sequence("Ring", memory=True, children=[
        StowArm("Stow"),
        close_look,
        Approach("Go to the ring", ring_goal, mode="fine", extra_keys=(keys.RINGS, keys.WOMAN, keys.FAVOURITE, keys.DROPPED)),
        PickRing("Pick the ring", ring_centre, extra_keys=(keys.RINGS, keys.WOMAN, keys.FAVOURITE, keys.DROPPED)),
        Decide("Ring done", done),
    ])
    action = Attempts("Pick the ring", seq, target=_fav,
                      give_up=lambda bb, robot, t, reason: fail(bb, robot, f"could not pick the {t} ring ({reason})"))
    return py_trees.composites.Sequence("Get the ring", memory=False, children=[Guard("Coin in, ring not held?", ready), action])


def propose_job() -> py_trees.behaviour.Behaviour:
    def ready(bb):
        w = bb.get(keys.WOMAN)
        c = _fav(bb)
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
        Approach("Go to her with the ring", face_goal(_woman), extra_keys=(keys.FACES, keys.WOMAN)),
        Ask("Propose", "Will you marry Gargamel?", parse_yes_no, got,
            write_keys=(keys.ANSWER, keys.OUTCOME, keys.REJECTED, keys.WOMAN, keys.APPROVED)),
    ])
    action = Attempts("Propose", seq, target=_woman,
                      give_up=lambda bb, robot, t, reason: reject(bb, robot, t, f"could not propose ({reason})"))
    return py_trees.composites.Sequence("Propose", memory=False, children=[Guard("Ring in hand?", ready), action])


def give_up_reason(bb, robot) -> str:
    """Why the story cannot go on once everything is explored."""
    if face_of(bb, "gargamel") is None:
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
    if reasons:
        return "no willing woman"
    return "no matching woman found"


# ------------------------------------------------------------------ active perception

VIEW_DISTANCES = (1.0, 0.8, 1.3)  # m in front of a sighting to look at it from
RING_VIEW_DISTANCES = (0.7, 0.85, 1.0)  # m: the close look at a ring before picking it
RING_LOOK_DWELL = 2.0  # s still there: 10 frames at the camera's 5 Hz


def _open_sightings(bb):
    """Objects worth a closer look, once each: tracks seen but not confirmed, and confirmed faces
    whose identity is not known (seen only obliquely or far: a frontal look names them)."""
    checked = bb.get(keys.CHECKED)
    unnamed = [f for f in bb.get(keys.FACES) if getattr(f, "identity", None) in (None, "unknown")]
    return [t for t in list(bb.get(keys.SIGHTINGS)) + unnamed if t.id not in checked and t.approach is not None]


def view_pose(obj, services, pose=None, distances=None):
    """A pose in front of a sighting, facing it: along the direction from the object to its
    approach pose (the object's free side), at the first of ``distances`` (VIEW_DISTANCES)
    with clearance."""
    ox, oy = obj.position[0], obj.position[1]
    ax, ay = obj.approach[0], obj.approach[1]
    n = math.hypot(ax - ox, ay - oy)
    if n < 1e-6:
        return None
    nx, ny = (ax - ox) / n, (ay - oy) / n
    for d in distances or VIEW_DISTANCES:
        x, y = ox + nx * d, oy + ny * d
        if services.clearance(x, y) >= 0.18 + 0.08:
            return (x, y, math.atan2(oy - y, ox - x))
    return None


def look_closer_job() -> py_trees.behaviour.Behaviour:
    """An object seen once or twice but not confirmed: go and look at it from the front, still,
    so that it is confirmed (or rejected) instead of missed."""
    def pick(bb, robot):
        pose = bb.get(keys.POSE)
        t = nearest(_open_sightings(bb), pose)
        if t is None:
            return False
        bb.set(keys.LOOK_TARGET, t)
        return True

    def goal(bb, services):
        t = bb.get(keys.LOOK_TARGET)
        return None if t is None else view_pose(t, services)

    def heading(bb):
        t, pose = bb.get(keys.LOOK_TARGET), bb.get(keys.POSE)
        return (math.atan2(t.position[1] - pose[1], t.position[0] - pose[0]),) if t is not None else ()

    def done(bb, robot):
        t = bb.get(keys.LOOK_TARGET)
        if t is not None:
            bb.get(keys.CHECKED).add(t.id)
            bb.set(keys.LOOK_TARGET, None)

    def give_up(bb, robot, target, reason):
        done(bb, robot)

    seq = py_trees.composites.Sequence("Closer look", memory=True, children=[
        Decide("Nearest sighting", pick),
        Approach("Go in front of it", goal, extra_keys=(keys.LOOK_TARGET,)),
        Look("Look at it", heading, dwell=2.0, extra_keys=(keys.LOOK_TARGET,)),
        Decide("Looked", done),
    ])
    action = Attempts("Look closer", seq, target=lambda bb: getattr(bb.get(keys.LOOK_TARGET), "id", None),
                      give_up=give_up, limit=1)
    return py_trees.composites.Sequence("Check a sighting", memory=False,
                                        children=[Guard("Unconfirmed sighting?", lambda bb: bool(_open_sightings(bb))), action])


def drop_ring_job() -> py_trees.behaviour.Behaviour:
    """A ring on the hook that the woman now courted does not want (the last one refused): drop
    it, so the hook is free for her ring."""
    def ready(bb):
        ring, w, c = bb.get(keys.RING), bb.get(keys.WOMAN), _fav(bb)
        # only once she can be courted to the end: approved, her well and her ring both known (the
        # coin needs a free hook). Dropped any earlier and she may turn out infeasible while a later
        # woman wants the very ring now on the floor, where the hook cannot take it again
        return (ring is not None and w is not None and c is not None and ring != c and bb.get(keys.APPROVED) == w
                and (bb.get(keys.COIN) == c or bool(objects_of(bb, keys.CYLINDERS, c)))
                and bool(objects_of(bb, keys.RINGS, c)))

    def done(bb, robot):
        bb.set(keys.RING, None)
        pose = bb.get(keys.POSE)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        drops = list(bb.get(keys.DROPPED))
        drops.append((pose[0] + 0.39 * s, pose[1] - 0.39 * c))  # it lies under the tine, right of the base
        bb.set(keys.DROPPED, drops)

    seq = py_trees.composites.Sequence("Free the hook", memory=True, children=[DropRing("Drop the ring"),
                                                                              Decide("Hook free", done)])
    action = Attempts("Drop the ring", seq, target=lambda bb: bb.get(keys.RING),
                      give_up=lambda bb, robot, t, reason: fail(bb, robot, f"could not drop the {t} ring ({reason})"))
    return py_trees.composites.Sequence("Drop the old ring", memory=False, children=[Guard("Wrong ring on the hook?", ready), action])
