"""BT.CPP v4's control nodes (``story.btcpp``) on py_trees' parser: each semantic with scripted
children, built from XML by ``story.treefile.load``."""

from __future__ import annotations

import py_trees
import pytest
from py_trees.ports import PortsMixin

from story import btcpp, treefile

S, F, R = py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE, py_trees.common.Status.RUNNING
CODE = {"S": S, "F": F, "R": R}


class Scripted(PortsMixin, py_trees.behaviour.Behaviour):
    """A leaf that returns its script's statuses in turn (the last one forever), counting its ticks
    and its halts."""

    INPUT_PORTS: dict = {}
    OUTPUT_PORTS: dict = {}

    def __init__(self, name: str = "Scripted", script: str = "S", *, behaviour_class_name=None):
        super().__init__(name=name, behaviour_class_name=behaviour_class_name)
        self.script = [CODE[c] for c in script]
        self.ticks = 0
        self.halts = 0

    def update(self):
        status = self.script[min(self.ticks, len(self.script) - 1)]
        self.ticks += 1
        return status

    def terminate(self, new_status):
        if new_status == py_trees.common.Status.INVALID and self.status == R:
            self.halts += 1


REGISTRY = {**btcpp.CONTROL_NODES, "Scripted": Scripted}


def build(tmp_path, body: str):
    f = tmp_path / "t.xml"
    f.write_text(f'<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T">{body}'
                 '</BehaviorTree></root>')
    root = treefile.load(f, REGISTRY)
    nodes = {n.name: n for n in root.iterate()}
    return root, nodes


def tick(root, n: int = 1):
    out = []
    for _ in range(n):
        root.tick_once()
        out.append(root.status)
    return out


def test_reactive_sequence_restarts_from_the_first_child_every_tick(tmp_path):
    root, n = build(tmp_path, '<ReactiveSequence name="q"><Scripted name="a" script="S"/>'
                              '<Scripted name="b" script="RRS"/></ReactiveSequence>')
    assert tick(root, 3) == [R, R, S]
    assert n["a"].ticks == 3 and n["b"].ticks == 3
    assert isinstance(root, py_trees.composites.Sequence) and not root.memory


def test_reactive_sequence_halts_the_running_child_when_an_earlier_one_fails(tmp_path):
    root, n = build(tmp_path, '<ReactiveSequence name="q"><Scripted name="a" script="SF"/>'
                              '<Scripted name="b" script="R"/></ReactiveSequence>')
    assert tick(root, 2) == [R, F]
    assert n["b"].halts == 1 and n["b"].ticks == 1


def test_sequence_resumes_the_running_child_and_starts_over_after_a_failure(tmp_path):
    root, n = build(tmp_path, '<Sequence name="q"><Scripted name="a" script="S"/>'
                              '<Scripted name="b" script="RFS"/></Sequence>')
    assert tick(root, 3) == [R, F, S]
    assert n["a"].ticks == 2  # not on the tick it resumed b; again after b's failure
    assert n["b"].ticks == 3


def test_sequence_with_memory_resumes_at_the_child_that_failed(tmp_path):
    root, n = build(tmp_path, '<SequenceWithMemory name="q"><Scripted name="a" script="S"/>'
                              '<Scripted name="b" script="FS"/></SequenceWithMemory>')
    assert tick(root, 2) == [F, S]
    assert n["a"].ticks == 1 and n["b"].ticks == 2


def test_sequence_with_memory_starts_over_after_a_halt(tmp_path):
    root, n = build(tmp_path, '<SequenceWithMemory name="q"><Scripted name="a" script="S"/>'
                              '<Scripted name="b" script="FS"/></SequenceWithMemory>')
    assert tick(root) == [F]
    root.stop(py_trees.common.Status.INVALID)
    assert tick(root) == [S]
    assert n["a"].ticks == 2


def test_reactive_fallback_rechecks_higher_priorities_and_halts_lower_ones(tmp_path):
    root, n = build(tmp_path, '<ReactiveFallback name="q"><Scripted name="a" script="FS"/>'
                              '<Scripted name="b" script="R"/></ReactiveFallback>')
    assert tick(root, 2) == [R, S]
    assert n["a"].ticks == 2 and n["b"].ticks == 1 and n["b"].halts == 1


def test_fallback_resumes_the_running_child(tmp_path):
    root, n = build(tmp_path, '<Fallback name="q"><Scripted name="a" script="F"/>'
                              '<Scripted name="b" script="RS"/></Fallback>')
    assert tick(root, 2) == [R, S]
    assert n["a"].ticks == 1 and n["b"].ticks == 2
    assert tick(root) == [S] and n["a"].ticks == 2  # a new run starts over


def test_fallback_fails_when_every_child_fails(tmp_path):
    root, _ = build(tmp_path, '<Fallback name="q"><Scripted name="a" script="F"/><Scripted name="b" script="F"/>'
                              '</Fallback>')
    assert tick(root) == [F]


@pytest.mark.parametrize("success_count, failure_count, scripts, expected", [
    ("-1", "1", ("S", "RS", "RRS"), [R, R, S]),       # all must succeed
    ("1", "1", ("RS", "RRS", "R"), [R, S]),            # the first success is enough
    ("-1", "1", ("S", "RF", "R"), [R, F]),             # one failure ends it
    ("2", "3", ("F", "RS", "F"), [F]),                 # 2 successes out of reach after 2 failures
    ("2", "-1", ("S", "F", "RS"), [R, S]),             # failure_count -1: all three must fail
])
def test_parallel_counts_successes_and_failures(tmp_path, success_count, failure_count, scripts, expected):
    kids = "".join(f'<Scripted name="c{i}" script="{s}"/>' for i, s in enumerate(scripts))
    root, _ = build(tmp_path, f'<Parallel name="p" success_count="{success_count}" failure_count="{failure_count}">'
                              f'{kids}</Parallel>')
    assert tick(root, len(expected)) == expected


def test_parallel_does_not_tick_a_finished_child_again_and_halts_the_rest(tmp_path):
    root, n = build(tmp_path, '<Parallel name="p" success_count="2"><Scripted name="a" script="S"/>'
                              '<Scripted name="b" script="RRS"/><Scripted name="c" script="R"/></Parallel>')
    assert tick(root, 3) == [R, R, S]
    assert n["a"].ticks == 1 and n["b"].ticks == 3
    assert n["c"].halts == 1


def test_reactive_parallel_ticks_every_child_every_tick(tmp_path):
    root, n = build(tmp_path, '<ReactiveParallel name="p"><Scripted name="a" script="S"/>'
                              '<Scripted name="b" script="RRS"/></ReactiveParallel>')
    assert tick(root, 3) == [R, R, S]
    assert n["a"].ticks == 3


@pytest.mark.parametrize("tag, child, expected", [
    ("Inverter", "S", F), ("Inverter", "F", S), ("Inverter", "R", R),
    ("ForceSuccess", "F", S), ("ForceSuccess", "S", S), ("ForceSuccess", "R", R),
    ("ForceFailure", "S", F), ("ForceFailure", "F", F), ("ForceFailure", "R", R),
])
def test_status_decorators(tmp_path, tag, child, expected):
    root, _ = build(tmp_path, f'<{tag} name="d"><Scripted name="a" script="{child}"/></{tag}>')
    assert tick(root) == [expected]


def test_retry_until_successful_tries_again_within_the_tick(tmp_path):
    root, n = build(tmp_path, '<RetryUntilSuccessful name="r" num_attempts="3"><Scripted name="a" script="FFS"/>'
                              '</RetryUntilSuccessful>')
    assert tick(root) == [S] and n["a"].ticks == 3


def test_retry_until_successful_fails_after_its_attempts(tmp_path):
    root, n = build(tmp_path, '<RetryUntilSuccessful name="r" num_attempts="2"><Scripted name="a" script="F"/>'
                              '</RetryUntilSuccessful>')
    assert tick(root) == [F] and n["a"].ticks == 2


def test_retry_passes_running_and_resumes(tmp_path):
    root, n = build(tmp_path, '<RetryUntilSuccessful name="r" num_attempts="2"><Scripted name="a" script="FRS"/>'
                              '</RetryUntilSuccessful>')
    assert tick(root, 2) == [R, S] and n["a"].ticks == 3


def test_repeat_runs_the_child_num_cycles_times(tmp_path):
    root, n = build(tmp_path, '<Repeat name="r" num_cycles="3"><Scripted name="a" script="S"/></Repeat>')
    assert tick(root) == [S] and n["a"].ticks == 3


def test_repeat_stops_at_a_failure(tmp_path):
    root, n = build(tmp_path, '<Repeat name="r" num_cycles="5"><Scripted name="a" script="SSF"/></Repeat>')
    assert tick(root) == [F] and n["a"].ticks == 3


def test_leaves():
    assert btcpp.AlwaysSuccess().update() == S and btcpp.AlwaysFailure().update() == F


def test_names_are_the_files_and_unnamed_nodes_take_their_tag(tmp_path):
    root, n = build(tmp_path, '<ReactiveSequence name="top"><Inverter><Scripted script="F"/></Inverter>'
                              '<Sequence name="inner"><Scripted name="leaf"/></Sequence></ReactiveSequence>')
    assert [x.name for x in root.iterate()] == ["Scripted", "Inverter", "leaf", "inner", "top"]


def test_the_same_semantics_built_in_python():
    """Without the parser (no setup_ports) a control node reads its ports' declared defaults."""
    a, b = Scripted("a", "S"), Scripted("b", "RS")
    p = btcpp.Parallel("p", children=[a, b])
    root = py_trees.trees.BehaviourTree(p)
    root.tick()
    assert p.status == R
    root.tick()
    assert p.status == S and a.ticks == 1
