"""The node library (``story.nodes``): every node type registered, described and categorised; the
story's conditions and actions read and write only through their declared ports (random story
states, hypothesis), and a port bound to another key in a file reads that key."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from behaviours import keys
from mission.testing import FakeRobot, Obj, fresh_blackboard
from robot_api.messages import GalleryEntry
from story import nodes, treefile
from story.library import Expanded, StoryAction, StoryCondition, StoryNode, port_name

S, F = py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE
FACE = np.zeros((5, 5), dtype=np.uint8)
GALLERY = (GalleryEntry("gargamel", FACE, "gargamel"), GalleryEntry("anna", FACE, "woman", "long", "dark"),
           GalleryEntry("bella", FACE, "woman", "short", "bright"))
LIB = nodes.library()
STORY = [c for c in nodes.STORY_NODES.values() if issubclass(c, StoryNode)]


def test_every_node_type_has_a_category_and_a_description():
    assert len(LIB) >= 45
    for tag, cls in LIB.items():
        assert cls.KIND in ("Action", "Condition", "Control", "Decorator"), tag
        assert cls.DESCRIPTION and "\n" not in cls.DESCRIPTION, tag
        for info in {**cls.input_ports(), **cls.output_ports()}.values():
            assert info.description, tag


def test_a_story_nodes_ports_are_its_keys_and_each_is_bound_to_its_key():
    fresh_blackboard()
    for cls in STORY:
        node = cls.create()
        assert set(cls.PORT_OF) == set(cls.READS) | set(cls.WRITES), cls.__name__
        for key, port in cls.PORT_OF.items():
            assert port == port_name(key)
            abs_port = node.blackboard_client.absolute_name(port)
            assert node.blackboard_client.remappings[abs_port] == key
        for key in cls.WRITES:
            assert port_name(key) in cls.output_ports()


def test_the_port_names():
    assert port_name(keys.WOMAN) == "woman" and port_name(keys.EXPLORE_INDEX) == "explore_index"
    assert port_name(keys.POSE) == "pose"


def test_an_undeclared_key_is_an_error():
    fresh_blackboard()
    node = nodes.MissionOver.create()
    with pytest.raises(KeyError, match="does not declare"):
        node.bb.get(keys.WOMAN)
    with pytest.raises(KeyError, match="does not declare"):
        node.bb.set(keys.OUTCOME, ("success", "x"))


# ------------------------------------------------------------------ random story states

COLOURS = ("red", "green", "blue")
NAMES = ("anna", "bella")


def _objs(kind, colours, base):
    return [Obj(base + i, kind, (0.5 * i, 1.0, 0.3), (0.5 * i, 0.5, 0.0), colour=c) for i, c in enumerate(colours)]


maybe_name = st.sampled_from((None, *NAMES))
maybe_colour = st.sampled_from((None, *COLOURS))
STATES = st.fixed_dictionaries({
    keys.WOMAN: maybe_name,
    keys.APPROVED: maybe_name,
    keys.FAVOURITE: st.dictionaries(st.sampled_from(NAMES), st.sampled_from(COLOURS)),
    keys.REJECTED: st.dictionaries(st.sampled_from(NAMES), st.sampled_from(
        ("she refused", "no ring of colour red in the arena", "no well of colour blue in the arena",
         "gargamel does not like her"))),
    keys.PREFS: st.sampled_from((None, ("long", None), ("long", "dark"), ("short", "bright"))),
    keys.GARGAMEL: st.sampled_from((None, "gargamel")),
    keys.RING: maybe_colour,
    keys.COIN: maybe_colour,
    keys.COINED: st.lists(st.sampled_from(COLOURS), max_size=2),
    keys.RINGS: st.lists(st.sampled_from(COLOURS), max_size=3).map(lambda cs: _objs("ring", cs, 100)),
    keys.CYLINDERS: st.lists(st.sampled_from(COLOURS), max_size=3).map(lambda cs: _objs("cylinder", cs, 200)),
    keys.DROPPED: st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), max_size=2),
    keys.EXPLORED: st.booleans(),
    keys.EXPLORE_PASS: st.sampled_from((1, 2)),
    keys.LOCALIZED: st.booleans(),
    keys.OUTCOME: st.sampled_from((None, ("success", "x"))),
    keys.RING_HOME: st.sampled_from((None, ("red", (0.0, 1.0, 0.3), None), ("green", (0.5, 1.0, 0.3), None))),
    keys.CHECKED: st.sets(st.integers(1, 4), max_size=2),
    keys.SIGHTINGS: st.lists(st.integers(1, 4), max_size=2, unique=True).map(
        lambda ids: [Obj(i, "face", (1.0, 1.0 * i, 0.3)) for i in ids]),
    keys.FACES: st.lists(st.sampled_from(("gargamel", "anna", "bella", "unknown")), max_size=3).map(
        lambda who: [Obj(10 + i, "face", (1.0 + i, 2.0, 0.3), (1.0 + i, 1.5, math.pi / 2), identity=w)
                     for i, w in enumerate(who)]),
    keys.ATTEMPTS: st.sampled_from(({}, {"Pick the ring|red": {
        "failures": 3, "total": 3, "reasons": ["no ring on the hook"], "rounds": 1, "aside": True, "aside_since": 0.0,
        "signature": [0, 0, 0, 0, False, None], "not_before": 0.0, "misses": 3, "relooked": -1,
        "where": ((0.0, 1.0, 0.3), None)}})),
    keys.RECOVERIES: st.sampled_from(((), ((1.0, "ring_lost", "the red ring fell"),))),
})


#: the condition an action runs under in the matchmaker (it may assume it)
GUARD = {nodes.ChooseWoman: nodes.TasteKnownNobodyChosen, nodes.NextCandidate: nodes.CannotCourtHer,
         nodes.BackInTheStory: nodes.MissingFoundAgain, nodes.GiveUpLocalizing: nodes.NotLocalized}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(STATES)
def test_conditions_and_actions_read_and_write_only_their_ports(state):
    for cls in STORY:
        if cls.STEP:  # a step of a job's action: the whole stories run them (tests/mission/test_story_*.py)
            continue
        bb = fresh_blackboard()
        bb.set(keys.POSE, (0.0, 0.0, 0.0))
        for k, v in state.items():
            bb.set(k, v)
        if cls in GUARD:
            guard = GUARD[cls].create()
            guard.tick_once()
            if guard.status != S:
                continue
        node = cls.create()
        if issubclass(cls, StoryAction):
            robot = FakeRobot(pose=(0.0, 0.0, 0.0), gallery=GALLERY)
            node.setup(robot=robot)
        node.tick_once()  # an undeclared key raises KeyError
        assert node.status in (S, F), cls.__name__


def test_a_port_bound_to_another_key_in_a_file_reads_that_key(tmp_path):
    f = tmp_path / "m.xml"
    f.write_text('<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">'
                 '<ReactiveSequence name="q"><NotLocalized name="other" localized="{elsewhere}"/>'
                 '<NotLocalized name="own"/></ReactiveSequence></BehaviorTree></root>')
    bb = fresh_blackboard()
    root = treefile.load(f, LIB)
    other, own = root.children
    writer = py_trees.blackboard.Client(name="w")
    writer.register_key(key="/elsewhere", access=py_trees.common.Access.WRITE)
    writer.set("/elsewhere", True)
    bb.set(keys.LOCALIZED, False)
    other.tick_once()
    own.tick_once()
    assert other.status == F and own.status == S


def test_a_literal_port_value_from_the_file(tmp_path):
    f = tmp_path / "m.xml"
    f.write_text('<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">'
                 '<TimeBudget name="b" budget="12.5"/></BehaviorTree></root>')
    fresh_blackboard()
    node = treefile.load(f, LIB)
    robot = FakeRobot(pose=(0.0, 0.0, 0.0), gallery=GALLERY)
    node.setup(robot=robot)
    node.tick_once()
    assert node.budget == 12.5 and node.status == F


def test_the_matchmaker_file_uses_every_story_node_type_and_expands_the_python_ones():
    """Every node type of the story is in the matchmaker: in its file, or (a job's step) in the
    subtrees its Python-built nodes expand to."""
    import xml.etree.ElementTree as ET

    from mission.tree import create_root, mission_file

    fresh_blackboard()
    root = create_root()
    kinds = {type(n) for n in root.iterate()}
    assert not any(issubclass(k, Expanded) for k in kinds)  # each stand-in replaced by its subtree
    in_file = {el.tag for el in ET.parse(mission_file()).getroot().iter()} & set(nodes.STORY_NODES)
    steps = {t for t, c in nodes.STORY_NODES.items() if getattr(c, "STEP", False)}
    assert in_file == set(nodes.STORY_NODES) - steps
    assert steps == {k.__name__ for k in kinds if getattr(k, "STEP", False)} and len(steps) == 8


def test_conditions_are_conditions():
    for cls in STORY:
        assert (cls.KIND == "Condition") == issubclass(cls, StoryCondition), cls.__name__
