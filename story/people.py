"""The story (Gargamel's matchmaker) as guarded jobs for the priority selector: the people's part
(what Gargamel likes, whom to court, her colour, his approval, the proposal) and how the story
ends. The arm's jobs are in ``story.arm``, the looks in ``story.looks``.

Each job is ``Sequence[guard, action]``: the guard (a condition on the blackboard) says whether
the job is what the story needs now; the action approaches, talks, uses the arm. Jobs are tried in
priority order every tick (later story stages first), so the robot always does the most advanced
step it can, and falls back to exploring when what it needs is still unknown.

No single failed step ends a target: every action is wrapped in ``behaviours.nodes.Attempts``
(spaced retries, set aside, taken up again, given up with what was tried); every conversation in
a ``behaviours.converse.Converse`` (silence: the robot moves to where the person hears it, then
asks again). When no woman can be courted, the reason names each woman's case
(``give_up_reason``, ``budget_reason``). What the jobs ask of
the robot's beliefs is in ``story.beliefs``; goal geometry in ``story.goals``.
"""

from __future__ import annotations

import logging

import math
from typing import Callable

import numpy as np
import py_trees

from behaviours import keys, recovery
from behaviours.converse import Converse, Place
from behaviours.nodes import log
from behaviours.greet import Ask, Show
from behaviours.language import parse_colour, parse_hair_colour, parse_hair_length, parse_yes_no
from behaviours.motion import approach
from story import goals
from story.beliefs import courtable, face_of, favourite, gargamel, objects_of, ring_known, subject_face, woman

Access = py_trees.common.Access
Status = py_trees.common.Status



# ------------------------------------------------------------------ what the robot knows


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
    if bb.get(keys.REJECTED):
        parts.append("out: " + women_cases(bb))
    rec = recovery.counts(bb.get(keys.RECOVERIES))
    if rec:
        parts.append("recoveries: " + ", ".join(f"{k} x{n}" for k, n in rec.items()))
    return "; ".join(parts)


#: The keys ``fail``, ``reject`` and ``second_pass`` set: a node whose callback calls one declares them.
FAIL_WRITES = (keys.OUTCOME,)
REJECT_WRITES = (keys.REJECTED, keys.WOMAN, keys.APPROVED)
SECOND_PASS_WRITES = (keys.EXPLORE_PASS, keys.EXPLORE_TOUR, keys.EXPLORE_INDEX, keys.EXPLORED)


def fail(bb, robot, reason: str) -> None:
    if bb.get(keys.OUTCOME) is None:
        bb.set(keys.OUTCOME, ("failure", reason))
        log(bb, robot, f"mission failed: {reason}", level=logging.ERROR)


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
    """Candidate poses in front of the face of ``name_fn(bb)`` (story.goals.face_candidates)."""
    def goal(bb, services=None):
        f = face_of(bb, name_fn(bb))
        return None if f is None else goals.face_candidates(f, services, bb.get(keys.POSE))
    return goal


#: (distance m, angle off the normal) of the places to talk from after a silence, before the
#: other face candidates: squarely in front of the face and closer than the usual 0.5-0.6 m
CLOSER = ((0.45, 0.0), (0.5, 0.0))


def talk_places(name_fn: Callable):
    """Where else to talk to ``name_fn(bb)`` from after a silence (``behaviours.converse``): in
    front of her face along its normal and closer (``CLOSER``), then the other face candidates
    (story.goals.face_candidates), each checked for clearance on the current costmap."""
    def places(bb, services=None):
        who = name_fn(bb)
        f = face_of(bb, who)
        if f is None or services is None:
            return []
        pose = bb.get(keys.POSE)
        out = []
        for d, a in CLOSER:
            out += [Place(p, f"in front of {who}'s face, {d:.2f} m") for p in
                    goals.in_front_candidates(f, services, pose, ((d, a),), goals.FACE_MARGIN)]
        out += [Place(p, f"another place in front of {who}") for p in goals.face_candidates(f, services, pose)]
        return out
    return places


def converse(ask: Ask, name_fn: Callable, name_key: str) -> Converse:
    """``ask`` (whose ``who`` is ``name_fn``) in a ``Converse``: on silence the robot moves to
    where the person hears it (``talk_places``) and asks again (a ``reposition`` recovery)."""
    return Converse(ask, places=talk_places(name_fn), extra_keys=(keys.FACES, name_key))


# ------------------------------------------------------------------ the jobs


#: Re-asks of a question whose answer is heard twice before the story acts on it (Ask's ``check``):
#: every answer that decides whom to court, which ring to fetch, or whether she is out is checked,
#: since a misheard answer acted on costs a trip across the arena or the woman who would say yes.
CHECKED_RETRIES = 3


def taste_unknown(bb) -> bool:
    """Gargamel seen, his taste not (fully) known."""
    prefs = bb.get(keys.PREFS)
    return (prefs is None or None in prefs) and face_of(bb, gargamel(bb)) is not None


def ask_gargamel_parts() -> dict:
    """Go to Gargamel, ask the hair length and colour he likes (the Attempts' arguments)."""
    def got_length(bb, value, text):
        bb.set(keys.PREFS, (value, None))

    def got_colour(bb, value, text):
        bb.set(keys.PREFS, (bb.get(keys.PREFS)[0], value))

    go = approach("Go to Gargamel", face_goal(gargamel), extra_keys=(keys.FACES, keys.GARGAMEL))
    ask_len = Ask("Ask hair length", "Hello Gargamel! I am your matchmaker. Do you like women with long or short hair?",
                  parse_hair_length, got_length, retries=CHECKED_RETRIES, write_keys=(keys.PREFS,),
                  check=lambda bb, v: f"Did I hear you right: you like women with {v} hair?",
                  who=gargamel, extra_keys=(keys.GARGAMEL,))
    ask_col = Ask("Ask hair colour", "And do you like dark or bright hair?", parse_hair_colour, got_colour,
                  retries=CHECKED_RETRIES, write_keys=(keys.PREFS,),
                  check=lambda bb, v: f"Did I hear you right: you like {v} hair?",
                  who=gargamel, extra_keys=(keys.GARGAMEL,))

    def give_up(bb, robot, target, reason):
        fail(bb, robot, f"could not learn what gargamel likes ({reason})")

    return dict(writes=FAIL_WRITES, child=py_trees.composites.Sequence("Gargamel", memory=True,
                                                                       children=[go, converse(ask_len, gargamel, keys.GARGAMEL),
                                                                                 converse(ask_col, gargamel, keys.GARGAMEL)]),
                target=gargamel, give_up=give_up, subject=subject_face(gargamel))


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


def taste_known_nobody_chosen(bb) -> bool:
    prefs = bb.get(keys.PREFS)
    return prefs is not None and None not in prefs and bb.get(keys.WOMAN) is None


def could_not_ask(bb, who: str, reason: str) -> str:
    """Why the robot gave up asking ``who``: where every try ended without a path (``reason``, from
    ``behaviours.nodes.tried``, names only "no path ..." failures), her face by name and place as
    ``mission world check`` names an unreachable one ("ana's face at (-0.30, 0.40): no reachable
    pose in front (...)", at the tracked position); else ``could not ask her (reason)``."""
    what = reason.split(" rounds: ", 1)[-1]
    f = face_of(bb, who)
    if f is not None and what and all(part.startswith("no path") for part in what.split(", ")):
        return (f"{who}'s face at ({float(f.position[0]):.2f}, {float(f.position[1]):.2f}): no reachable pose in "
                f"front (could not ask her: {reason})")
    return f"could not ask her ({reason})"


def colour_unknown(bb) -> bool:
    """A woman chosen, her face known, her favourite colour not."""
    w = bb.get(keys.WOMAN)
    return w is not None and w not in bb.get(keys.FAVOURITE) and face_of(bb, w) is not None


def ask_colour_parts() -> dict:
    """Go to her, ask her favourite colour (heard twice); she is out when it cannot be asked."""
    def got(bb, value, text):
        fav = dict(bb.get(keys.FAVOURITE))
        fav[bb.get(keys.WOMAN)] = value
        bb.set(keys.FAVOURITE, fav)

    seq = py_trees.composites.Sequence("Her colour", memory=True, children=[
        approach("Go to her", face_goal(woman), extra_keys=(keys.FACES, keys.WOMAN)),
        converse(Ask("Ask her colour", lambda bb: f"Hello {bb.get(keys.WOMAN)}! What is your favourite colour?",
                     parse_colour, got, retries=CHECKED_RETRIES, write_keys=(keys.FAVOURITE,), extra_keys=(keys.WOMAN,),
                     check=lambda bb, v: f"Did I hear you right: your favourite colour is {v}?", who=woman),
                 woman, keys.WOMAN),
    ])
    return dict(child=seq, target=woman, subject=subject_face(woman), writes=REJECT_WRITES,
                give_up=lambda bb, robot, t, reason: reject(bb, robot, t, could_not_ask(bb, t, reason)))


def cannot_court(bb) -> bool:
    """Once the arena is explored, a woman whose colour has no ring or no well cannot be courted."""
    w, c = bb.get(keys.WOMAN), favourite(bb)
    if w is None or c is None or not bb.get(keys.EXPLORED):
        return False
    return not courtable(bb, c)


def next_candidate(bb, robot):
    """She is out: no ring or no well of her colour (or her ring fell off the hook)."""
    c = favourite(bb)
    what = "ring" if not ring_known(bb, c) else "well"
    lost = any(kind == "ring_lost" and f"the {c} ring" in why for _, kind, why in bb.get(keys.RECOVERIES))
    if what == "ring" and lost:
        reject(bb, robot, bb.get(keys.WOMAN), f"her {c} ring fell off the hook and no other {c} ring is in the arena")
    else:
        reject(bb, robot, bb.get(keys.WOMAN), f"no {what} of colour {c} in the arena")


def to_be_approved(bb) -> bool:
    """Her ring and well known, not approved, Gargamel's face known."""
    w = bb.get(keys.WOMAN)
    # not before her ring and her well are known: a woman whose ring is never found cannot be
    # courted, and Gargamel asked about her meanwhile is a trip for nothing (the exploration
    # that searches for it runs first: the jobs below)
    return (w is not None and courtable(bb, favourite(bb)) and bb.get(keys.APPROVED) != w
            and face_of(bb, gargamel(bb)) is not None)


def approval_parts() -> dict:
    """Back to Gargamel, show him her picture, ask whether he likes her (heard twice)."""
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
        approach("Back to Gargamel", face_goal(gargamel), extra_keys=(keys.FACES, keys.GARGAMEL)),
        Show("Show her picture", picture, extra_keys=(keys.FACES, keys.WOMAN)),
        converse(Ask("Ask approval", lambda bb: f"This is {bb.get(keys.WOMAN)}. Do you like her?", parse_yes_no, got,
                     retries=CHECKED_RETRIES, write_keys=(keys.APPROVED, keys.REJECTED, keys.WOMAN),
                     extra_keys=(keys.WOMAN, keys.GARGAMEL),
                     check=lambda bb, v: f"Just to be sure: do you like {bb.get(keys.WOMAN)}?", who=gargamel),
                 gargamel, keys.GARGAMEL),
    ])
    return dict(child=seq, target=woman, subject=subject_face(gargamel), writes=REJECT_WRITES,
                give_up=lambda bb, robot, t, reason: reject(bb, robot, t, f"no approval ({reason})"))


def ring_in_hand(bb) -> bool:
    """Approved, and her ring on the hook."""
    w = bb.get(keys.WOMAN)
    c = favourite(bb)
    return w is not None and bb.get(keys.APPROVED) == w and c is not None and bb.get(keys.RING) == c


def propose_parts() -> dict:
    """Go to her with the ring, ask her to marry Gargamel (heard twice)."""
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
        approach("Go to her with the ring", face_goal(woman), extra_keys=(keys.FACES, keys.WOMAN)),
        converse(Ask("Propose", "Will you marry Gargamel?", parse_yes_no, got, retries=CHECKED_RETRIES,
                     write_keys=(keys.ANSWER, keys.OUTCOME, keys.REJECTED, keys.WOMAN, keys.APPROVED),
                     check=lambda bb, v: "Just to be sure: will you marry Gargamel?", who=woman),
                 woman, keys.WOMAN),
    ])
    return dict(child=seq, target=woman, subject=subject_face(woman), writes=REJECT_WRITES,
                give_up=lambda bb, robot, t, reason: reject(bb, robot, t, f"could not propose ({reason})"))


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


def back(bb) -> list:
    """Women put out because their ring or well was never seen, whose ring and well are known now
    (the second tour found what was missing)."""
    return [n for n, r in bb.get(keys.REJECTED).items() if _missing(r) and courtable(bb, bb.get(keys.FAVOURITE).get(n))]


def back_in_the_story(bb, robot):
    rejected = dict(bb.get(keys.REJECTED))
    for n in back(bb):
        log(bb, robot, f"{n} is back in the story: her {bb.get(keys.FAVOURITE).get(n)} ring and well are known now")
        rejected.pop(n)
    bb.set(keys.REJECTED, rejected)


def _case_kind(reason: str) -> str:
    """What kind of case a woman's rejection is: refused, disliked, missing (her ring or well
    never seen), or other (a step that failed every round)."""
    if reason == "she refused":
        return "refused"
    if reason == "gargamel does not like her":
        return "disliked"
    return "missing" if _missing(reason) else "other"


def _searching(bb) -> bool:
    """The second tour is under way (``second_pass`` started it, not yet done)."""
    return bb.get(keys.EXPLORE_PASS) >= 2 and not bb.get(keys.EXPLORED)


def woman_case(bb, name: str, reason: str) -> str:
    """One woman's case in a few words: 'ana refused', 'dora: no yellow ring after two tours'."""
    kind = _case_kind(reason)
    if kind == "refused":
        return f"{name} refused"
    if kind == "disliked":
        return f"gargamel does not like {name}"
    if kind == "missing":
        what = "ring" if reason.startswith("no ring") else "well"
        colour = bb.get(keys.FAVOURITE).get(name)
        if _searching(bb):
            return f"{name}: no {colour} {what} yet (searched for on the second tour)"
        return f"{name}: no {colour} {what} after {'two tours' if bb.get(keys.EXPLORE_PASS) >= 2 else 'one tour'}"
    return f"{name}: {reason}"


def women_cases(bb, *, kinds: tuple[str, ...] | None = None) -> str:
    """Each woman out of the story with her case, in the order they went out (``kinds``: only
    those cases), joined by '; '."""
    return "; ".join(woman_case(bb, n, r) for n, r in bb.get(keys.REJECTED).items()
                     if kinds is None or _case_kind(r) in kinds)


def second_search(bb) -> str | None:
    """What the second tour searches for while it is under way and nobody is being courted:
    "dora's yellow ring", "gargamel", "a matching woman"; None otherwise."""
    if not _searching(bb) or bb.get(keys.WOMAN) is not None:
        return None
    missing = []
    for n, r in bb.get(keys.REJECTED).items():
        if _case_kind(r) == "missing":
            missing.append(f"{n}'s {bb.get(keys.FAVOURITE).get(n)} {'ring' if r.startswith('no ring') else 'well'}")
    if missing:
        return " and ".join(missing)
    if face_of(bb, gargamel(bb)) is None:
        return gargamel(bb)
    return "a matching woman"


def budget_reason(bb) -> str:
    """The reason when the time budget runs out: during the second search, what it searched for
    and each other woman's case ("time budget exceeded (during the second search for dora's
    yellow ring; ana refused)"); otherwise what the robot was at (``progress_summary``). The
    details are in brackets, so that 'time budget exceeded' counts as one reason across missions
    (``mission.fault_matrix.reason_head``)."""
    search = second_search(bb)
    if search is not None:
        others = women_cases(bb, kinds=("refused", "disliked", "other"))
        return f"time budget exceeded (during the second search for {search}" + (f"; {others})" if others else ")")
    summary = progress_summary(bb)
    return "time budget exceeded" + (f" ({summary})" if summary else "")


def give_up_reason(bb, robot) -> str:
    """Why the story cannot go on once everything is explored and nothing is left to try. With
    women out of the story: a headline for them all, then each woman's case in brackets ("no
    willing woman (ana refused; dora: no yellow ring after two tours)"): never only the first
    woman's kind of case when they are out for different ones. The headline: "no willing woman"
    when one refused; "gargamel approves of no woman" when he liked none of them; "could not court
    any woman" when a step failed for one every round; the missing thing itself when every woman
    misses the same one ("no ring of colour red in the arena"); else "no woman can be courted"."""
    if face_of(bb, gargamel(bb)) is None:
        return "gargamel not found"
    if bb.get(keys.PREFS) is None or None in bb.get(keys.PREFS):
        return "could not learn what gargamel likes"
    rejected = bb.get(keys.REJECTED)
    if not rejected:
        return "no matching woman found"
    kinds = {_case_kind(r) for r in rejected.values()}
    if "refused" in kinds:
        head = "no willing woman"
    elif kinds == {"disliked"}:
        head = "gargamel approves of no woman"
    elif "other" in kinds:
        head = "could not court any woman"
    elif kinds == {"missing"} and len(set(rejected.values())) == 1:
        head = next(iter(rejected.values()))
    else:
        head = "no woman can be courted"
    return f"{head} ({women_cases(bb)})"
