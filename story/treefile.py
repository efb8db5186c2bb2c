"""Mission files: a BehaviorTree.CPP v4 XML tree, checked, then built by py_trees' own parser.

``load(path, registry)`` checks the file against the node library before anything is built:
malformed XML, a root that is not ``<root BTCPP_format="4">``, a main tree that does not exist, an
unknown node type, an unknown port or a missing required one, a literal a port's type cannot take,
a decorator without exactly one child, a ``SubTree`` whose tree does not exist or that contains
itself, two ports of different types bound to one key of a tree. Each is a ``TreeFileError`` of one line, ``FILE:LINE: what was expected``. Then
``py_trees.parsers.behaviour_tree_xml.parse_behaviour_tree_xml`` builds the tree with the registry
(anything it still refuses is a ``TreeFileError`` naming the file).

The parser names a node ``parent.names.name`` (and an unnamed one ``Tag_<uuid>``); the tree's
nodes get back the names the file gives them (an unnamed one its tag, as BT.CPP does), so that the
names in the file are the names in the tree, its rendering and its recordings. A name therefore
has no ``.`` in it.
"""

from __future__ import annotations

import inspect
import os
import xml.etree.ElementTree as ET
import xml.parsers.expat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import py_trees
from py_trees.parsers.behaviour_tree_xml import is_key, parse_behaviour_tree_xml
from py_trees.ports_utils import convert_str_to_type, strip_trailing_uuid4


class TreeFileError(ValueError):
    """A mission file that cannot be built: one line, ``FILE:LINE: what was expected``."""


@dataclass
class _Tree:
    elem: ET.Element
    file: str
    lines: dict[int, int]  # id(element) -> line


def _read(path: str) -> tuple[ET.Element, dict[int, int]]:
    """The file's root element and each element's line (expat counts them; ElementTree does not)."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise TreeFileError(f"{path}: cannot read it ({e.strerror or e})") from None
    starts: list[int] = []
    p = xml.parsers.expat.ParserCreate()
    p.StartElementHandler = lambda tag, attrs: starts.append(p.CurrentLineNumber)
    try:
        p.Parse(data, True)
        root = ET.fromstring(data)
    except (xml.parsers.expat.ExpatError, ET.ParseError) as e:
        line = getattr(e, "lineno", None) or getattr(e, "position", (0,))[0]
        what = xml.parsers.expat.ErrorString(e.code) if getattr(e, "code", None) else str(e)
        raise TreeFileError(f"{path}:{line}: malformed XML ({what}); expected a BehaviorTree.CPP v4 file") from None
    return root, {id(el): line for el, line in zip(root.iter(), starts)}


def _ctor_params(cls) -> set[str]:
    """The keyword parameters a node's constructor takes from the file (besides its ports)."""
    out = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        params = inspect.signature(init).parameters
        out |= {n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
        if not any(p.kind == p.VAR_KEYWORD for p in params.values()):
            break
    return out - {"self", "name", "child", "children", "behaviour_class_name"}


def _type_name(t) -> str:
    return getattr(t, "__name__", str(t))


class _Checker:
    def __init__(self, registry: dict, path: str):
        self.registry, self.path = registry, path
        self.trees: dict[str, _Tree] = {}
        self.done: set[str] = set()
        #: (tree ID, key) -> (type, tag, port) of the first port bound to it with a concrete type
        self.key_types: dict[tuple[str, str], tuple] = {}

    def fail(self, where: _Tree | None, elem: ET.Element | None, what: str):
        file = where.file if where is not None else self.path
        line = where.lines.get(id(elem), 0) if where is not None and elem is not None else 0
        raise TreeFileError(f"{file}:{line}: {what}" if line else f"{file}: {what}")

    def collect(self, path: str, root: ET.Element, lines: dict[int, int], seen: set[str]) -> None:
        here = _Tree(root, path, lines)
        if root.tag != "root":
            self.fail(here, root, f"<{root.tag}>: expected <root BTCPP_format=\"4\"> as the document element")
        if root.attrib.get("BTCPP_format") != "4":
            self.fail(here, root, f"<root>: expected BTCPP_format=\"4\", got {root.attrib.get('BTCPP_format')!r}")
        for child in root:
            if child.tag in ("Include", "Import"):
                src = child.attrib.get("path") or child.attrib.get("src") or child.attrib.get("file")
                if not src:
                    self.fail(here, child, f"<{child.tag}>: expected a path attribute")
                full = os.path.abspath(os.path.join(os.path.dirname(path), src))
                if not os.path.exists(full):
                    self.fail(here, child, f"<{child.tag}> {src!r}: no such file")
                if full not in seen:
                    seen.add(full)
                    sub, sub_lines = _read(full)
                    self.collect(full, sub, sub_lines, seen)
            elif child.tag == "BehaviorTree":
                tid = child.attrib.get("ID")
                if not tid:
                    self.fail(here, child, "<BehaviorTree>: expected an ID attribute")
                if tid in self.trees:
                    self.fail(here, child, f"<BehaviorTree ID={tid!r}>: a tree of that ID exists already")
                if len(child) != 1:
                    self.fail(here, child, f"<BehaviorTree ID={tid!r}>: expected exactly one child (its root node), "
                                           f"got {len(child)}")
                self.trees[tid] = _Tree(child, path, lines)
            elif child.tag != "TreeNodesModel":
                self.fail(here, child, f"<{child.tag}>: expected <BehaviorTree>, <Include> or <TreeNodesModel> "
                                       "under <root>")

    def same_type(self, t: _Tree, elem: ET.Element, tid: str, key: str, ptype, port: str) -> None:
        """Ports bound to one key of a tree take the same type (``object``: any), as BT.CPP checks."""
        if ptype in (object, Any) or not isinstance(ptype, type):
            return
        first = self.key_types.setdefault((tid, key), (ptype, elem.tag, port))
        if first[0] is not ptype and not (issubclass(ptype, first[0]) or issubclass(first[0], ptype)):
            self.fail(t, elem, f"<{elem.tag}> {port}='{{{key}}}': a port of type {_type_name(ptype)} bound to a key "
                               f"that <{first[1]}> port {first[2]!r} binds as {_type_name(first[0])}")

    def tree(self, tid: str, stack: tuple[str, ...]) -> None:
        if tid in self.done:
            return
        t = self.trees[tid]
        self.node(t, t.elem[0], stack + (tid,))
        self.done.add(tid)

    def node(self, t: _Tree, elem: ET.Element, stack: tuple[str, ...]) -> None:
        name = elem.attrib.get("name")
        if name is not None and ("." in name or not name.strip()):
            self.fail(t, elem, f"<{elem.tag}> name={name!r}: expected a non-empty name without '.'")
        for k, v in elem.attrib.items():
            try:
                is_key(v)
            except ValueError:
                self.fail(t, elem, f"<{elem.tag}> {k}={v!r}: expected a literal or one {{key}}")
        if elem.tag == "SubTree":
            sid = elem.attrib.get("ID")
            if not sid:
                self.fail(t, elem, "<SubTree>: expected an ID attribute")
            if sid not in self.trees:
                self.fail(t, elem, f"<SubTree ID={sid!r}>: no BehaviorTree of that ID "
                                   f"(expected one of: {', '.join(sorted(self.trees))})")
            if sid in stack:
                self.fail(t, elem, f"<SubTree ID={sid!r}>: recursive ({' -> '.join(stack + (sid,))})")
            if len(elem):
                self.fail(t, elem, f"<SubTree ID={sid!r}>: expected no children")
            self.tree(sid, stack)
            return
        cls = self.registry.get(elem.tag)
        if cls is None:
            self.fail(t, elem, f"<{elem.tag}>: unknown node type (expected a SubTree or a node type of the "
                               "library: `mission nodes` lists them)")
        ports = {**cls.input_ports(), **cls.output_ports()}
        params = _ctor_params(cls)
        for k, v in elem.attrib.items():
            if k == "name":
                continue
            if k not in ports and k not in params:
                known = ", ".join(sorted(set(ports) | params)) or "none"
                self.fail(t, elem, f"<{elem.tag}> {k}={v!r}: unknown port (the ports of {elem.tag}: {known})")
            if k in ports and is_key(v):
                self.same_type(t, elem, stack[-1], v[1:-1], ports[k].data_type, k)
            if k in cls.input_ports() and not is_key(v):
                ptype = cls.input_ports()[k].data_type
                try:
                    ok, _ = convert_str_to_type(v, ptype)
                except (ValueError, TypeError):
                    ok = False
                if not ok:
                    self.fail(t, elem, f"<{elem.tag}> {k}={v!r}: expected a value of type {_type_name(ptype)}")
        for k, info in cls.input_ports().items():
            if info.required and not info.has_default and k not in elem.attrib:
                self.fail(t, elem, f"<{elem.tag}>: missing port {k!r} ({_type_name(info.data_type)}"
                                   + (f": {info.description}" if info.description else "") + ")")
        n = len(elem)
        if issubclass(cls, py_trees.decorators.Decorator):
            if n != 1:
                self.fail(t, elem, f"<{elem.tag}>: a decorator, expected exactly one child, got {n}")
        elif issubclass(cls, py_trees.composites.Composite):
            if n == 0:
                self.fail(t, elem, f"<{elem.tag}>: a control node, expected at least one child")
        elif n:
            self.fail(t, elem, f"<{elem.tag}>: a leaf, expected no children, got {n}")
        for child in elem:
            self.node(t, child, stack)


def check(path: str | os.PathLike, registry: dict, main_tree: str | None = None) -> str:
    """Check the file against ``registry`` ({tag: class}); the ID of the tree to build. Raises
    ``TreeFileError``."""
    path = str(path)
    root, lines = _read(path)
    c = _Checker(registry, path)
    c.collect(os.path.abspath(path), root, lines, {os.path.abspath(path)})
    c.path = path
    here = _Tree(root, path, lines)
    tid = main_tree or root.attrib.get("main_tree_to_execute")
    if tid is None:
        if len(c.trees) != 1:
            c.fail(here, root, "<root>: expected main_tree_to_execute=\"ID\" (more than one BehaviorTree)")
        tid = next(iter(c.trees))
    if tid not in c.trees:
        c.fail(here, root, f"<root> main_tree_to_execute={tid!r}: no BehaviorTree of that ID "
                           f"(expected one of: {', '.join(sorted(c.trees)) or 'none'})")
    c.tree(tid, ())
    return tid


def _file_name(node: py_trees.behaviour.Behaviour) -> str:
    """The name the file gave the node (the parser's ``parents.name`` and ``Tag_<uuid>`` undone)."""
    return strip_trailing_uuid4(node.name).rsplit(".", 1)[-1]


def _rename(node: py_trees.behaviour.Behaviour, name: str) -> None:
    """The node and its blackboard clients (the activity stream and the blackboard's views name a
    client) called ``name``."""
    node.name = name
    for client in getattr(node, "blackboards", []):
        object.__setattr__(client, "name", name)  # a Client's own setattr writes the blackboard
        py_trees.blackboard.Blackboard.clients[client.unique_identifier] = name


def _expand(root: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
    """Each node that stands for a subtree built in Python (``expand()``, ``story.library.Expanded``)
    replaced by that subtree."""
    if hasattr(root, "expand"):
        return root.expand()
    for i, child in enumerate(list(root.children)):
        new = _expand(child)
        if new is not child:
            new.parent = root
            root.children[i] = new
            if isinstance(root, py_trees.decorators.Decorator):
                root.decorated = new
    return root


def load(path: str | os.PathLike, registry: dict, main_tree: str | None = None,
         inputs: dict[str, str] | None = None) -> py_trees.behaviour.Behaviour:
    """The tree of a mission file, checked (``check``) and built by py_trees' parser with
    ``registry``; its nodes named as in the file, then the nodes that stand for a subtree built in
    Python expanded. ``inputs``: values of the main tree's ports (``<BehaviorTree ID=...
    time_budget="900">``), as text. Raises ``TreeFileError``."""
    tid = check(path, registry, main_tree)
    try:
        root = parse_behaviour_tree_xml(str(path), main_tree_id=tid, node_registry=registry,
                                        input_mappings=inputs)
    except Exception as e:  # noqa: BLE001 - whatever the parser refuses is the file's fault, in one line
        what = " ".join(str(e).split()) or type(e).__name__
        raise TreeFileError(f"{path}: {what}") from None
    for node in root.iterate():
        _rename(node, _file_name(node))
    return _expand(root)
