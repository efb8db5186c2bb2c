"""Active perception in the story: a sighting not yet confirmed, or a face not yet named, is
looked at from the front, still, so that it is confirmed (or rejected) instead of missed; a target
set aside after failures is looked at again, so that fresh detections re-estimate it.
"""

from __future__ import annotations

import logging

import math

import py_trees

from behaviours import keys, recovery
from behaviours.motion import approach, look
from behaviours.nodes import is_aside, log, update_entry
from story.library import story_action
from story import goals


LOOK_JOB = "Look closer"


def doubtful_faces(faces) -> list:
    """Confirmed faces whose name another confirmed face carries with more votes: each person has
    one face, so one of them is misnamed (seen obliquely, or far); the weaker ones."""
    out = []
    for f in faces:
        name = getattr(f, "identity", None)
        if name in (None, "unknown"):
            continue
        mine = (getattr(f, "identity_votes", None) or {}).get(name, 0.0)
        if any(o is not f and getattr(o, "identity", None) == name
               and ((getattr(o, "identity_votes", None) or {}).get(name, 0.0), -o.id) > (mine, -f.id) for o in faces):
            out.append(f)
    return out


def open_sightings(bb):
    """Objects worth a closer look, once each: tracks seen but not confirmed, confirmed faces
    whose identity is not known (seen only obliquely or far: a frontal look names them), and the
    weaker of two faces with one name (``doubtful_faces``: a misnamed face hid Gargamel once)."""
    checked = bb.get(keys.CHECKED)
    faces = list(bb.get(keys.FACES))
    unnamed = [f for f in faces if getattr(f, "identity", None) in (None, "unknown")]
    return [t for t in list(bb.get(keys.SIGHTINGS)) + unnamed + doubtful_faces(faces) if t.id not in checked]


def _next_sighting(bb):
    """The sighting to look at next: the nearest one not set aside, else the nearest one."""
    pose = bb.get(keys.POSE)
    opens = open_sightings(bb)
    if not opens or pose is None:
        return None
    return min(opens, key=lambda o: (is_aside(bb, LOOK_JOB, o.id),
                                     math.hypot(o.position[0] - pose[0], o.position[1] - pose[1])))


def _sighting(bb, track_id):
    return next((o for o in open_sightings(bb) if o.id == track_id), None)


def any_open_sighting(bb) -> bool:
    """Something seen but not confirmed (or a face not named, or misnamed): worth a closer look."""
    return bool(open_sightings(bb))


def look_closer_parts() -> dict:
    """An object seen once or twice but not confirmed: go and look at it from the front, still,
    so that it is confirmed (or rejected) instead of missed. One that cannot be looked at is set
    aside, and looked at again when something new is known."""
    def goal(bb, services):
        t = bb.get(keys.LOOK_TARGET)
        return None if t is None else goals.view_candidates(t, services, bb.get(keys.POSE))

    def heading(bb):
        t, pose = bb.get(keys.LOOK_TARGET), bb.get(keys.POSE)
        return (math.atan2(t.position[1] - pose[1], t.position[0] - pose[0]),) if t is not None else ()

    def give_up(bb, robot, target, reason):
        bb.set(keys.CHECKED, set(bb.get(keys.CHECKED)) | {target})
        log(bb, robot, f"sighting {target} not looked at: {reason}", level=logging.WARNING)

    def target(bb):
        t = _next_sighting(bb)
        return None if t is None else t.id

    seq = py_trees.composites.Sequence("Closer look", memory=True, children=[
        NearestSighting.create("Nearest sighting"),
        approach("Go in front of it", goal, extra_keys=(keys.LOOK_TARGET,)),
        look("Look at it", heading, dwell=2.0, extra_keys=(keys.LOOK_TARGET,)),
        Looked.create("Looked"),
    ])
    return dict(child=seq, target=target, give_up=give_up, writes=(keys.CHECKED,), limit=1,
                subject=lambda bb: _sighting(bb, target(bb)))


def relook_candidates(bb) -> list:
    """The attempt records of targets set aside that were not looked at again in this round."""
    out = []
    for k, e in bb.get(keys.ATTEMPTS).items():
        if e["aside"] and e.get("where") is not None and e.get("relooked", -1) < e["rounds"]:
            out.append(k)
    return out


def any_relook(bb) -> bool:
    return bool(relook_candidates(bb))


def look_again_subtree(name: str = "Look again") -> py_trees.behaviour.Behaviour:
    """A target set aside (its approach, pick or toss failed): go and look at it again from the
    front, so that fresh detections re-estimate it; once per round. New detections of it then
    bring it back (``Attempts``)."""
    def where(bb):
        e = bb.get(keys.ATTEMPTS).get(bb.get(keys.RELOOK_TARGET))
        return None if e is None else _Seen(tuple(e["where"][0]), e["where"][1])

    def goal(bb, services):
        obj = where(bb)
        return None if obj is None else goals.view_candidates(obj, services, bb.get(keys.POSE))

    def heading(bb):
        obj, pose = where(bb), bb.get(keys.POSE)
        return () if obj is None else (math.atan2(obj.position[1] - pose[1], obj.position[0] - pose[0]),)

    return py_trees.composites.Sequence(name, memory=True, children=[
        ASetAsideTarget.create("A set-aside target"),
        py_trees.decorators.FailureIsSuccess(name="Best effort", child=py_trees.composites.Sequence(
            "Go and look", memory=True, children=[
                approach("Go in front of it", goal, extra_keys=(keys.RELOOK_TARGET, keys.ATTEMPTS)),
                look("Look at it again", heading, dwell=2.0, extra_keys=(keys.RELOOK_TARGET, keys.ATTEMPTS))])),
    ])


def nearest_sighting(bb, robot):
    """The sighting to look at next (``_next_sighting``); FAILURE when there is none."""
    t = _next_sighting(bb)
    if t is None:
        return False
    bb.set(keys.LOOK_TARGET, t)
    return True


def looked(bb, robot):
    """The sighting looked at: checked, not to be looked at again."""
    t = bb.get(keys.LOOK_TARGET)
    if t is not None:
        bb.set(keys.CHECKED, set(bb.get(keys.CHECKED)) | {t.id})
        bb.set(keys.LOOK_TARGET, None)


def a_set_aside_target(bb, robot):
    """The nearest set-aside target not looked at again in this round (recorded: ``re_look``)."""
    ks = relook_candidates(bb)
    if not ks:
        return False
    pose = bb.get(keys.POSE)
    entries = bb.get(keys.ATTEMPTS)
    k = min(ks, key=lambda k: math.hypot(entries[k]["where"][0][0] - pose[0], entries[k]["where"][0][1] - pose[1]))
    bb.set(keys.RELOOK_TARGET, k)
    update_entry(bb, k, relooked=entries[k]["rounds"])
    recovery.record(bb, robot.now(), "re_look", f"{k.replace('|', ' for ')}: set aside, looking at it again")
    return True


NearestSighting = story_action("NearestSighting", nearest_sighting, "the open sighting to look at next, the nearest "
                               "not set aside; FAILURE when there is none",
                               reads=(keys.POSE, keys.CHECKED, keys.FACES, keys.SIGHTINGS, keys.ATTEMPTS),
                               writes=(keys.LOOK_TARGET,))
Looked = story_action("Looked", looked, "the sighting looked at is checked", reads=(),
                      writes=(keys.CHECKED, keys.LOOK_TARGET))
ASetAsideTarget = story_action("ASetAsideTarget", a_set_aside_target, "the nearest set-aside target not looked at "
                               "again in this round; FAILURE when there is none",
                               reads=(keys.POSE,), writes=(keys.RELOOK_TARGET, keys.ATTEMPTS))
#: the looks' steps as node types (``story.nodes`` registers them)
STEPS = (NearestSighting, Looked, ASetAsideTarget)


class _Seen:
    """Where a set-aside target was (a stand-in with the fields the goal functions read)."""

    def __init__(self, position, approach):
        self.position, self.approach = position, approach
