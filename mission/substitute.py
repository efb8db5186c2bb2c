"""Node substitution, as BehaviorTree.CPP has it (``SubstitutionRules`` and ``TestNodeConfigs``):
replace nodes of a built py_trees tree, named by name, path or type (fnmatch globs), by mocks or by
other registered node types, to test a tree's logic without the robot or the simulator.

A rules file (YAML, or JSON) has two parts::

    mocks:                        # how each mock behaves (BT.CPP: TestNodeConfigs)
      arrive: {status: SUCCESS, delay: 2.0}           # RUNNING for 2 s of simulated time, then SUCCESS
      flaky: {statuses: [FAILURE, FAILURE, SUCCESS]}  # one status per start, the last one repeats
      taste: {status: SUCCESS, writes: {/story/prefs: [long, dark]}}  # writes, then SUCCESS
    rules:                        # pattern -> a mock, a registered node type, or a mock inline
      "type:Approach": arrive     # type:GLOB matches the node's class name
      "Pick the ring": flaky      # GLOB matches its name or its path (Matchmaker/Priorities/...)
      "Ring still on the hook?": AlwaysFailure
      "type:Look": {status: SUCCESS, delay: 1.0}

The first rule that matches a node replaces it (and its subtree); the replacement keeps the node's
name. ``delay`` is in simulated seconds of the robot's clock (a mock set up without a robot counts
its ticks at ``Mock.TICK`` s). BT.CPP's spellings are read too: ``TestNodeConfigs``,
``SubstitutionRules``, ``return_status`` and ``async_delay`` (milliseconds).

``substitute(root, rules) -> root`` works on any built tree (``mission.tree.create_root`` or
anything else), so that ``mission run --substitute``, ``mission eval --substitute`` and the test
kit (``mission.testing``) apply it where the tree is built. A rule that matches no node is an
error (a typo would otherwise test the real node). Every problem raises ``SubstitutionError`` with
one line naming the file, the field and what was expected.
"""

from __future__ import annotations

import fnmatch
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import py_trees

from behaviours.connect import Connected

Status = py_trees.common.Status
STATUSES = {"SUCCESS": Status.SUCCESS, "FAILURE": Status.FAILURE, "RUNNING": Status.RUNNING}


class SubstitutionError(ValueError):
    """A rules file that cannot be used: one line, naming the file and the field."""


@dataclass(frozen=True)
class MockSpec:
    """How a mock behaves: its status at each start (the last repeats), after ``delay`` simulated
    seconds RUNNING, and the blackboard values it writes when it finishes."""

    statuses: tuple[Status, ...] = (Status.SUCCESS,)
    delay: float = 0.0
    writes: tuple[tuple[str, object], ...] = ()


@dataclass
class Rules:
    """Parsed substitution rules: ``rules`` in order, pattern -> a ``MockSpec`` or a node type name."""

    rules: list[tuple[str, MockSpec | str]] = field(default_factory=list)
    source: str = "<rules>"
    #: the document they were read from (``mission eval`` hands it to each mission's process)
    doc: object = None
    #: what the last ``substitute`` replaced: (path, type it had, what replaced it)
    applied: list[tuple[str, str, str]] = field(default_factory=list)


class Mock(Connected, py_trees.behaviour.Behaviour):
    """A stand-in node: RUNNING for ``spec.delay`` simulated seconds after each start, then it
    writes ``spec.writes`` and returns the status of that start (``spec.statuses``, the last one
    repeating). ``starts`` counts its starts."""

    TICK = 0.1  # s a tick counts for when no robot gives the time

    def __init__(self, name: str, spec: MockSpec, *, rule: str = ""):
        super().__init__(name)
        self.spec = spec
        self.rule = rule
        self.starts = 0
        self._t0: float | None = None
        self._ticks = 0
        self.bb = self.attach_blackboard_client(name=name)
        for k, _ in spec.writes:
            self.bb.register_key(key=k, access=py_trees.common.Access.WRITE)

    def setup(self, **kwargs) -> None:
        if kwargs.get("robot") is not None:
            super().setup(**kwargs)

    def _now(self) -> float:
        return self.robot.now() if self.connected else self._ticks * self.TICK

    def initialise(self) -> None:
        self.starts += 1
        self._t0 = None

    def update(self) -> Status:
        now = self._now()
        self._ticks += 1
        if self._t0 is None:
            self._t0 = now
        st = self.spec.statuses[min(self.starts, len(self.spec.statuses)) - 1]
        if now - self._t0 < self.spec.delay - 1e-9:
            self.feedback_message = f"mock ({self.rule}): {now - self._t0:.1f} of {self.spec.delay:g} s"
            return Status.RUNNING
        for k, v in self.spec.writes:
            self.bb.set(k, v)
        self.feedback_message = f"mock ({self.rule}): {st.value}"
        return st


#: Node types a rule may name: name -> factory(name) -> behaviour.
NODE_TYPES: dict[str, Callable[[str], py_trees.behaviour.Behaviour]] = {
    "AlwaysSuccess": lambda name: py_trees.behaviours.Success(name=name),
    "AlwaysFailure": lambda name: py_trees.behaviours.Failure(name=name),
    "AlwaysRunning": lambda name: py_trees.behaviours.Running(name=name),
}


def register_node_type(type_name: str, factory: Callable[[str], py_trees.behaviour.Behaviour]) -> None:
    """Let rules name ``type_name``: ``factory(name)`` builds the node that replaces one named ``name``."""
    NODE_TYPES[type_name] = factory


# ------------------------------------------------------------------ reading rules

_MOCK_FIELDS = ("status", "statuses", "delay", "writes", "return_status", "async_delay")


def _mock(doc, where: str, source: str, known_keys) -> MockSpec:
    def bad(what: str) -> SubstitutionError:
        return SubstitutionError(f"{source}: {where}: {what}")

    if not isinstance(doc, dict):
        raise bad(f"expected a mapping of {', '.join(_MOCK_FIELDS[:4])}, got {type(doc).__name__}")
    unknown = [k for k in doc if k not in _MOCK_FIELDS]
    if unknown:
        raise bad(f"unknown field {unknown[0]!r}: expected one of {', '.join(_MOCK_FIELDS[:4])}")
    status, statuses = doc.get("status", doc.get("return_status")), doc.get("statuses")
    if status is not None and statuses is not None:
        raise bad("expected status or statuses, not both")
    if statuses is None:
        statuses = ["SUCCESS" if status is None else status]
        name = "status"
    else:
        name = "statuses"
        if not isinstance(statuses, list) or not statuses:
            raise bad(f"statuses: expected a non-empty list of SUCCESS, FAILURE, RUNNING, got {statuses!r}")
    out = []
    for s in statuses:
        if not isinstance(s, str) or s.upper() not in STATUSES:
            raise bad(f"{name}: expected SUCCESS, FAILURE or RUNNING, got {s!r}")
        out.append(STATUSES[s.upper()])
    if "delay" in doc and "async_delay" in doc:
        raise bad("expected delay (s) or async_delay (ms), not both")
    delay, scale = (doc["async_delay"], 1e-3) if "async_delay" in doc else (doc.get("delay", 0.0), 1.0)
    if isinstance(delay, bool) or not isinstance(delay, (int, float)) or not delay >= 0 or delay == float("inf"):
        raise bad(f"{'async_delay' if scale != 1.0 else 'delay'}: expected a number >= 0, got {delay!r}")
    writes = doc.get("writes", {})
    if not isinstance(writes, dict):
        raise bad(f"writes: expected a mapping of blackboard key -> value, got {type(writes).__name__}")
    for k in writes:
        if not isinstance(k, str) or not k:
            raise bad(f"writes: expected blackboard keys (strings), got {k!r}")
        if known_keys is not None and k not in known_keys:
            raise bad(f"writes: {k!r} is not a blackboard key of the mission (behaviours.keys)")
    return MockSpec(tuple(out), float(delay) * scale, tuple(writes.items()))


def parse_rules(doc, source: str = "<rules>", *, known_keys=None) -> Rules:
    """Rules from a parsed document (see the module's docstring). ``known_keys``: the blackboard
    keys a mock may write (None: any)."""
    if isinstance(doc, Rules):
        return doc
    if not isinstance(doc, dict):
        raise SubstitutionError(f"{source}: expected a mapping with 'rules' (and 'mocks'), got "
                                f"{type(doc).__name__ if doc is not None else 'an empty file'}")
    aliases = {"TestNodeConfigs": "mocks", "SubstitutionRules": "rules"}
    doc = {aliases.get(k, k): v for k, v in doc.items()}
    unknown = [k for k in doc if k not in ("mocks", "rules")]
    if unknown:
        raise SubstitutionError(f"{source}: unknown field {unknown[0]!r}: expected mocks and rules")
    mocks_doc = doc.get("mocks") or {}
    if not isinstance(mocks_doc, dict):
        raise SubstitutionError(f"{source}: mocks: expected a mapping of name -> mock, got {type(mocks_doc).__name__}")
    mocks = {}
    for name, m in mocks_doc.items():
        if name in NODE_TYPES:
            raise SubstitutionError(f"{source}: mocks.{name}: the name of a registered node type: expected another name")
        mocks[name] = _mock(m, f"mocks.{name}", source, known_keys)
    rules_doc = doc.get("rules")
    if not isinstance(rules_doc, dict) or not rules_doc:
        raise SubstitutionError(f"{source}: rules: expected a mapping of pattern -> mock or node type, got "
                                f"{rules_doc!r}" if rules_doc is not None else f"{source}: rules: missing")
    out = Rules(source=source, doc=doc)
    for pattern, target in rules_doc.items():
        where = f"rules.{pattern!r}"
        if not isinstance(pattern, str) or not pattern.strip() or pattern.strip() == "type:":
            raise SubstitutionError(f"{source}: rules: expected patterns (node name, path or type:CLASS globs), "
                                    f"got {pattern!r}")
        if isinstance(target, dict):
            out.rules.append((pattern, _mock(target, where, source, known_keys)))
        elif isinstance(target, str) and target in mocks:
            out.rules.append((pattern, mocks[target]))
        elif isinstance(target, str) and target in NODE_TYPES:
            out.rules.append((pattern, target))
        else:
            names = ", ".join(list(mocks) + list(NODE_TYPES))
            raise SubstitutionError(f"{source}: {where}: expected a mock ({names}) or an inline mock, got {target!r}")
    return out


def load_rules(path, *, known_keys=None) -> Rules:
    """Rules from a YAML or JSON file (``SubstitutionError`` with one line on any problem)."""
    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path; UnicodeDecodeError: not text
        raise SubstitutionError(f"{path}: cannot read the rules file ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        if p.suffix.lower() == ".json":
            doc = json.loads(text)
        else:
            import yaml

            doc = yaml.safe_load(text)
    except ValueError as exc:  # json.JSONDecodeError
        raise SubstitutionError(f"{path}: not valid JSON ({exc})") from None
    except Exception as exc:  # noqa: BLE001 - yaml.YAMLError: one line, where it is
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise SubstitutionError(f"{path}: not valid YAML{at} ({getattr(exc, 'problem', None) or exc})") from None
    return parse_rules(doc, str(path), known_keys=known_keys)


# ------------------------------------------------------------------ applying them

def path_of(node) -> str:
    """The node's path: the names from the root down to it, joined by '/'."""
    names = []
    while node is not None:
        names.append(node.name)
        node = node.parent
    return "/".join(reversed(names))


def _matches(pattern: str, node) -> bool:
    if pattern.startswith("type:"):
        return fnmatch.fnmatchcase(type(node).__name__, pattern[5:])
    return fnmatch.fnmatchcase(node.name, pattern) or fnmatch.fnmatchcase(path_of(node), pattern)


def _replacement(node, pattern: str, target) -> py_trees.behaviour.Behaviour:
    if isinstance(target, MockSpec):
        return Mock(node.name, target, rule=pattern)
    return NODE_TYPES[target](node.name)


def _swap(parent, old, new) -> None:
    if isinstance(parent, py_trees.composites.Composite):
        parent.replace_child(old, new)
    elif isinstance(parent, py_trees.decorators.Decorator):
        parent.children[0] = new
        parent.decorated = new
        new.parent = parent
        old.parent = None
    else:  # pragma: no cover - only composites and decorators have children in py_trees
        raise SubstitutionError(f"cannot replace a child of {type(parent).__name__} {parent.name!r}")


def substitute(root: py_trees.behaviour.Behaviour, rules, *, strict: bool = True) -> py_trees.behaviour.Behaviour:
    """Replace every node of the tree under ``root`` that a rule matches (the first rule that
    matches; its subtree goes with it) and return the root (a new one if the root itself matched).
    ``rules``: ``Rules``, or a document for ``parse_rules``. ``strict``: a rule that matches no
    node raises ``SubstitutionError``. What was replaced is in ``rules.applied``."""
    rules = parse_rules(rules)
    rules.applied = []
    used = set()

    def visit(node):
        for pattern, target in rules.rules:
            if _matches(pattern, node):
                used.add(pattern)
                new = _replacement(node, pattern, target)
                rules.applied.append((path_of(node), type(node).__name__, pattern))
                if node.parent is not None:
                    _swap(node.parent, node, new)
                return new
        for child in list(node.children):
            visit(child)
        return node

    root = visit(root)
    unused = [p for p, _ in rules.rules if p not in used]
    if strict and unused:
        raise SubstitutionError(f"{rules.source}: rules.{unused[0]!r}: matches no node of the tree "
                                "(expected a node's name, path or type:CLASS)")
    return root
