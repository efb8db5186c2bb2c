"""A robot that notices it is not heard, against fakes (Nav2 style: which recovery fires, how often).

A person hears the robot only from some places (``mission.testing.Person.hears``); silence after a question
must move the robot (``reposition``: back to where she last answered, else in front of her face
and closer) before it asks again, never re-ask from the same place until the moves are spent.
"""

from __future__ import annotations

import math

from behaviours import keys
from behaviours.converse import REPOSITIONS, Place, reposition_places
from behaviours.greet import HeardAt
from behaviours.recovery import counts
from mission.testing import Obj, Person
from test_story_recovery import _run_tree, _story
from test_story_tree import face, people, world_objects

ANNA = (4.5, 3.9)  # her face; its normal (0, -1)
GARGAMEL = (1.5, 3.9)


def _off_normal(pose, face_xy, normal):
    """(distance m, degrees off the face normal) of the robot's pose."""
    dx, dy = pose[0] - face_xy[0], pose[1] - face_xy[1]
    d = math.hypot(dx, dy)
    return d, math.degrees(math.acos(max(-1.0, min(1.0, (dx * normal[0] + dy * normal[1]) / d))))


def _within(face_xy, normal, *, dist: float, cone_deg: float):
    def hears(pose):
        d, a = _off_normal(pose, face_xy, normal)
        return d <= dist and a <= cone_deg
    return hears


def _asks(robot, words: str, log: list):
    """on_tick: the robot's pose each time it says a sentence with ``words`` (a new sentence)."""
    seen = [0]

    def watch():
        while seen[0] < len(robot.said):
            if words in robot.said[seen[0]].lower():
                log.append(tuple(robot.pose))
            seen[0] += 1
    return watch


def _repositions(bb):
    return [trigger for _, kind, trigger in bb.get(keys.RECOVERIES) if kind == "reposition"]


def test_a_woman_who_answered_before_and_is_silent_now_is_asked_again_from_where_she_answered():
    # the pillar hall: anna answered her colour from in front of her; then her face's tracked
    # approach pose drifts 60 degrees to the side (a round pillar's normal), where she cannot hear
    ps = people({"favourite colour": "Green.", "marry": "Yes!"})
    anna = next(p for p in ps if p.name == "anna")
    anna.hears = _within(ANNA, (0, -1), dist=1.0, cone_deg=30)
    bb, robot, services, tracker = _story(world_objects(), ps=ps)
    proposals: list = []
    watch, drift = _asks(robot, "marry", proposals), _drifting_anna(bb, tracker)

    def on_tick():
        drift()
        watch()

    _run_tree(bb, robot, services, max_ticks=10000, on_tick=on_tick)
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")
    # one reposition, for the proposal, back to where anna last answered
    moves = _repositions(bb)
    assert len(moves) == 1 and moves[0].startswith("anna silent at") and "where anna last answered" in moves[0]
    assert "for Propose" in moves[0]
    # asked first from the side (60 degrees off her normal), then from where she had answered
    first, second = proposals[0], proposals[1]
    assert abs(_off_normal(first, ANNA, (0, -1))[1] - 60) < 12
    t_move = next(t for t, kind, _ in bb.get(keys.RECOVERIES) if kind == "reposition")
    records = bb.get(keys.HEARD_FROM)["anna"]
    assert all(isinstance(h, HeardAt) for h in records)
    heard = [h.pose for h in records if h.stamp < t_move]  # her colour: answer and check
    assert len(heard) == 2
    assert min(math.hypot(second[0] - p[0], second[1] - p[1]) for p in heard) < 0.15
    assert math.hypot(second[0] - first[0], second[1] - first[1]) > 0.3
    assert _off_normal(second, ANNA, (0, -1))[1] < 30
    # the silence was re-asked once from the new place, never from the side again
    assert sum(1 for p in proposals if math.hypot(p[0] - first[0], p[1] - first[1]) < 0.1) == 1


def test_a_silent_person_never_heard_before_is_asked_again_in_front_of_her_face_and_closer():
    # gargamel hears only within 0.62 m; his face's tracked approach pose is 0.8 m out: the first
    # question meets silence, the robot moves in front of his face, 0.45 m out, and asks again
    # (the approach ends within 10 cm of its goal, a reposition within 6 cm)
    ps = people({"favourite colour": "Green.", "marry": "Yes!"})
    garg = ps[0]
    garg.hears = _within(GARGAMEL, (0, -1), dist=0.62, cone_deg=30)
    objs = [Obj(1, "face", (*GARGAMEL, 0.35), (GARGAMEL[0], GARGAMEL[1] - 0.8, math.pi / 2), identity="gargamel",
                image=face(1, "gargamel", *GARGAMEL, 0, -1).image) if getattr(o, "identity", None) == "gargamel" else o
            for o in world_objects()]
    bb, robot, services, _ = _story(objs, ps=ps)
    taste: list = []
    _run_tree(bb, robot, services, max_ticks=10000, on_tick=_asks(robot, "long or short", taste))
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")
    moves = _repositions(bb)
    # his taste: in front of his face, closer; his approval (a later trip, to 0.8 m again): back
    # to where he last answered; no more
    assert len(moves) == 2 and counts(bb.get(keys.RECOVERIES))["reposition"] == 2
    assert "in front of gargamel's face, 0.45 m" in moves[0] and "for Ask hair length" in moves[0]
    assert "where gargamel last answered" in moves[1] and "for Ask approval" in moves[1]
    d0, _ = _off_normal(taste[0], GARGAMEL, (0, -1))
    d1, a1 = _off_normal(taste[1], GARGAMEL, (0, -1))
    assert 0.7 < d0 < 0.9 and 0.35 < d1 < 0.56 and a1 < 15
    assert len(taste) == 2  # asked twice: once unheard, once heard (the check is 'long', not 'long or short')


def test_a_person_who_answers_at_once_causes_no_reposition():
    bb, robot, services, _ = _story(world_objects())
    _run_tree(bb, robot, services)
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")
    k = counts(bb.get(keys.RECOVERIES))
    assert "reposition" not in k and "re_ask" not in k
    heard = bb.get(keys.HEARD_FROM)
    assert set(heard) == {"gargamel", "anna"}  # every understood reply remembered, per person
    assert all(isinstance(h, HeardAt) and len(h.pose) == 3 for hs in heard.values() for h in hs)


def _drifting_anna(bb, tracker):
    """on_tick: once anna's colour is known, her face's tracked approach pose drifts 60 degrees
    to the side of her normal (0.6 m out), as on a round pillar."""
    side = math.radians(60)
    side_pose = (ANNA[0] + 0.6 * math.sin(side), ANNA[1] - 0.6 * math.cos(side))
    drifted = Obj(2, "face", (ANNA[0], ANNA[1], 0.35),
                  (*side_pose, math.atan2(ANNA[1] - side_pose[1], ANNA[0] - side_pose[0])), identity="anna",
                  image=face(2, "anna", *ANNA, 0, -1).image)

    def on_tick():
        if "anna" in bb.get(keys.FAVOURITE) and drifted not in tracker.objects:
            tracker.objects[:] = [drifted if getattr(o, "identity", None) == "anna" else o for o in tracker.objects]
    return on_tick


def test_repeated_silence_is_bounded_and_ends_in_the_set_aside_and_give_up_path():
    # anna answers her colour, then hears nothing from anywhere; her face's approach pose has
    # drifted to the side: each proposal run moves once (back to where she answered), where the
    # silence is re-asked in place (she was heard there: moving on would not help); the runs fail,
    # are retried later, set aside, and she is given up; bella (blue) is courted instead
    ps = people({"favourite colour": "Green.", "marry": "Yes!"}, {"favourite colour": "Blue.", "marry": "Yes!"})
    anna = next(p for p in ps if p.name == "anna")
    bb, robot, services, tracker = _story(world_objects(), ps=ps)
    anna.hears = lambda pose: "anna" not in bb.get(keys.FAVOURITE)
    _run_tree(bb, robot, services, max_ticks=30000, on_tick=_drifting_anna(bb, tracker))
    assert bb.get(keys.OUTCOME) == ("success", "bella said yes")
    assert bb.get(keys.REJECTED)["anna"].startswith("could not propose (")
    runs = [e for _, e in bb.get(keys.EVENTS) if e.startswith("Proposal failed for anna")]
    moves = [m for m in _repositions(bb) if m.startswith("anna")]
    k = counts(bb.get(keys.RECOVERIES))
    assert len(runs) >= 3 and len(moves) == len(runs) <= REPOSITIONS * len(runs)
    assert all("where anna last answered" in m for m in moves)
    assert k["set_aside"] >= 1 and k["retry_later"] >= 1
    # each failed run asked 4 times (the re-asks bounded as before): 'no answer after 4 asks'
    assert all("no answer after 4 asks" in e for e in runs)


def test_silence_where_she_was_heard_before_is_asked_again_in_place():
    # anna's first reply to the proposal is lost (a pause); the robot stands where she answered
    # her colour from: it asks again from there, no reposition
    bb, robot, services, _ = _story(world_objects())
    anna = next(p for p in robot.people if p.name == "anna")
    lost = []

    def hears(pose):
        if "anna" in bb.get(keys.FAVOURITE) and bb.get(keys.RING) and not lost:
            lost.append(pose)
            return False
        return True
    anna.hears = hears
    proposals: list = []
    _run_tree(bb, robot, services, on_tick=_asks(robot, "marry", proposals))
    assert lost and bb.get(keys.OUTCOME) == ("success", "anna said yes")
    k = counts(bb.get(keys.RECOVERIES))
    assert "reposition" not in k and k["re_ask"] == 1
    assert math.hypot(proposals[0][0] - proposals[1][0], proposals[0][1] - proposals[1][1]) < 0.01


def test_reposition_places_skip_where_she_was_not_heard():
    heard = (HeardAt((1.0, 1.0, 0.0), 10.0), HeardAt((2.0, 1.0, 0.0), 20.0))
    others = [Place((3.0, 1.0, 0.0), "in front of her face, 0.45 m"), Place((2.02, 1.01, 0.02), "another place")]
    out = reposition_places(heard, others, tried=[(1.03, 1.0, 0.05)], who="ana")
    # the latest place she answered from first; the older one is where she was just not heard;
    # a place the same as one before it is left out
    assert [p.what for p in out] == ["where ana last answered", "in front of her face, 0.45 m"]
    assert out[0].pose == (2.0, 1.0, 0.0)
