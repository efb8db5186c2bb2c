"""Node substitution (``mission.substitute``, BehaviorTree.CPP's substitution rules): rules by
name, path or type, mocks with a status after a simulated delay, mocks that write the blackboard,
registered node types; bad rules in one line; and ``--substitute FILE`` on ``mission run`` and
``mission eval``, refused in one line with exit 2 before anything runs."""

from __future__ import annotations

import json
import re

import py_trees
import pytest

from behaviours import keys
from fuzz.harness import assert_clean_error, call
from mission.substitute import (Mock, SubstitutionError, load_rules, parse_rules, register_node_type,
                                substitute)
from mission.testing import Kit, assert_statuses, fresh_blackboard
from mission.tree import create_root

S = py_trees.common.Status


def _tree():
    fresh_blackboard()
    return create_root()


def _types(root) -> dict[str, int]:
    out = {}
    for n in root.iterate():
        out[type(n).__name__] = out.get(type(n).__name__, 0) + 1
    return out


def test_a_rule_by_type_replaces_every_node_of_that_type():
    root = _tree()
    before = _types(root)
    rules = parse_rules({"rules": {"type:Approach": {"status": "SUCCESS", "delay": 2.0}}})
    root = substitute(root, rules)
    after = _types(root)
    assert "Approach" not in after and after["Mock"] == before["Approach"] >= 10
    assert after["Reposition"] == before["Reposition"]  # type: matches the class name, not its subclasses
    assert all(was == "Approach" for _, was, _ in rules.applied)
    # the mocks keep the names (and places) of the nodes they replace
    assert [n.name for n in root.iterate() if isinstance(n, Mock)][:1] == ["Go to her with the ring"]


def test_a_rule_by_name_glob_or_path():
    root = substitute(_tree(), {"rules": {"Matchmaker/Priorities/Propose/Propose/Proposal/*/Go to her with the ring":
                                          "AlwaysFailure", "Go to *": "AlwaysSuccess"}})
    by_name = {n.name: type(n).__name__ for n in root.iterate()}
    assert by_name["Go to Gargamel"] == "Success" and by_name["Go to the well"] == "Success"
    assert by_name["Go to her with the ring"] == "Failure"  # by its path, the first rule that matches


def test_the_first_matching_rule_wins_and_its_subtree_goes_with_the_node():
    root = substitute(_tree(), {"rules": {"Wander": "AlwaysFailure", "type:NextPoint": "AlwaysSuccess"}},
                      strict=False)
    assert "NextPoint" not in _types(root) and "TrackViews" not in _types(root)
    with pytest.raises(SubstitutionError, match="rules.'type:NextPoint': matches no node"):
        substitute(_tree(), {"rules": {"Wander": "AlwaysFailure", "type:NextPoint": "AlwaysSuccess"}})


def test_the_root_itself_may_be_replaced():
    root = substitute(_tree(), {"rules": {"Matchmaker": "AlwaysRunning"}})
    assert isinstance(root, py_trees.behaviours.Running) and root.name == "Matchmaker"


def test_a_child_of_a_decorator_is_replaced_in_place():
    root = substitute(_tree(), {"rules": {"Go to Gargamel": "AlwaysSuccess"}})
    node = next(n for n in root.iterate() if n.name == "Go to Gargamel")
    assert node.parent.name == "Within 90 s" and node.parent.decorated is node and node.parent.children == [node]


def test_a_mock_writes_the_blackboard_and_times_on_the_robots_clock():
    kit = Kit()
    rules = {"mocks": {"taste": {"status": "SUCCESS", "delay": 0.25, "writes": {keys.PREFS: ["long", "dark"]}}},
             "rules": {"Talk to Gargamel": "taste"}}
    tree = kit.tree(py_trees.composites.Sequence("Job", memory=True, children=[
        py_trees.behaviours.Success(name="Before"), py_trees.behaviours.Running(name="Talk to Gargamel")]), rules=rules)
    t = kit.tick_until(tree, S.SUCCESS, max_ticks=20)
    assert_statuses(t, "RRRS")  # 0.25 s at 0.1 s a tick: RUNNING at 0, 0.1, 0.2; done at 0.3
    kit.writes.assert_wrote("Talk to Gargamel", keys.PREFS, ["long", "dark"])


def test_a_registered_node_type():
    class Counted(py_trees.behaviour.Behaviour):
        made = []

        def __init__(self, name):
            super().__init__(name)
            Counted.made.append(name)

        def update(self):
            return S.SUCCESS

    register_node_type("CountedForTest", Counted)
    root = substitute(_tree(), {"rules": {"type:Look": "CountedForTest"}})
    assert Counted.made and all(type(n) is not py_trees.behaviours.Success for n in root.iterate() if n.name in Counted.made)


def test_bt_cpp_spellings_are_read(tmp_path):
    path = tmp_path / "rules.json"
    path.write_text(json.dumps({"TestNodeConfigs": {"arrive": {"return_status": "SUCCESS", "async_delay": 1500}},
                                "SubstitutionRules": {"type:Approach": "arrive"}}))
    rules = load_rules(path)
    (_, spec), = rules.rules
    assert spec.statuses == (S.SUCCESS,) and spec.delay == 1.5


BAD_RULES = {  # file text -> what the one line must name
    "rules: [1\n": "not valid YAML",
    "- 1\n": "expected a mapping with 'rules'",
    "": "an empty file",
    "rulez: {}\n": "unknown field 'rulez'",
    "mocks: {}\n": "rules: missing",
    "rules: {}\n": "rules: expected a mapping",
    "rules: {'type:Approach': nosuch}\n": "rules.'type:Approach': expected a mock",
    "mocks: {a: {status: SUCESS}}\nrules: {'type:Approach': a}\n": "mocks.a: status: expected SUCCESS, FAILURE or RUNNING",
    "mocks: {a: {delay: -1}}\nrules: {'type:Approach': a}\n": "mocks.a: delay: expected a number >= 0",
    "mocks: {a: {delay: .inf}}\nrules: {'type:Approach': a}\n": "mocks.a: delay: expected a number >= 0",
    "mocks: {a: {writes: {/no/such: 1}}}\nrules: {'type:Approach': a}\n": "is not a blackboard key",
    "mocks: {a: {writes: [1]}}\nrules: {'type:Approach': a}\n": "mocks.a: writes: expected a mapping",
    "mocks: {a: {status: SUCCESS, statuses: [FAILURE]}}\nrules: {'type:Approach': a}\n": "not both",
    "mocks: {a: {statuses: []}}\nrules: {'type:Approach': a}\n": "statuses: expected a non-empty list",
    "mocks: {a: {colour: red}}\nrules: {'type:Approach': a}\n": "unknown field 'colour'",
    "mocks: {AlwaysSuccess: {}}\nrules: {'type:Approach': AlwaysSuccess}\n": "registered node type",
    "rules: {'Nobody here*': AlwaysSuccess}\n": "rules.'Nobody here*': matches no node",
    "rules: {'type:': AlwaysSuccess}\n": "expected patterns",
    "\xff\n": "cannot read",
}


@pytest.mark.parametrize("text, says", list(BAD_RULES.items()), ids=[f"bad-{i}" for i in range(len(BAD_RULES))])
def test_bad_rules_are_one_line_naming_the_file_and_field(text, says, tmp_path):
    path = tmp_path / "rules.yaml"
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(SubstitutionError) as exc:
        substitute(_tree(), load_rules(path, known_keys=keys.ALL))
    line = str(exc.value)
    assert "\n" not in line and line.startswith(str(path)) and says in line, line


@pytest.fixture
def no_missions(monkeypatch):
    """A mission or an eval that starts fails the test: bad rules are refused before."""
    def started(*a, **k):
        raise AssertionError("a mission started")

    import mission.results
    import mission.run

    monkeypatch.setattr(mission.run, "run_mission", started)
    monkeypatch.setattr(mission.results, "run_streamed", started)


@pytest.mark.parametrize("command", [["run"], ["eval", "--seeds", "1"]], ids=["run", "eval"])
@pytest.mark.parametrize("text", list(BAD_RULES)[:8] + list(BAD_RULES)[10:11] + list(BAD_RULES)[16:],
                         ids=lambda t: repr(t)[:24])
def test_bad_rules_on_the_command_line_are_one_line_and_exit_2(command, text, tmp_path, no_missions):
    path = tmp_path / "rules.yaml"
    path.write_bytes(text.encode("latin-1"))
    rc, out, err = call([*command, "--substitute", str(path)])
    line = assert_clean_error(rc, out, err, names=("--substitute",), argv=command)
    assert str(path) in line and BAD_RULES[text] in line


@pytest.mark.parametrize("command", [["run"], ["eval", "--seeds", "1"]], ids=["run", "eval"])
def test_a_rules_file_that_is_not_there_or_a_directory(command, tmp_path, no_missions):
    for path in (tmp_path / "nope.yaml", tmp_path):
        rc, out, err = call([*command, "--substitute", str(path)])
        assert "cannot read" in assert_clean_error(rc, out, err, names=("--substitute",))


def test_eval_refuses_substitution_with_the_matrix(tmp_path, no_missions):
    path = tmp_path / "rules.yaml"
    path.write_text("rules: {'type:Approach': AlwaysSuccess}\n")
    rc, out, err = call(["eval", "--seeds", "1", "--matrix", "--substitute", str(path)])
    assert "not with --matrix" in assert_clean_error(rc, out, err, names=("--substitute",))


def test_eval_jobs_carry_the_rules_and_their_digest(tmp_path):
    from mission.commands.eval import eval_jobs

    path = tmp_path / "rules.yaml"
    path.write_text("rules: {'type:Approach': AlwaysSuccess}\n")
    rules = load_rules(path)
    (job, args), = eval_jobs([3], None, "none", "none", str(tmp_path), None, substitute=rules)
    assert job["substitute"].startswith("sha256:") and json.loads(args[-1]) == rules.doc
    (plain, plain_args), = eval_jobs([3], None, "none", "none", str(tmp_path), None)
    assert "substitute" not in plain and len(plain_args) == len(args) - 3  # params, generator (None), rules


def test_mission_run_applies_the_rules_where_it_builds_the_tree(write_world, world_doc, tmp_path, capsys):
    # the time budget mocked to end the story at the first tick: a real run, in the simulator, of one tick
    rules = tmp_path / "rules.yaml"
    rules.write_text("mocks:\n  over: {status: SUCCESS, writes: {/story/outcome: [failure, ended by a mock]}}\n"
                     "rules:\n  Time budget: over\n")
    world = write_world(world_doc)
    from mission.cli import main

    rc = main(["run", "--world", str(world), "--substitute", str(rules), "--json", "--no-record"])
    report = json.loads(capsys.readouterr().out)
    assert rc == 1 and report["robot_outcome"] == ["failure", "ended by a mock"]
    assert report["substituted"] == [["Matchmaker/Priorities/Time budget", "TimeBudget", "Time budget"]]
    assert report["sim_time_s"] < 1.0
    from rich.console import Console

    from mission.commands.run import _summary

    console = Console(record=True, width=160)
    _summary(report, console)
    assert re.search(r"substituted +1 nodes \(TimeBudget\) by --substitute", console.export_text())


def test_mission_eval_applies_the_rules_in_each_missions_process(write_world, world_doc, tmp_path, capsys):
    rules = tmp_path / "rules.json"
    rules.write_text(json.dumps({"mocks": {"over": {"writes": {keys.OUTCOME: ["failure", "ended by a mock"]}}},
                                 "rules": {"Time budget": "over"}}))
    world = write_world(world_doc)
    from mission.cli import main

    out = tmp_path / "eval.json"
    rc = main(["eval", "--worlds", str(world), "--seeds", "0,1", "--jobs", "1", "--substitute", str(rules),
               "-o", str(out), "--no-recordings", "--json"])
    capsys.readouterr()
    reports = json.loads(out.read_text())["reports"]
    assert rc == 1 and [r["robot_outcome"] for r in reports] == [["failure", "ended by a mock"]] * 2
    assert all(r["substituted"] == [["Matchmaker/Priorities/Time budget", "TimeBudget", "Time budget"]] for r in reports)
