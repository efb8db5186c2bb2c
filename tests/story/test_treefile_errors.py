"""Bad mission files: each is one line naming the file, the line and what was expected, before
anything is built (``story.treefile``); hand-made cases and a hypothesis fuzz."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st
from py_trees.ports import PortInformation

from story import btcpp, treefile
from story.btcpp import _Leaf

HEAD = '<root BTCPP_format="4" main_tree_to_execute="Main">'


class Needs(_Leaf):
    """A leaf with a required int port, an optional str port and an output port."""
    DESCRIPTION = "test leaf"
    INPUT_PORTS = {"count": PortInformation(int, description="how many"),
                   "label": PortInformation(str, required=False, default_value="x")}
    OUTPUT_PORTS = {"out": PortInformation(int, required=False)}
    STATUS = btcpp.Status.SUCCESS

    def __init__(self, name: str = "Needs", *, behaviour_class_name=None):
        super().__init__(name=name, behaviour_class_name=behaviour_class_name)


REGISTRY = {**btcpp.CONTROL_NODES, "Needs": Needs}

GOOD = HEAD + """
  <BehaviorTree ID="Main">
    <ReactiveSequence name="top">
      <Needs name="n" count="3" out="{k}"/>
      <SubTree ID="Sub" name="s"/>
    </ReactiveSequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Inverter><AlwaysFailure/></Inverter>
  </BehaviorTree>
</root>
"""

# (file text, the line the error names (0: none), a fragment of what it says)
CASES = {
    "malformed": (HEAD + "\n<BehaviorTree ID='Main'>\n<Sequence>\n</BehaviorTree></root>", 4, "malformed XML"),
    "empty file": ("", 1, "malformed XML"),
    "not xml": ("hello\n", 1, "malformed XML"),
    "wrong root": ('<tree BTCPP_format="4"/>', 1, "expected <root"),
    "format 3": ('<root BTCPP_format="3"><BehaviorTree ID="Main"><AlwaysSuccess/></BehaviorTree></root>', 1,
                 "BTCPP_format"),
    "no main tree": (HEAD + "\n<BehaviorTree ID='Other'><AlwaysSuccess/></BehaviorTree></root>", 1,
                     "main_tree_to_execute='Main'"),
    "two trees, no main": ('<root BTCPP_format="4"><BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree>'
                           '<BehaviorTree ID="B"><AlwaysSuccess/></BehaviorTree></root>', 1, "main_tree_to_execute"),
    "unknown node": (HEAD + "\n<BehaviorTree ID='Main'>\n<Sequence>\n<Frobnicate/>\n</Sequence></BehaviorTree></root>",
                     4, "<Frobnicate>: unknown node type"),
    "lower-case tag": (HEAD + "\n<BehaviorTree ID='Main'>\n<sequence><AlwaysSuccess/></sequence></BehaviorTree></root>",
                       3, "<sequence>: unknown node type"),
    "unknown port": (HEAD + "\n<BehaviorTree ID='Main'>\n<Needs count='1' colour='red'/></BehaviorTree></root>", 3,
                     "colour='red': unknown port"),
    "missing port": (HEAD + "\n<BehaviorTree ID='Main'>\n<Sequence>\n\n<Needs/></Sequence></BehaviorTree></root>", 5,
                     "missing port 'count'"),
    "wrong type": (HEAD + "\n<BehaviorTree ID='Main'>\n<Needs count='many'/></BehaviorTree></root>", 3,
                   "expected a value of type int"),
    "parallel count": (HEAD + "\n<BehaviorTree ID='Main'>\n<Parallel success_count='all'><AlwaysSuccess/></Parallel>"
                       "</BehaviorTree></root>", 3, "success_count='all'"),
    "missing subtree": (HEAD + "\n<BehaviorTree ID='Main'>\n<Sequence>\n<SubTree ID='Nope'/></Sequence>"
                        "</BehaviorTree></root>", 4, "<SubTree ID='Nope'>: no BehaviorTree"),
    "recursive subtree": (HEAD + "\n<BehaviorTree ID='Main'>\n<SubTree ID='A'/></BehaviorTree>\n"
                          "<BehaviorTree ID='A'>\n<Sequence><SubTree ID='Main'/></Sequence></BehaviorTree></root>",
                          5, "recursive (Main -> A -> Main)"),
    "self subtree": (HEAD + "\n<BehaviorTree ID='Main'>\n<Sequence><SubTree ID='Main'/></Sequence>"
                     "</BehaviorTree></root>", 3, "recursive"),
    "subtree without ID": (HEAD + "\n<BehaviorTree ID='Main'>\n<SubTree/></BehaviorTree></root>", 3,
                           "expected an ID"),
    "decorator two children": (HEAD + "\n<BehaviorTree ID='Main'>\n<Inverter><AlwaysSuccess/><AlwaysSuccess/>"
                               "</Inverter></BehaviorTree></root>", 3, "exactly one child, got 2"),
    "decorator no child": (HEAD + "\n<BehaviorTree ID='Main'>\n<ForceSuccess/></BehaviorTree></root>", 3,
                           "exactly one child, got 0"),
    "empty control": (HEAD + "\n<BehaviorTree ID='Main'>\n<Fallback/></BehaviorTree></root>", 3,
                      "at least one child"),
    "leaf with child": (HEAD + "\n<BehaviorTree ID='Main'>\n<AlwaysSuccess><AlwaysFailure/></AlwaysSuccess>"
                        "</BehaviorTree></root>", 3, "a leaf, expected no children"),
    "empty tree": (HEAD + "\n<BehaviorTree ID='Main'/></root>", 2, "exactly one child"),
    "two roots in a tree": (HEAD + "\n<BehaviorTree ID='Main'><AlwaysSuccess/><AlwaysSuccess/></BehaviorTree></root>",
                            2, "exactly one child"),
    "duplicate tree": (HEAD + "\n<BehaviorTree ID='Main'><AlwaysSuccess/></BehaviorTree>\n"
                       "<BehaviorTree ID='Main'><AlwaysSuccess/></BehaviorTree></root>", 3, "exists already"),
    "bad key": (HEAD + "\n<BehaviorTree ID='Main'>\n<Needs count='{a}{b}'/></BehaviorTree></root>", 3,
                "expected a literal or one {key}"),
    "dotted name": (HEAD + "\n<BehaviorTree ID='Main'>\n<AlwaysSuccess name='a.b'/></BehaviorTree></root>", 3,
                    "without '.'"),
    "missing include": (HEAD + "\n<Include path='nowhere.xml'/>\n<BehaviorTree ID='Main'><AlwaysSuccess/>"
                        "</BehaviorTree></root>", 2, "no such file"),
    "key of two types": (HEAD + "\n<BehaviorTree ID='Main'>\n<Sequence><Needs count='{n}'/>\n"
                         "<Parallel success_count='{n}'><Needs count='1' label='{n}'/></Parallel>"
                         "</Sequence></BehaviorTree></root>", 4,
                         "label='{n}': a port of type str bound to a key that <Needs> port 'count' binds as int"),
    "stray element": (HEAD + "\n<Tree ID='Main'/></root>", 2, "expected <BehaviorTree>"),
}


def assert_one_line(err: treefile.TreeFileError, path, line: int, fragment: str):
    msg = str(err)
    assert "\n" not in msg
    assert msg.startswith(str(path))
    if line:
        assert msg.startswith(f"{path}:{line}: "), msg
    assert fragment in msg, msg


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_bad_file_is_one_line_with_its_line(tmp_path, case):
    text, line, fragment = CASES[case]
    f = tmp_path / "bad.xml"
    f.write_text(text)
    with pytest.raises(treefile.TreeFileError) as e:
        treefile.load(f, REGISTRY)
    assert_one_line(e.value, f, line, fragment)


def test_the_good_file_loads(tmp_path):
    f = tmp_path / "good.xml"
    f.write_text(GOOD)
    root = treefile.load(f, REGISTRY)
    assert [n.name for n in root.iterate()][-1] == "top"


def test_a_missing_file(tmp_path):
    with pytest.raises(treefile.TreeFileError, match="cannot read it"):
        treefile.load(tmp_path / "none.xml", REGISTRY)


def test_an_included_files_error_names_that_file(tmp_path):
    (tmp_path / "lib.xml").write_text('<root BTCPP_format="4">\n<BehaviorTree ID="Sub">\n<Nope/>\n'
                                      '</BehaviorTree></root>')
    f = tmp_path / "main.xml"
    f.write_text(HEAD + "<Include path='lib.xml'/><BehaviorTree ID='Main'><SubTree ID='Sub'/></BehaviorTree></root>")
    with pytest.raises(treefile.TreeFileError) as e:
        treefile.load(f, REGISTRY)
    assert str(e.value).startswith(f"{tmp_path / 'lib.xml'}:3: <Nope>: unknown node type")


# ------------------------------------------------------------------ fuzz: one mutation of a good file

LINES = GOOD.strip("\n").split("\n")

MUTATIONS = st.one_of(
    # an unknown tag in place of a known one
    st.tuples(st.just("tag"), st.sampled_from(["Needs", "ReactiveSequence", "Inverter", "AlwaysFailure"]),
              st.from_regex(r"[A-Z][A-Za-z]{2,12}", fullmatch=True)),
    # an attribute no port or parameter has
    st.tuples(st.just("attr"), st.sampled_from(["Needs", "Inverter", "AlwaysFailure", "ReactiveSequence"]),
              st.from_regex(r"[a-z][a-z_]{2,10}", fullmatch=True)),
    # a literal the int port cannot take
    st.tuples(st.just("count"), st.just(""), st.from_regex(r"[a-zA-Z][a-zA-Z ]{0,8}", fullmatch=True)),
    # a SubTree to a tree that does not exist
    st.tuples(st.just("subtree"), st.just(""), st.from_regex(r"[A-Z][a-z]{2,8}", fullmatch=True)),
    # cut the file short
    st.tuples(st.just("cut"), st.just(""), st.integers(min_value=1, max_value=len(GOOD.strip()) - 1).map(str)),
    # the recursion, the missing port, a second child of the decorator
    st.tuples(st.sampled_from(["recurse", "drop count", "twins"]), st.just(""), st.just("")),
)


def mutate(kind: str, target: str, value: str) -> str | None:
    text = GOOD.strip("\n")
    if kind == "tag":
        if value in REGISTRY or value in ("SubTree", "BehaviorTree"):
            return None
        return text.replace(f"<{target}", f"<{value}", 1).replace(f"</{target}>", f"</{value}>", 1)
    if kind == "attr":
        if value in ("name", "count", "label", "out", "ID"):
            return None
        return text.replace(f"<{target}", f"<{target} {value}='1'", 1)
    if kind == "count":
        return text.replace('count="3"', f'count="{value}"')
    if kind == "subtree":
        if value in ("Main", "Sub"):
            return None
        return text.replace('ID="Sub" name="s"', f'ID="{value}" name="s"')
    if kind == "cut":
        return text[:int(value)]
    if kind == "recurse":
        return text.replace("<AlwaysFailure/>", '<SubTree ID="Main"/>')
    if kind == "drop count":
        return text.replace(' count="3"', "")
    if kind == "twins":
        return text.replace("<AlwaysFailure/>", "<AlwaysFailure/><AlwaysSuccess/>")
    raise AssertionError(kind)


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                   HealthCheck.filter_too_much])
@given(MUTATIONS)
def test_fuzz_every_bad_file_is_one_line_with_its_file_and_line(tmp_path, mutation):
    text = mutate(*mutation)
    assume(text is not None)  # rejected ones do not count: 1000 bad files in all
    f = tmp_path / "fuzz.xml"
    f.write_text(text)
    with pytest.raises(treefile.TreeFileError) as e:
        treefile.load(f, REGISTRY)
    msg = str(e.value)
    assert "\n" not in msg and re.match(re.escape(str(f)) + r":\d+: \S", msg), msg


# ------------------------------------------------------------------ through the command line, on the matchmaker

MATCHMAKER = (Path(__file__).resolve().parents[2] / "missions" / "matchmaker.xml").read_text()
TAGS = sorted({t for t in re.findall(r"<([A-Z][A-Za-z]+)[\s/>]", MATCHMAKER)} - {"BehaviorTree"})

CLI_MUTATIONS = st.one_of(
    st.tuples(st.just("tag"), st.sampled_from(TAGS), st.from_regex(r"[A-Z][A-Za-z]{2,12}", fullmatch=True)),
    st.tuples(st.just("attr"), st.sampled_from(TAGS), st.from_regex(r"[a-z][a-z_]{2,10}", fullmatch=True)),
    st.tuples(st.just("cut"), st.just(""), st.integers(min_value=1, max_value=len(MATCHMAKER.strip()) - 1).map(str)),
    st.tuples(st.just("budget"), st.just(""), st.from_regex(r"[a-zA-Z][a-zA-Z]{0,8}", fullmatch=True)),
)


def mutate_matchmaker(kind: str, target: str, value: str) -> str | None:
    from story.nodes import library

    text = MATCHMAKER.strip()
    if kind == "tag":
        if value in library() or value in ("SubTree", "BehaviorTree", "Include", "Import", "TreeNodesModel"):
            return None
        return re.sub(rf"<{target}([\s/>])", rf"<{value}\1", text, count=1).replace(f"</{target}>", f"</{value}>", 1)
    if kind == "attr":
        cls = library()[target]
        if value in ("name", *cls.input_ports(), *cls.output_ports()):
            return None
        return re.sub(rf"<{target}([\s/>])", rf"<{target} {value}='1'\1", text, count=1)
    if kind == "cut":
        return text[:int(value)]
    if kind == "budget":  # a literal the float port cannot take
        try:
            float(value)  # inf, nan: floats
            return None
        except ValueError:
            return text.replace('budget="{time_budget}"', f'budget="{value}"')
    raise AssertionError(kind)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.filter_too_much])
@given(CLI_MUTATIONS)
def test_fuzz_the_cli_says_one_line_and_exits_2(tmp_path, mutation):
    import contextlib
    import io

    from mission.cli import main

    text = mutate_matchmaker(*mutation)
    assume(text is not None)
    f = tmp_path / "fuzz.xml"
    f.write_text(text)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(["tree", "--mission", str(f)])
    assert rc == 2
    msg = err.getvalue()
    assert msg.count("\n") == 1 and re.match("mission: error: " + re.escape(str(f)) + r":\d+: \S", msg), msg
