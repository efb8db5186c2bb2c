"""Every behaviour and node type of the library, one unit test each, through the test kit
(``mission.testing``: the ``kit`` fixture, ``tick_until``, the statuses tick by tick, the
blackboard's writes by writer), with no simulator: ``tests/test_testkit.py`` runs this file in a
fresh interpreter and checks that neither pybullet nor ``sim`` was imported.

``test_every_behaviour_class_has_a_unit_test_here`` keeps it complete: a new behaviour class in
``behaviours/`` (or a node type in ``mission/``) without a test named after it here fails it.
"""

from __future__ import annotations

import importlib
import inspect
import math
import pkgutil
import re
from pathlib import Path

import numpy as np
import py_trees
import pytest

from behaviours import keys
from behaviours.arm import ArmParams, DropRing, HangRing, HookWatch, PickRing, StowArm, TossCoin
from behaviours.budget import SimBudget
from behaviours.converse import Converse, Place, Reposition
from behaviours.greet import Ask, Say, Show
from behaviours.language import parse_colour
from behaviours.localize import Localize, LocalizeParams
from behaviours.motion import Approach, Look
from behaviours.nodes import Attempts
from behaviours.recovery import counts
from behaviours.sense import ObjectsFromRgbd, PoseFromScans, Sense
from behaviours.wander import AdvancePoint, NextPoint, SkipPoint, TrackViews, ViewLog
from mission.substitute import Mock, MockSpec
from mission.testing import (FakeRobot, FakeTracker, Kit, Obj, Person, assert_statuses, tick_until)
from story.nodes import TimeBudget, WhoIsWho, library
from story import treefile
from navigation.exploration import ExplorationPoint, Tour
from robot_api.messages import GalleryEntry, Odometry

S = py_trees.common.Status
FACE = np.zeros((25, 25), dtype=np.uint8)


def kit_at(pose, **kw) -> Kit:
    return Kit(FakeRobot(pose=pose, **kw))


# ------------------------------------------------------------------ the arm


def test_toss_coin_releases_one_coin_over_the_well():
    kit = kit_at((2.0, 2.0, 0.0))  # the well 0.36 m to the right
    node = kit.setup(TossCoin("Toss", lambda bb: (2.0, 1.64)))
    t = kit.tick_until(node, max_ticks=300)
    assert t.status == S.SUCCESS and set(t.letters[:-1]) == {"R"}
    assert kit.robot.arm.coins == 2 and kit.robot.arm.pos["arm_extend"] == 0.0


def test_pick_ring_succeeds_only_with_a_ring_on_the_hook():
    kit = kit_at((2.0, 0.52, 0.0))
    kit.robot.arm.hook_height = 0.38  # the tine lifted through the ring's hole takes it
    node = kit.setup(PickRing("Pick", lambda bb: (2.0, 0.18, 0.40)))
    assert kit.tick_until(node, max_ticks=400).status == S.SUCCESS and kit.robot.arm.load > 0.2
    kit.robot.arm.hook_height, kit.robot.arm.load = None, 0.0  # nothing hangs there
    t = kit.tick_until(node, max_ticks=400)
    assert t.status == S.FAILURE and "no ring on the hook" in node.feedback_message


def test_stow_arm_retracts_then_lowers_higher_with_a_ring():
    kit = kit_at((2.0, 2.0, 0.0))
    kit.robot.arm.pos.update(arm_lift=0.5, arm_extend=0.2)
    node = kit.setup(StowArm("Stow"))
    assert kit.tick_until(node, max_ticks=200).status == S.SUCCESS
    assert kit.robot.arm.commands[:2] == [(None, 0.0), (ArmParams().stow_lift, None)]
    kit.robot.arm.hold()  # a ring on the hook: it must hang clear of the base
    assert kit.tick_until(node, max_ticks=200).status == S.SUCCESS
    assert kit.robot.arm.pos["arm_lift"] == pytest.approx(ArmParams().stow_lift_loaded)


def test_drop_ring_lets_it_go_and_says_it_is_releasing_meanwhile():
    kit = kit_at((2.0, 2.0, 0.0))
    kit.robot.arm.hold()
    node = kit.setup(DropRing("Drop"))
    t = kit.tick_until(node, max_ticks=400)
    assert t.status == S.SUCCESS and kit.robot.arm.dropped == 1 and kit.robot.arm.load == 0.0
    assert [w.value for w in kit.writes.by("Drop") if w.key == keys.RELEASING] == [True, False]


def test_hang_ring_puts_it_back_on_its_peg():
    kit = kit_at((2.0, 0.52, 0.0))
    kit.robot.arm.hook_height = 0.38
    kit.robot.arm.hold()
    kit.robot.arm.pos["arm_lift"] = 0.46
    node = kit.setup(HangRing("Hang", lambda bb: (2.0, 0.18, 0.40)))
    assert kit.tick_until(node, max_ticks=400).status == S.SUCCESS
    assert kit.robot.arm.hung == 1 and kit.robot.arm.load == 0.0
    kit.robot.arm.hold()
    kit.robot.arm.pegs = False  # a bent peg: the ring stays on the hook
    t = kit.tick_until(node, max_ticks=400)
    assert t.status == S.FAILURE and "still on the hook" in node.feedback_message


def test_hook_watch_notices_a_ring_lost_after_three_light_ticks():
    kit = kit_at((2.0, 2.0, 0.0))
    kit.bb.set(keys.RING, "green")
    node = kit.setup(HookWatch())
    t = kit.tick_until(node, S.SUCCESS, max_ticks=10)  # the hook feels nothing: the ring is gone
    assert_statuses(t, "FFS")
    kit.writes.assert_wrote("Ring still on the hook?", keys.RING, None)
    assert counts(kit.bb.get(keys.RECOVERIES)) == {"ring_lost": 1}


# ------------------------------------------------------------------ budgets, speech, conversation


def test_sim_budget_fails_a_child_running_past_it():
    kit = Kit()
    node = kit.setup(SimBudget(py_trees.behaviours.Running(name="Forever"), 2.0))
    t = kit.tick_until(node, max_ticks=100)
    assert_statuses(t, "R" * 21 + "F")  # 2 s at 0.1 s a tick, then past the budget
    assert node.feedback_message.startswith("budget of 2 s exceeded")


def test_say_speaks_at_once():
    kit = Kit()
    node = kit.setup(Say("Greet", lambda bb: f"Hello {bb.get(keys.GARGAMEL)}!", extra_keys=(keys.GARGAMEL,)))
    kit.bb.set(keys.GARGAMEL, "gargamel")
    assert_statuses(kit.tick_until(node), "S")
    assert kit.robot.said == ["Hello gargamel!"]


def test_show_fails_with_nothing_to_show():
    kit = Kit()
    node = kit.setup(Show("Show", lambda bb: None))
    assert_statuses(kit.tick_until(node), "F")
    node = kit.setup(Show("Show", lambda bb: FACE))
    assert_statuses(kit.tick_until(node), "S")
    assert kit.robot.shown == [FACE]


def test_ask_hears_the_answer_and_checks_it():
    kit = kit_at((2.0, 3.45, math.pi / 2), people=[Person("anna", (2.0, 3.9), (0.0, -1.0), {"favourite colour": "Blue."})])
    got = []
    node = kit.setup(Ask("Ask colour", "What is your favourite colour?", parse_colour,
                         lambda bb, v, text: got.append(v), check=lambda bb, v: f"Your favourite colour is {v}?"))
    t = kit.tick_until(node, max_ticks=300)
    assert t.status == S.SUCCESS and got == ["blue"] and len(kit.robot.said) == 2


def test_converse_moves_to_where_she_hears_after_silence():
    near = (2.0, 3.45, math.pi / 2)
    anna = Person("anna", (2.0, 3.9), (0.0, -1.0), {"favourite colour": "Blue."},
                  hears=lambda pose: math.hypot(pose[0] - 2.0, pose[1] - 3.9) <= 0.56)
    kit = kit_at((2.0, 3.0, math.pi / 2), people=[anna])
    got = []
    ask = Ask("Ask colour", "What is your favourite colour?", parse_colour, lambda bb, v, t: got.append(v),
              who=lambda bb: "anna")
    node = kit.setup(Converse(ask, places=lambda bb, s: [Place(near, "in front of her")]))
    t = kit.tick_until(node, max_ticks=800)
    assert t.status == S.SUCCESS and got == ["blue"]
    assert counts(kit.bb.get(keys.RECOVERIES)) == {"re_ask": 1, "reposition": 1}


def test_reposition_drives_to_a_place_as_an_approach_does():
    kit = kit_at((1.0, 1.0, 0.0))
    node = kit.setup(Reposition("Reposition", lambda bb, s: (2.0, 1.0, 0.0)))
    t = kit.tick_until(node, max_ticks=600)
    assert t.status == S.SUCCESS and math.hypot(kit.robot.pose[0] - 2.0, kit.robot.pose[1] - 1.0) <= 0.1


# ------------------------------------------------------------------ localization, motion


def test_localize_spins_until_the_spread_is_small():
    kit = Kit()
    node = kit.setup(Localize(params=LocalizeParams(omega=1.0, settle=0.3)))
    kit.bb.set(keys.POSE_SPREAD, (0.02, math.radians(1), 1.0))
    t = kit.tick_until(node, max_ticks=200)
    assert t.status == S.SUCCESS and set(t.letters[:-1]) == {"R"}
    kit.writes.assert_wrote("Localize", keys.LOCALIZED, True)


def test_approach_reaches_its_goal():
    kit = kit_at((1.0, 1.0, 0.0))
    node = kit.setup(Approach("Go", lambda bb, s: (3.0, 2.0, math.pi / 2)))
    t = kit.tick_until(node, max_ticks=800)
    assert t.status == S.SUCCESS and set(t.letters[:-1]) == {"R"}
    assert math.hypot(kit.robot.pose[0] - 3.0, kit.robot.pose[1] - 2.0) <= 0.10


def test_approach_without_a_goal_fails():
    kit = Kit()
    node = kit.setup(Approach("Go", lambda bb, s: None))
    assert kit.tick_until(node, max_ticks=50).status == S.FAILURE


def test_look_turns_to_its_heading_and_dwells():
    kit = kit_at((2.0, 2.0, 0.0))
    node = kit.setup(Look("Look", lambda bb: (math.pi / 2,), dwell=0.5))
    t = kit.tick_until(node, max_ticks=200)
    assert t.status == S.SUCCESS and abs(kit.robot.pose[2] - math.pi / 2) < 0.15


# ------------------------------------------------------------------ story nodes


def test_attempts_retries_later_then_sets_aside():
    kit = Kit()
    node = kit.setup(Attempts("Job", py_trees.behaviours.Failure(name="Always fails"), target=lambda bb: "t",
                              give_up=lambda *a: None, writes=()))
    kit.tick_until(node, lambda n: kit.bb.get(keys.ATTEMPTS).get("Job|t", {}).get("aside"), max_ticks=400)
    assert counts(kit.bb.get(keys.RECOVERIES)) == {"retry_later": 2, "set_aside": 1}


def test_who_is_who_finds_gargamel_by_role():
    kit = Kit(FakeRobot(gallery=(GalleryEntry("g2", FACE, "gargamel"), GalleryEntry("anna", FACE, "woman"))))
    node = kit.setup(WhoIsWho.create())
    assert_statuses(kit.tick_until(node, S.FAILURE), "F")  # always FAILURE: the selector goes on
    kit.writes.assert_wrote("WhoIsWho", keys.GARGAMEL, "g2")


def test_time_budget_ends_the_story_past_it(tmp_path):
    f = tmp_path / "m.xml"  # its budget from its port, as a mission file gives it
    f.write_text('<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">'
                 '<TimeBudget name="Time budget" budget="1.0"/></BehaviorTree></root>')
    kit = Kit()
    node = kit.setup(treefile.load(f, library()))
    assert isinstance(node, TimeBudget)
    t = kit.tick_until(node, S.SUCCESS, max_ticks=50)
    assert_statuses(t, "F" * 11 + "S")
    assert kit.bb.get(keys.OUTCOME)[0] == "failure" and "time budget" in kit.bb.get(keys.OUTCOME)[1]


def test_mock_runs_for_its_delay_then_writes_and_returns_its_status():
    kit = Kit()
    node = kit.setup(Mock("Go", MockSpec((S.FAILURE, S.SUCCESS), delay=0.3, writes=((keys.WOMAN, "anna"),))))
    assert_statuses(kit.tick_until(node, max_ticks=10), "RRRF")
    assert_statuses(kit.tick_until(node, max_ticks=10), "RRRS")
    assert [w.value for w in kit.writes.by("Go")] == ["anna", "anna"] and node.starts == 2


# ------------------------------------------------------------------ sensing


def test_pose_from_scans_publishes_the_localizers_estimate():
    kit = Kit(FakeRobot(pose=(1.0, 1.0, 0.0), scan_beams=90))
    node = kit.setup(PoseFromScans())
    kit.robot.cmd_vel(0.2, 0.0)
    kit.tick_until(node, lambda n: kit.robot.t >= 1.0, max_ticks=20, pose_to_blackboard=False)
    x, y, _ = kit.bb.get(keys.POSE)
    assert x == pytest.approx(kit.robot.pose[0]) and x > 1.15 and y == pytest.approx(1.0)  # exact odometry
    assert kit.services.pf.scans > 0  # the scans went to the filter
    assert {w.writer for w in kit.writes.of(keys.POSE)} == {"Pose from scans"}


def test_objects_from_rgbd_puts_the_trackers_objects_on_the_blackboard():
    ring = Obj(1, "ring", (2.0, 0.18, 0.4), colour="green")
    kit = Kit(tracker=FakeTracker(sightings=[Obj(2, "face", (1.0, 3.9, 0.3), confirmed=False)],
                                  later=[(0.5, ring)]))
    node = kit.setup(ObjectsFromRgbd())
    kit.services.odom = Odometry(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # PoseFromScans' part: a pose to pair frames with
    kit.bb.set(keys.LOCALIZED, True)
    kit.tick_until(node, lambda n: bool(kit.bb.get(keys.RINGS)), max_ticks=20)
    assert kit.bb.get(keys.RINGS) == [ring] and [o.id for o in kit.bb.get(keys.SIGHTINGS)] == [2]
    assert kit.robot.t == pytest.approx(0.5)  # the ring came when the tracker's script said


def test_sense_runs_pose_then_objects():
    kit = Kit(tracker=FakeTracker([Obj(1, "cylinder", (2.0, 2.0, 0.2), colour="red")]))
    node = kit.setup(Sense())
    t = kit.tick_until(node, S.SUCCESS, watch=["Pose from scans", "Objects from RGB-D"])
    assert t.of("Pose from scans") == [S.SUCCESS] and t.of("Objects from RGB-D") == [S.SUCCESS]


# ------------------------------------------------------------------ exploration


def _tour(*xy):
    pts = tuple(ExplorationPoint(x, y, (0.0,), covers=1) for x, y in xy)
    return Tour(points=pts, wall_cells=len(pts), covered=len(pts), length=0.0)


def test_track_views_logs_where_the_robot_stood():
    kit = Kit()
    log = ViewLog()
    node = kit.setup(TrackViews(log=log))
    kit.bb.set(keys.LOCALIZED, True)
    frames = node.services.stand_frames  # the pairs ObjectsFromRgbd had, standing

    def camera(i):  # one pair before each tick, at the standing pose
        frames.append(tuple(kit.robot.pose))

    kit.tick_until(node, lambda n: False, max_ticks=2, before_tick=camera, check=False)
    assert len(frames) == 2 and len(log.array()) == 0  # a look counts from its third pair
    kit.tick_until(node, lambda n: False, max_ticks=4, before_tick=camera, check=False)
    assert len(log.array()) == 1  # standing still: one view, not one per pair


def test_next_point_succeeds_while_points_are_left_then_sets_explored():
    kit = Kit()
    node = kit.setup(NextPoint())
    kit.bb.set(keys.EXPLORE_TOUR, _tour((2.0, 2.0)))
    assert_statuses(kit.tick_until(node, S.SUCCESS), "S")
    kit.bb.set(keys.EXPLORE_INDEX, 1)
    assert_statuses(kit.tick_until(node, S.FAILURE, max_ticks=5), "RF")
    kit.writes.assert_wrote("Next point?", keys.EXPLORED, True)


def test_advance_point_moves_on():
    kit = Kit()
    node = kit.setup(AdvancePoint())
    assert_statuses(kit.tick_until(node), "S")
    kit.writes.assert_wrote("Point done", keys.EXPLORE_INDEX, 1)


def test_skip_point_puts_it_at_the_end_once():
    kit = Kit()
    node = kit.setup(SkipPoint())
    kit.bb.set(keys.EXPLORE_TOUR, _tour((2.0, 2.0), (3.0, 2.0)))
    assert_statuses(kit.tick_until(node), "S")
    assert [(p.x, p.y) for p in kit.bb.get(keys.EXPLORE_TOUR).points] == [(2.0, 2.0), (3.0, 2.0), (2.0, 2.0)]
    kit.bb.set(keys.EXPLORE_INDEX, 2)
    assert_statuses(kit.tick_until(node), "S")  # skipped again: left
    assert len(kit.bb.get(keys.EXPLORE_TOUR).points) == 3
    assert counts(kit.bb.get(keys.RECOVERIES)) == {"retry_later": 1}


# ------------------------------------------------------------------ completeness


ROOT = Path(__file__).resolve().parents[2]


def node_types() -> list[str]:
    """Every concrete behaviour class defined in behaviours/ and the node types of mission/ (the
    substitution's Mock); the story's (story/) are tested through their ports in tests/story."""
    out = []
    mods = [importlib.import_module(i.name) for i in pkgutil.walk_packages(
        importlib.import_module("behaviours").__path__, "behaviours.")]
    # the story's node library has its own tests through its ports (tests/story/test_nodes.py);
    # of it, the mission's frame is here
    mods += [importlib.import_module(m) for m in ("mission.tree", "mission.substitute")]
    for m in mods:
        for name, c in inspect.getmembers(m, inspect.isclass):
            if issubclass(c, py_trees.behaviour.Behaviour) and c.__module__ == m.__name__ and not name.startswith("_"):
                out.append(name)
    return sorted(set(out))


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name.replace("RGBD", "Rgbd")).lower()


def test_every_behaviour_class_has_a_unit_test_here():
    tests = [n for n in globals() if n.startswith("test_")]
    missing = [c for c in node_types() if not any(t.startswith("test_" + _snake(c)) for t in tests)]
    assert not missing, f"behaviour classes without a unit test in this file: {missing}"
    assert len(node_types()) >= 24  # the discovery finds them (Guard and Decide went into story/ as named node types)
