"""The blackboard means something: each key has few declared writers, and the story, run against
fakes with py_trees' activity stream on, writes only through ``set()`` and only by clients that
declared write access (never an in-place change behind the stream's back)."""

from __future__ import annotations

import collections
import pickle

import py_trees

from behaviours import keys
from behaviours.events import JOURNAL
from mission.testing import FakeRobot, FakeTracker, fresh_blackboard, services_for
from mission.tree import create_root
from test_story_tree import GALLERY, people, world_objects

Activity = py_trees.blackboard.ActivityType


def write_declarations(root):
    """key -> the names of the tree's nodes whose clients declare write access to it (a port's
    key where it is remapped to: its storage on the blackboard)."""
    out = collections.defaultdict(list)
    for n in root.iterate():
        for c in getattr(n, "blackboards", []):
            for k in c.write:
                out[c.remappings.get(k, k)].append(n.name)
    return out


def test_few_declared_writers_per_key_and_one_for_the_pose():
    w = write_declarations(create_root())
    total = sum(len(v) for v in w.values())
    assert total / len(keys.ALL) <= 3.0, f"{total} write declarations for {len(keys.ALL)} keys"
    assert len(w[keys.POSE]) <= 2 and w[keys.POSE] == ["Pose from scans"]
    assert keys.EVENTS not in w and keys.RECOVERIES not in w  # the logs: the journal, outside the tree


def test_every_write_of_a_story_run_is_a_set_by_a_declared_writer():
    bb = fresh_blackboard()
    robot = FakeRobot(pose=(1.0, 1.2, 0.0), gallery=GALLERY,
                      people=people({"favourite colour": "Green.", "marry": "No, I don't know him well enough."},
                                    {"favourite colour": "Blue.", "marry": "I know it's sudden, but yes."}))
    robot.arm.hook_height = 0.38
    services = services_for(robot, tracker=FakeTracker(world_objects()))
    root = create_root(time_budget=900.0)
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(timeout=15, robot=robot, services=services)
    declared = write_declarations(root)
    py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=100000)
    stream = py_trees.blackboard.Blackboard.activity_stream
    last_set: dict[str, bytes] = {}
    writers = collections.Counter()
    mutated = []
    for tick in range(8000):
        tree.tick()
        for item in stream.data:
            assert item.activity_type != Activity.ACCESS_DENIED.value, f"{item.client_name} denied {item.key}"
            if item.activity_type in (Activity.WRITE.value, Activity.INITIALISED.value):
                assert item.client_name == JOURNAL or item.client_name in declared[item.key], \
                    f"{item.key} written by {item.client_name}, not a declared writer"
                writers[item.key, item.client_name] += 1
                last_set[item.key] = pickle.dumps(item.current_value)
        stream.clear()
        for k, snap in last_set.items():  # unchanged since its last set(): no in-place change
            if pickle.dumps(py_trees.blackboard.Blackboard.storage[k]) != snap:
                mutated.append((tick, k))
        if bb.get(keys.OUTCOME) is not None:
            break
        robot.step(0.1)
    assert bb.get(keys.OUTCOME) == ("success", "bella said yes")
    assert not mutated, f"changed in place (not through set()): {mutated[:5]}"
    # the run wrote through many writers: the sensing, the story's decisions and the journal
    assert writers[keys.POSE, "Pose from scans"] > 100 and (keys.EVENTS, JOURNAL) in writers
    assert {k for k, _ in writers} >= {keys.WOMAN, keys.FAVOURITE, keys.APPROVED, keys.COIN, keys.RING, keys.OUTCOME,
                                       keys.REJECTED, keys.RECOVERIES}
    py_trees.blackboard.Blackboard.disable_activity_stream()


def test_mission_tree_draws_the_data_flow(capsys):
    from mission.cli import main

    assert main(["tree", "--format", "dot", "--blackboard"]) == 0
    dot = capsys.readouterr().out
    assert '"Pose from scans" -> "/robot/pose" [color=blue' in dot  # the one writer of the pose
    assert '"Pick the nearest match" -> "/story/woman" [color=blue' in dot
    assert '"Pick the nearest match" -> "/robot/pose" [color=blue' not in dot  # reads it, does not write it
    assert main(["tree", "--blackboard"]) == 0
    table = capsys.readouterr().out
    pose = next(line for line in table.splitlines() if line.startswith("/robot/pose "))
    assert pose.split()[1:4] == ["Pose", "from", "scans"]
    assert "write declarations for 36 keys" in table
