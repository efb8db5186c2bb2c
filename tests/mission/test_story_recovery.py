"""Recovery in the story, against fakes: no single failed step ends a target.

Nav2's behaviour-tree tests count which recoveries ran (``TestAllFailure``); these do the same
with the report's recovery kinds (``behaviours.recovery``): each test makes one step fail the way
it fails in the simulator and asserts which recoveries fired, how often, and that the story
still ends where it should.
"""

from __future__ import annotations

import math

import py_trees

from behaviours import keys, nodes
from behaviours.arm import HookWatch
from behaviours.recovery import counts
from mission.testing import FakeRobot, FakeTracker, Obj, Person, fresh_blackboard, services_for, tick
from story import arm as arm_jobs, beliefs
from test_story_tree import GALLERY, face, people, run_story, world_objects

S = py_trees.common.Status


def _kinds(bb):
    return counts(bb.get(keys.RECOVERIES))


# ------------------------------------------------------------------ Attempts in isolation


class Flaky(py_trees.behaviour.Behaviour):
    """FAILURE for the first ``fails`` ticks it is started, then SUCCESS."""

    def __init__(self, fails: int):
        super().__init__("Flaky")
        self.fails, self.starts = fails, []
        self.robot = None

    def setup(self, **kwargs):
        self.robot = kwargs["robot"]

    def update(self):
        self.starts.append(self.robot.now())
        if len(self.starts) <= self.fails:
            self.feedback_message = "no goal"
            return S.FAILURE
        return S.SUCCESS


def _attempts(fails: int):
    bb = fresh_blackboard()
    robot = FakeRobot()
    child = Flaky(fails)
    gave_up = []
    node = nodes.Attempts("Job", child, target=lambda bb: "t", give_up=lambda bb, r, t, why: gave_up.append(why), writes=())
    node.setup(robot=robot)
    child.setup(robot=robot)
    return bb, robot, node, child, gave_up


def _run(node, robot, seconds, on_tick=None):
    statuses = []
    for _ in range(int(seconds * 10)):
        node.tick_once()
        statuses.append(node.status)
        if on_tick:
            on_tick()
        robot.step(0.1)
    return statuses


def test_retries_are_spaced_in_simulated_time_then_the_target_is_set_aside():
    bb, robot, node, child, gave_up = _attempts(fails=100)
    _run(node, robot, 60.0)
    # three tries in the first round: at 0 s, after 3 s, after 6 s more; never on consecutive ticks
    assert child.starts[:3] == [0.0, 3.0, 9.0]
    assert len(child.starts) == 3  # then set aside: nothing new is known, so no more tries
    e = bb.get(keys.ATTEMPTS)["Job|t"]
    assert e["aside"] and e["rounds"] == 1 and e["total"] == 3
    assert _kinds(bb) == {"retry_later": 2, "set_aside": 1}
    assert not gave_up


def test_a_set_aside_target_comes_back_when_something_new_is_known():
    bb, robot, node, child, gave_up = _attempts(fails=3)
    _run(node, robot, 15.0)
    assert len(child.starts) == 3 and bb.get(keys.ATTEMPTS)["Job|t"]["aside"]
    bb.set(keys.EXPLORE_INDEX, 4)  # more of the arena explored
    st = _run(node, robot, 15.0)
    assert S.SUCCESS in st and st[:st.index(S.SUCCESS)].count(S.FAILURE) == st.index(S.SUCCESS)
    assert child.starts[3] >= 9.0 + nodes.ASIDE_MIN  # taken up again after ASIDE_MIN, and it works now
    assert "Job|t" not in bb.get(keys.ATTEMPTS)  # done: forgotten
    assert _kinds(bb) == {"reconsider": 1, "retry_later": 2, "set_aside": 1}
    assert not gave_up


def test_given_up_only_after_every_round_with_what_was_tried():
    bb, robot, node, child, gave_up = _attempts(fails=100)

    def news():  # something new every few seconds (exploration goes on)
        bb.set(keys.EXPLORE_INDEX, int(robot.t // 5))

    for _ in range(2000):
        node.tick_once()
        news()
        if gave_up:
            break
        robot.step(0.1)
    assert len(child.starts) == nodes.ATTEMPTS * nodes.ROUNDS
    assert gave_up == ["tried 9 times in 3 rounds: no goal x9"]
    assert _kinds(bb) == {"reconsider": 2, "retry_later": 6, "set_aside": 2}
    assert "Job|t" not in bb.get(keys.ATTEMPTS)  # a fresh start, should the target come up again


# ------------------------------------------------------------------ the whole tree


def test_a_ring_without_a_pick_pose_gets_one_from_the_map():
    # the detector found no pick pose for the green ring: the story computes one from the wall
    objs = [o if not (o.type == "ring" and o.colour == "green") else Obj(o.id, "ring", o.position, None, colour="green")
            for o in world_objects()]
    bb, robot = run_story(objs, people({"favourite colour": "Green.", "marry": "Yes!"}))
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")


def test_an_unreachable_approach_pose_gives_way_to_another():
    # a well stands right where the robot would stand to talk to anna: another pose in front of
    # her (off her normal, within hearing) is taken
    objs = world_objects() + [Obj(30, "cylinder", (4.5, 3.4, 0.2), None, colour="white")]
    bb, robot = run_story(objs, people({"favourite colour": "Green.", "marry": "Yes!"}))
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")
    assert _kinds(bb).get("alternative_goal", 0) >= 1
    assert "set_aside" not in _kinds(bb)


class PickyArm:
    """Takes the ring only when the tine reaches at least ``min_extend`` (the estimate is 1 cm short)."""

    def __init__(self, arm, min_extend):
        self.arm, self.min_extend = arm, min_extend
        orig = arm.step

        def step(dt):
            before = arm.pos["arm_lift"]
            orig(dt)
            if arm.load and arm.pos["arm_extend"] < self.min_extend and before < arm.pos["arm_lift"]:
                arm.load = 0.0  # the tine did not pass the hole: no ring
        arm.step = step


def test_a_missed_pick_is_retried_deeper_and_succeeds():
    bb, robot, services, _ = _story(world_objects())
    PickyArm(robot.arm, min_extend=0.245)
    bb_out, _ = _run_tree(bb, robot, services)
    assert bb_out.get(keys.OUTCOME) == ("success", "anna said yes")
    k = _kinds(bb_out)
    assert k["re_pick"] == 1  # one miss, then the deeper try of the search took the ring
    assert any("no ring on the hook" in e for _, e in bb_out.get(keys.EVENTS))


def _story(objs, *, gallery=GALLERY, ps=None):
    """A fresh blackboard, a fake robot in the story's room (anna willing, green) and its services."""
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(1.0, 1.2, 0.0), gallery=gallery,
                      people=ps if ps is not None else people({"favourite colour": "Green.", "marry": "Yes!"}))
    robot.arm.hook_height = 0.38
    tracker = FakeTracker(objs)
    return bb, robot, services_for(robot, tracker=tracker), tracker


def _run_tree(bb, robot, services, max_ticks=8000, on_tick=None):
    from mission.tree import create_root

    tree = py_trees.trees.BehaviourTree(create_root())
    tree.setup(timeout=15, robot=robot, services=services)
    for _ in range(max_ticks):
        tree.tick()
        if on_tick:
            on_tick()
        if bb.get(keys.OUTCOME) is not None:
            break
        robot.step(0.1)
    return bb, robot


def test_a_ring_lost_in_transport_is_noticed_and_another_is_fetched():
    objs = world_objects()
    objs.append(Obj(20, "ring", (5.2, 0.18, 0.4), (5.2, 0.52, 0.0), colour="green"))  # a second green ring
    bb, robot, services, _ = _story(objs)
    lost = []

    def slip():  # the ring falls off once, a while after it was taken
        if bb.get(keys.RING) == "green" and not lost and robot.arm.pos["arm_extend"] == 0.0 and robot.cmd[0] > 0.2:
            robot.arm.load = 0.0
            lost.append(robot.t)

    _run_tree(bb, robot, services, on_tick=slip)
    assert lost and bb.get(keys.OUTCOME) == ("success", "anna said yes")
    assert _kinds(bb)["ring_lost"] == 1
    assert len(bb.get(keys.DROPPED)) == 3  # both rings' wall places, and where the first one fell


def test_hook_watch_ignores_a_ring_put_down_on_purpose():
    bb = fresh_blackboard()
    robot = FakeRobot()
    w = HookWatch()
    w.setup(robot=robot)
    bb.set(keys.POSE, (1.0, 1.0, 0.0))
    bb.set(keys.RING, "red")
    bb.set(keys.RELEASING, True)
    assert tick(w, robot, 5) == [S.FAILURE] * 5 and bb.get(keys.RING) == "red"
    bb.set(keys.RELEASING, False)
    st = tick(w, robot, 3)
    assert st == [S.FAILURE, S.FAILURE, S.SUCCESS] and bb.get(keys.RING) is None
    assert _kinds(bb) == {"ring_lost": 1}


def test_an_unreachable_gargamel_is_set_aside_then_taken_up_when_nothing_else_is_left():
    # Gargamel's face: every pose in front of him is blocked at first (a marked obstacle); the
    # story sets him aside, explores, and when nothing else is left takes him up again: by then
    # the obstacle is gone (cleared), and the story ends well
    objs = world_objects()
    bb, robot, services, _ = _story(objs)
    services.mark_disc(1.5, 3.3, 0.45)  # a box in front of him
    services.costmap(0.0)
    cleared = []

    def clear():
        if "set_aside" in _kinds(bb) and not cleared:
            services.wells[:] = False  # the box went away
            services._dirty = True
            cleared.append(robot.t)

    _run_tree(bb, robot, services, on_tick=clear)
    assert cleared and bb.get(keys.OUTCOME) == ("success", "anna said yes")
    k = _kinds(bb)
    # Nav2's TestAllFailure style: two spaced retries, set aside once, looked at again from the
    # front once (that round), taken up again once
    assert k == {"retry_later": 2, "set_aside": 1, "re_look": 1, "reconsider": 1}


def test_gargamel_is_found_by_his_role_not_his_name():
    from mission.testing import Person
    from robot_api.messages import GalleryEntry
    import test_story_tree as T

    gallery = (GalleryEntry("azrael", T.FACE, "gargamel"),) + T.GALLERY[1:]
    objs = [face(1, "azrael", 1.5, 3.9, 0, -1) if getattr(o, "identity", None) == "gargamel" else o
            for o in world_objects()]
    ps = people({"favourite colour": "Green.", "marry": "Yes!"})
    ps = [Person("azrael", p.face_xy, p.normal, p.answers) if p.name == "gargamel" else p for p in ps]
    bb, robot, services, _ = _story(objs, gallery=gallery, ps=ps)
    _run_tree(bb, robot, services)
    assert bb.get(keys.GARGAMEL) == "azrael"
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")


def test_a_coin_seen_beside_the_well_after_the_toss_makes_it_toss_again():
    objs = world_objects()
    bb, robot, services, tracker = _story(objs)
    bounced = []

    def bounce():  # the first coin bounces out of the green well (2.0, 2.0) and lies 0.5 m from it
        if len(robot.arm.released) == 1 and not bounced:
            tracker.objects.append(Obj(40, "coin", (2.5, 2.1, 0.0)))
            bounced.append(robot.t)

    _run_tree(bb, robot, services, on_tick=bounce)
    assert bounced and bb.get(keys.OUTCOME) == ("success", "anna said yes")
    assert len(robot.arm.released) == 2  # tossed again
    assert _kinds(bb)["re_toss"] == 1
    assert any("a coin lies beside the green well" in e for _, e in bb.get(keys.EVENTS))


def test_after_a_toss_the_floor_is_looked_at_from_all_around_the_well():
    # a coin out of a well lies about 0.5 m from it, in any direction; from one view the floor
    # nearer than ~0.7 m and a strip behind the well are out of sight, so the views must surround
    # it (with two, 120 degrees apart, a coin 0.54 m in front of the second went unseen)
    bb, robot, services, _ = _story(world_objects())
    seen_from = []

    def watch():
        toss = bb.get(keys.TOSS)
        if toss is not None and robot.cmd == (0.0, 0.0):
            (wx, wy), (x, y) = toss[2], robot.pose[:2]
            if 0.85 <= math.hypot(x - wx, y - wy) <= 1.3:
                seen_from.append(math.degrees(math.atan2(y - wy, x - wx)))

    _run_tree(bb, robot, services, on_tick=watch)
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")
    # every direction around the well is within 75 degrees of a place the robot looked from
    assert all(min(abs((d - a + 180) % 360 - 180) for a in seen_from) <= 75 for d in range(0, 360, 10))


def test_coins_at_the_wells_foot_or_far_away_are_not_strays():
    bb = fresh_blackboard()
    bb.set(keys.TOSS, (10.0, "green", (2.0, 2.0), frozenset({1})))
    bb.set(keys.COINS, [Obj(1, "coin", (2.6, 2.0, 0.0)),  # seen before the toss
                        Obj(2, "coin", (2.1, 2.0, 0.0)),  # at the foot of the well (its rim is 0.12 m out)
                        Obj(3, "coin", (3.5, 2.0, 0.0)),  # 1.5 m away: not this toss
                        Obj(4, "coin", (2.0, 2.5, 0.0))])  # beside it: missed
    assert [o.id for o in arm_jobs.coins_beside_the_well(bb)] == [4]


def test_a_ring_missed_by_the_first_tour_is_searched_for_in_a_second_one():
    # anna's green ring is not seen in the first tour (say it was too far from every point): the
    # story would end 'no willing woman'; the second tour finds it and she is courted after all
    objs = world_objects()
    ring = next(o for o in objs if o.type == "ring" and o.colour == "green")
    objs.remove(ring)
    bb, robot, services, tracker = _story(objs)

    def reveal():
        if bb.get(keys.EXPLORE_PASS) == 2 and bb.get(keys.EXPLORE_INDEX) >= 1 and ring not in tracker.objects:
            tracker.objects.append(ring)

    _run_tree(bb, robot, services, max_ticks=12000, on_tick=reveal)
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")
    assert any("exploring the arena again" in e for _, e in bb.get(keys.EVENTS))
    assert any("anna is back in the story" in e for _, e in bb.get(keys.EVENTS))


def test_the_second_tour_happens_once_and_then_the_reason_stands():
    objs = [o for o in world_objects() if not (o.type == "ring" and o.colour == "green")]
    ps = people({"favourite colour": "Green.", "marry": "Yes!"})
    bb, robot, services, _ = _story(objs, ps=ps)
    _run_tree(bb, robot, services, max_ticks=15000)
    assert bb.get(keys.OUTCOME)[0] == "failure"
    assert sum("exploring the arena again" in e for _, e in bb.get(keys.EVENTS)) == 1
    assert bb.get(keys.REJECTED)["anna"] == "no ring of colour green in the arena"  # (bella never answers here)


def test_no_coins_left_is_final_at_once():
    bb, robot, node, child, gave_up = _attempts(fails=100)
    node.final = lambda why: "no goal" in why  # stands in for 'no coins left'
    node.tick_once()
    assert len(child.starts) == 1 and gave_up == ["no goal: nothing to try again"]  # no retry, no wait
    assert "Job|t" not in bb.get(keys.ATTEMPTS) and not bb.get(keys.RECOVERIES)


def test_a_ring_that_cannot_be_picked_gives_way_to_the_other_ring_of_her_colour():
    # the nearer green ring is a false one (the hook never takes it: it hangs where the fake arm
    # finds nothing); the other green ring is taken
    objs = [o for o in world_objects(("green",)) if o.id != 10]
    objs.append(Obj(10, "ring", (2.0, 0.18, 0.55), (2.0, 0.52, 0.0), colour="green"))
    objs.append(Obj(20, "ring", (4.4, 0.18, 0.4), (4.4, 0.52, 0.0), colour="green"))
    bb, robot, services, _ = _story(objs)
    bb_out, _ = _run_tree(bb, robot, services)
    assert bb_out.get(keys.OUTCOME) == ("success", "anna said yes")
    assert _kinds(bb_out)["re_pick"] >= 1 and math.hypot(robot.pose[0] - 4.5, robot.pose[1] - 3.3) < 0.5


def test_after_a_round_of_failures_at_one_object_the_other_is_tried_before_setting_aside():
    bb = fresh_blackboard()
    robot = FakeRobot()
    child = Flaky(100)
    a = Obj(1, "ring", (1.0, 0.0, 0.4), None, colour="green")
    b = Obj(2, "ring", (3.0, 0.0, 0.4), None, colour="green")
    bb.set(keys.POSE, (0.0, 0.0, 0.0))

    def subject(bb):  # the ring a try goes to: a (nearer) until it has had a round of failures
        return beliefs.least_tried(bb, "Job|green", [a, b], bb.get(keys.POSE))

    node = nodes.Attempts("Job", child, target=lambda bb: "green", give_up=lambda *a: None, subject=subject, writes=())
    node.setup(robot=robot)
    child.setup(robot=robot)
    _run(node, robot, 60.0)
    e = bb.get(keys.ATTEMPTS)["Job|green"]
    assert e["by_subject"] == {"1": 3, "2": 3}  # a round at the nearer one, then a round at the other
    assert _kinds(bb) == {"retry_later": 4, "other_object": 1, "set_aside": 1}
    assert e["aside"] and e["rounds"] == 1


def test_a_refused_ring_hung_back_is_fetched_again_for_a_later_woman():
    # anna (green) refuses; bella (blue) refuses; dora (green) is willing: anna's green ring,
    # hung back on its peg when bella was courted, is picked again for dora (fresh seeds 205 and
    # 211: the one ring of the willing woman's colour, dropped on the floor after a refusal)
    ps = people({"favourite colour": "Green.", "marry": "No."}, {"favourite colour": "Blue.", "marry": "Never!"})
    ps.append(Person("dora", (5.9, 0.8), (-1, 0), {"favourite colour": "Green, like grass.", "marry": "Yes, gladly."}))
    bb, robot, services, _ = _story(world_objects() + [face(5, "dora", 5.9, 0.8, -1, 0)], ps=ps)
    bb_out, _ = _run_tree(bb, robot, services, max_ticks=16000)
    assert bb_out.get(keys.OUTCOME) == ("success", "dora said yes")
    assert _kinds(bb_out)["rehang"] == 2  # green for bella, then blue for dora
    # two coins: green (anna's, still in the green well, is dora's too) and blue (bella's)
    assert robot.arm.dropped == 0 and len(robot.arm.released) == 2
    assert bb_out.get(keys.COINED) == ["green", "blue"]


def test_a_ring_that_will_not_hang_back_is_put_down_on_the_floor():
    bb, robot, services, _ = _story(world_objects(), ps=people({"favourite colour": "Green.", "marry": "No."},
                                                              {"favourite colour": "Blue.", "marry": "Yes!"}))
    robot.arm.pegs = False
    bb_out, _ = _run_tree(bb, robot, services, max_ticks=16000)
    assert bb_out.get(keys.OUTCOME) == ("success", "bella said yes")
    assert (robot.arm.hung, robot.arm.dropped) == (0, 1) and "rehang" not in _kinds(bb_out)
    assert any("could not hang the green ring back" in e for _, e in bb_out.get(keys.EVENTS))


def test_a_woman_missed_by_the_first_tour_is_met_on_the_denser_second_one():
    # anna's and bella's faces are not seen on the first tour (a face the detector found from
    # nowhere on it): the story would end with no matching woman; the second tour, computed anew
    # (walls seen from nearer), meets anna
    objs = world_objects()
    hidden = [o for o in objs if o.type == "face" and o.identity in ("anna", "bella")]
    for o in hidden:
        objs.remove(o)
    bb, robot, services, tracker = _story(objs)
    first = []

    def reveal():
        tour = bb.get(keys.EXPLORE_TOUR)
        if tour is not None and not first:
            first.append(tour)
        if bb.get(keys.EXPLORE_PASS) == 2 and bb.get(keys.EXPLORE_INDEX) >= 1 and hidden[0] not in tracker.objects:
            tracker.objects.extend(hidden)

    _run_tree(bb, robot, services, max_ticks=12000, on_tick=reveal)
    assert bb.get(keys.OUTCOME) == ("success", "anna said yes")
    assert sum("exploring the arena again" in e for _, e in bb.get(keys.EVENTS)) == 1
    assert any(e.startswith("second exploration tour:") for _, e in bb.get(keys.EVENTS))
    assert len(bb.get(keys.EXPLORE_TOUR).points) > len(first[0].points)  # the denser tour


def test_of_two_tracks_claiming_one_person_the_one_with_more_votes_is_them():
    # a gallery person hangs once; a second track named after them is a misidentified picture
    # (seed 6: a second 'gargamel' 0.6 m beside jana)
    from types import SimpleNamespace as NS

    bb = fresh_blackboard()
    weak = NS(identity="gargamel", identity_votes={"gargamel": 4.1, "jana": 2.0}, count=9, position=(1.0, -0.4, 0.35))
    strong = NS(identity="gargamel", identity_votes={"gargamel": 15.3}, count=18, position=(-2.8, 2.1, 0.35))
    bb.set(keys.FACES, [weak, strong])
    assert beliefs.face_of(bb, "gargamel") is strong
    bb.set(keys.FACES, [weak])
    assert beliefs.face_of(bb, "gargamel") is weak and beliefs.face_of(bb, "jana") is None


def test_with_no_coins_left_after_a_toss_judged_a_miss_the_story_goes_on_with_it():
    # moderate faults, seed 2: every toss landed in the well, but false coin sightings beside it
    # made the robot toss again until no coin was left, and then every woman of that colour was
    # put out. With one coin: a (false) stray after it, then 'no coins left': she is courted on
    bb, robot, services, tracker = _story(world_objects())
    robot.arm.coins = 1
    seen = []

    def false_stray():
        if len(robot.arm.released) == 1 and not seen:
            tracker.objects.append(Obj(41, "coin", (2.5, 2.1, 0.0)))
            seen.append(robot.t)

    _run_tree(bb, robot, services, on_tick=false_stray)
    assert seen and bb.get(keys.OUTCOME) == ("success", "anna said yes")
    assert len(robot.arm.released) == 1 and bb.get(keys.TOSSED) == ["green"]
    assert _kinds(bb)["re_toss"] == 1 and "anna" not in bb.get(keys.REJECTED)
    assert any("no coins left; a coin went over the green well before" in e for _, e in bb.get(keys.EVENTS))


def test_a_refused_ring_goes_back_on_its_peg_once_the_next_woman_wants_another_colour():
    # not carried about while Gargamel is shown bella's picture and her well gets its coin: a
    # ring rests on the tine by friction, and every turn pushes it toward the tip (grasp_slip)
    ps = people({"favourite colour": "Green.", "marry": "No."}, {"favourite colour": "Blue.", "marry": "Yes!"})
    bb, robot, services, _ = _story(world_objects(), ps=ps)
    said = []  # (sim time, what the robot said)

    def watch():
        if robot.said and (not said or said[-1][1] is not robot.said[-1]):
            said.append((robot.t, robot.said[-1]))

    bb_out, _ = _run_tree(bb, robot, services, max_ticks=16000, on_tick=watch)
    assert bb_out.get(keys.OUTCOME) == ("success", "bella said yes")
    rehang = [t for t, kind, _ in bb_out.get(keys.RECOVERIES) if kind == "rehang"]
    asked_colour = [t for t, text in said if "bella" in text.lower() and "colour" in text.lower()]
    asked_gargamel = [t for t, text in said if "this is bella" in text.lower()]
    assert len(rehang) == 1 and asked_colour and asked_gargamel
    assert asked_colour[0] < rehang[0] < asked_gargamel[0]
    assert robot.arm.dropped == 0 and robot.arm.hung == 1


def test_a_refused_ring_stays_on_the_hook_for_a_next_woman_of_the_same_colour():
    # anna (green) refuses; bella wants green too: the ring on the hook is hers, no second pick
    ps = people({"favourite colour": "Green.", "marry": "No."}, {"favourite colour": "Green.", "marry": "Yes!"})
    bb, robot, services, _ = _story(world_objects(), ps=ps)
    bb_out, _ = _run_tree(bb, robot, services, max_ticks=16000)
    assert bb_out.get(keys.OUTCOME) == ("success", "bella said yes")
    assert "rehang" not in _kinds(bb_out) and robot.arm.hung == 0 and robot.arm.dropped == 0
    assert sum("ring on the hook" in e for _, e in bb_out.get(keys.EVENTS)) == 1


def test_after_a_miss_every_pick_pose_reaches_the_deeper_point_of_the_search():
    # fresh seed 809: the first pick found no ring; the search's next point lies 2 cm deeper, and
    # the pick poses kept were those that reach the ring's centre, some at the edge of reach: 8
    # picks "out of reach: 0.38 m right" in a row, the search never went on
    from behaviours.arm import TIP_REACH, ArmParams, right_offset
    from mission.tree import init_blackboard

    bb, robot, services, _ = _story(world_objects())
    init_blackboard()
    w = py_trees.blackboard.Client(name="test")
    for k in keys.ALL:
        w.register_key(key=k, access=py_trees.common.Access.WRITE)
    ring = next(o for o in world_objects() if o.type == "ring" and o.colour == "green")
    w.set(keys.RINGS, [ring])
    w.set(keys.WOMAN, "anna")
    w.set(keys.FAVOURITE, {"anna": "green"})
    w.set(keys.POSE, (1.0, 1.2, 0.0))
    lo, hi = robot.arm.limits()["arm_extend"]
    past = ArmParams().ring_past
    for misses in range(len(arm_jobs.PICK_SEARCH)):
        w.set(keys.ATTEMPTS, {f"{beliefs.PICK_JOB}|green": {"misses": misses}})
        target, _ = arm_jobs.pick_target(w, services)
        poses = arm_jobs.ring_goal(w, services)
        assert poses, misses
        for pose in poses:
            right, fwd = right_offset(pose, target)
            ext = right + past - TIP_REACH  # PickRing's rule (behaviours/arm.py _through_ring)
            assert lo <= ext <= hi + past / 2 and abs(fwd) <= 0.03, (misses, pose, right, fwd)
