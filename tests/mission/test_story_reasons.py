"""A reason that says what is true: when no woman can be courted the mission's reason names each
woman's case, also when the time budget runs out during the second search."""

from __future__ import annotations

import py_trees

from behaviours import keys
from mission.testing import FakeRobot, FakeTracker, fresh_blackboard, services_for
from story import people as story
from mission.fault_matrix import reason_head
from mission.tree import TimeBudget, create_root
from test_story_tree import GALLERY, face, people, world_objects


def _bb(rejected: dict, favourite: dict, *, tour: int = 2, explored: bool = True):
    bb = fresh_blackboard()
    bb.set(keys.FACES, [face(1, "gargamel", 1.5, 3.9, 0, -1)])
    bb.set(keys.GARGAMEL, "gargamel")
    bb.set(keys.PREFS, ("long", "dark"))
    bb.set(keys.REJECTED, dict(rejected))
    bb.set(keys.FAVOURITE, dict(favourite))
    bb.set(keys.EXPLORE_PASS, tour)
    bb.set(keys.EXPLORED, explored)
    return bb


def test_a_refusal_and_a_missing_ring_are_both_named():
    bb = _bb({"ana": "she refused", "dora": "no ring of colour yellow in the arena"}, {"ana": "red", "dora": "yellow"})
    reason = story.give_up_reason(bb, None)
    assert reason == "no willing woman (ana refused; dora: no yellow ring after two tours)"
    assert reason_head(reason) == "no willing woman"


def test_never_only_the_first_kind_of_case():
    # before: the first kind found named alone ('no ring of colour blue in the arena')
    bb = _bb({"bella": "no ring of colour blue in the arena", "cora": "gargamel does not like her",
              "dora": "no well of colour white in the arena"}, {"bella": "blue", "cora": "red", "dora": "white"})
    assert story.give_up_reason(bb, None) == ("no woman can be courted (bella: no blue ring after two tours; "
                                              "gargamel does not like cora; dora: no white well after two tours)")
    bb = _bb({"ana": "could not propose (tried 9 times in 3 rounds: no answer after 4 asks x9)",
              "dora": "no ring of colour yellow in the arena"}, {"ana": "red", "dora": "yellow"})
    assert story.give_up_reason(bb, None) == (
        "could not court any woman (ana: could not propose (tried 9 times in 3 rounds: no answer after 4 asks x9); "
        "dora: no yellow ring after two tours)")


def test_one_kind_of_case_keeps_its_headline_with_each_case():
    bb = _bb({"anna": "she refused", "bella": "she refused"}, {"anna": "green", "bella": "blue"})
    assert story.give_up_reason(bb, None) == "no willing woman (anna refused; bella refused)"
    bb = _bb({"anna": "gargamel does not like her", "bella": "gargamel does not like her"}, {})
    assert story.give_up_reason(bb, None) == ("gargamel approves of no woman "
                                              "(gargamel does not like anna; gargamel does not like bella)")
    bb = _bb({"dora": "no ring of colour yellow in the arena"}, {"dora": "yellow"})
    assert story.give_up_reason(bb, None) == "no ring of colour yellow in the arena (dora: no yellow ring after two tours)"
    bb = _bb({}, {})
    assert story.give_up_reason(bb, None) == "no matching woman found"


def test_the_budget_running_out_during_the_second_search_says_what_it_searched_for():
    bb = _bb({"ana": "she refused", "dora": "no ring of colour yellow in the arena"}, {"ana": "red", "dora": "yellow"},
             explored=False)
    reason = story.budget_reason(bb)
    assert reason == "time budget exceeded (during the second search for dora's yellow ring; ana refused)"
    assert reason_head(reason) == "time budget exceeded"
    # courting someone on the second tour: what it was at, each woman's case among it
    bb.set(keys.WOMAN, "eva")
    reason = story.budget_reason(bb)
    assert reason.startswith("time budget exceeded (courting eva; ") and \
        "out: ana refused; dora: no yellow ring yet (searched for on the second tour)" in reason


def test_in_the_tree_the_budget_ends_the_second_search_with_each_womans_case():
    # anna (green) refuses; bella wants yellow, and no yellow ring hangs anywhere: both are out by
    # the end of the first tour; the budget runs out while the second tour searches for the ring
    ps = people({"favourite colour": "Green.", "marry": "No, never."}, {"favourite colour": "Yellow.", "marry": "Yes!"})
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(1.0, 1.2, 0.0), gallery=GALLERY, people=ps)
    robot.arm.hook_height = 0.38
    services = services_for(robot, tracker=FakeTracker(world_objects()))
    root = create_root(time_budget=900.0)
    budget = next(n for n in root.iterate() if isinstance(n, TimeBudget))
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(timeout=15, robot=robot, services=services)
    cut = []
    for _ in range(20000):
        tree.tick()
        if bb.get(keys.EXPLORE_PASS) == 2 and bb.get(keys.EXPLORE_INDEX) >= 1 and not cut:
            budget.budget = robot.t - budget._t0 + 1.0  # the budget runs out a second later
            cut.append(robot.t)
        if bb.get(keys.OUTCOME) is not None:
            break
        robot.step(0.1)
    assert cut and bb.get(keys.REJECTED) == {"anna": "she refused", "bella": "no ring of colour yellow in the arena"}
    assert bb.get(keys.OUTCOME) == ("failure", "time budget exceeded (during the second search for bella's yellow ring; "
                                               "anna refused)")


def test_in_the_tree_after_two_tours_the_reason_names_each_woman():
    ps = people({"favourite colour": "Green.", "marry": "No, never."}, {"favourite colour": "Yellow.", "marry": "Yes!"})
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(1.0, 1.2, 0.0), gallery=GALLERY, people=ps)
    robot.arm.hook_height = 0.38
    services = services_for(robot, tracker=FakeTracker(world_objects()))
    tree = py_trees.trees.BehaviourTree(create_root(time_budget=900.0))
    tree.setup(timeout=15, robot=robot, services=services)
    for _ in range(20000):
        tree.tick()
        if bb.get(keys.OUTCOME) is not None:
            break
        robot.step(0.1)
    assert sum("exploring the arena again" in e for _, e in bb.get(keys.EVENTS)) == 1
    assert bb.get(keys.OUTCOME) == ("failure", "no willing woman (anna refused; bella: no yellow ring after two tours)")
