"""What the robot believes, as the story's jobs ask it: who is who, which objects are known, the
woman courted and her colour, the ring and well to go to."""

from __future__ import annotations

import math
from typing import Callable

from behaviours import keys
from behaviours.nodes import ATTEMPTS

PICK_JOB = "Pick the ring"
COIN_JOB = "Toss the coin"


def face_of(bb, name: str):
    """The confirmed face of ``name``; where two tracks claim the same person (a gallery person
    hangs once; the other is a misidentified picture), the one with the most votes for them."""
    faces = [f for f in bb.get(keys.FACES) if getattr(f, "identity", None) == name]
    if len(faces) <= 1:
        return faces[0] if faces else None
    return max(faces, key=lambda f: ((getattr(f, "identity_votes", None) or {}).get(name, 0.0), getattr(f, "count", 0)))


def gargamel(bb) -> str:
    """Gargamel's name: the gallery entry whose role is gargamel (``keys.GARGAMEL``)."""
    return bb.get(keys.GARGAMEL) or "gargamel"


def subject_face(name_fn: Callable):
    return lambda bb: face_of(bb, name_fn(bb))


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


def least_tried(bb, job_key: str, objs, pose):
    """The object to try for a job's target: of those tried in fewest whole rounds (``Attempts``
    counts failures per object), the nearest. Two rings of her colour: after a round of failures
    at one (a false ring, one that cannot be reached), the other is tried."""
    if not objs:
        return None
    e = bb.get(keys.ATTEMPTS).get(job_key) or {}
    fails = e.get("by_subject", {})
    return min(objs, key=lambda o: (fails.get(str(getattr(o, "id", None)), 0) // ATTEMPTS,
                                    math.hypot(o.position[0] - pose[0], o.position[1] - pose[1])))


def woman(bb):
    return bb.get(keys.WOMAN)


def favourite(bb):
    return bb.get(keys.FAVOURITE).get(bb.get(keys.WOMAN))


def her_well(bb):
    return least_tried(bb, f"{COIN_JOB}|{favourite(bb)}", objects_of(bb, keys.CYLINDERS, favourite(bb)), bb.get(keys.POSE))


def her_ring(bb):
    return least_tried(bb, f"{PICK_JOB}|{favourite(bb)}", objects_of(bb, keys.RINGS, favourite(bb)), bb.get(keys.POSE))


def has_coin(bb, colour) -> bool:
    """A coin is known to lie in the well of ``colour``: any toss judged in, not only the last
    one (a woman refused after her toss; a later woman who wants the same colour needs no coin)."""
    return colour is not None and (bb.get(keys.COIN) == colour or colour in bb.get(keys.COINED))


def ring_known(bb, colour) -> bool:
    """A ring of ``colour`` is on a wall, seen, or already on the hook."""
    return colour is not None and (bool(objects_of(bb, keys.RINGS, colour)) or bb.get(keys.RING) == colour)


def well_known(bb, colour) -> bool:
    """A well of ``colour`` is seen, or holds a coin already."""
    return colour is not None and (bool(objects_of(bb, keys.CYLINDERS, colour)) or has_coin(bb, colour))


def courtable(bb, colour) -> bool:
    """Her ring and her well are both known: the story can be carried to its end for her."""
    return ring_known(bb, colour) and well_known(bb, colour)
