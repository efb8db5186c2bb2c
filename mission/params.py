"""Parameter files: the robot's parameters as YAML, like a ROS parameter file.

``mission params`` prints every parameter with the value the mission uses (``dump()``);
``--params FILE`` on ``run``, ``eval``, ``bench mission`` and ``perceive`` overrides any of them
(``load_file()``). A file may give any part: the rest keeps its defaults. The namespaces are the
fields of :class:`MissionParams`, nested as in the file::

    run:                  the run loop (tree rate)                     mission.params.RunParams
    services:             localization, costmap, planners, RGB-D pairing behaviours.services.ServiceParams
    behaviours:           approach, follower, arm, localize, exploration behaviours.params.BehaviourParams
    perception:           detectors and robustifier                    behaviours.params.PerceptionParams

Robot side only: simulator and ground-truth settings (noise, faults, the world) are never
parameters here; a ``sim:`` namespace is refused.

Every problem (a missing or unreadable file, malformed YAML, an unknown namespace or key, a
value of the wrong type, outside its range) is one ``InputError`` line naming the file, the key
path and what was expected; nothing runs before the whole file has been checked.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import io
import math
import os
import re
import stat
import tokenize
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

from behaviours.params import BehaviourParams, PerceptionParams, RobotParams
from behaviours.services import ServiceParams
from mission.commands.common import InputError


@dataclass(frozen=True)
class RunParams:
    """The run loop (``mission.run.run_mission``)."""

    tick: float = 0.1  # s of simulated time between ticks (10 Hz); in (0, 1]
    grace: float = 30.0  # s past the time budget before the loop itself stops a mission; >= 0

    def __post_init__(self) -> None:
        if not 0.0 < self.tick <= 1.0:
            raise ValueError(f"tick: expected seconds in (0, 1], got {self.tick!r}")
        if not self.grace >= 0.0:
            raise ValueError(f"grace: expected seconds >= 0, got {self.grace!r}")


@dataclass(frozen=True)
class MissionParams:
    """Everything ``--params`` can set: the run loop and the robot's parameter set."""

    run: RunParams = field(default_factory=RunParams)
    services: ServiceParams = field(default_factory=ServiceParams)
    behaviours: BehaviourParams = field(default_factory=BehaviourParams)
    perception: PerceptionParams = field(default_factory=PerceptionParams)

    @property
    def robot(self) -> RobotParams:
        """The robot side's part (what the services carry)."""
        return RobotParams(services=self.services, behaviours=self.behaviours, perception=self.perception)


#: fields of the dataclasses that are not parameters of the mission: left out of ``mission
#: params``, refused in a file, with the reason
NOT_PARAMETERS = {
    "services.robot_radius": "not used (the footprint is services.inflation.robot_radius)",
    "services.sync.shape": "not a parameter (taken from the camera's info)",
    "behaviours.follower.pure_pursuit.goal_xy_tolerance": "not a parameter here: set behaviours.approach.coarse_xy_tolerance",
    "behaviours.follower.pure_pursuit.goal_yaw_tolerance": "not a parameter here: set behaviours.approach.coarse_yaw_tolerance",
    "behaviours.follower.pure_pursuit.use_goal_heading": "not a parameter (the approach always ends at the goal's heading)",
    "behaviours.follower.progress.time_allowance": "not a parameter here: set behaviours.approach.no_progress",
}

#: top-level names refused with a word of explanation
_REFUSED_NAMESPACES = {
    "sim": "simulator settings are not robot parameters (noise, faults: --noise, --faults; the world: --world)",
    "ros__parameters": "expected the namespaces at the top level (run, services, behaviours, perception), "
                       "not under a node's ros__parameters",
}

HEADER = """\
# Robot parameters of the mission (`mission params`): every parameter with the value the
# mission uses. Give any part of this file to `mission run --params FILE` (also eval, bench
# mission, perceive); what it leaves out keeps these values. Units SI, angles in radians.
"""


# ------------------------------------------------------------------------------------ loading


def load_file(path: str | os.PathLike, option: str = "--params") -> MissionParams:
    """Read and check a parameter file; raises InputError (one line) on any problem."""
    return from_dict(read_file(path, option), source=str(path))


def read_file(path: str | os.PathLike, option: str = "--params") -> dict:
    """The file's contents as plain data (checked against the parameters: ``from_dict`` accepts
    it), for handing to worker processes."""
    import yaml

    p = Path(path)
    where = f"{option} {path}" if str(path) else f"{option} ''"
    if not str(path) or "\0" in str(path):
        raise InputError(f"{where}: expected a parameter file (no empty name, no NUL character)")
    try:
        st = p.stat()
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"{where}: expected a parameter file, got a directory")
        if not stat.S_ISREG(st.st_mode):  # /dev/zero, a FIFO: a read would never end
            raise InputError(f"{where}: expected a parameter file, got a device or a pipe")
        text = p.read_text()
    except FileNotFoundError:
        raise InputError(f"{where}: parameter file not found") from None
    except (OSError, ValueError) as exc:  # undecodable text, a name too long, ...
        raise InputError(f"{where}: cannot read the parameter file ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        doc = yaml.load(text, Loader=_unique_loader())
    except _DuplicateKey as exc:
        raise InputError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "syntax error"
        if isinstance(exc, yaml.reader.ReaderError):
            problem = exc.reason
        raise InputError(f"{path}: not valid YAML{at}: {problem}") from None
    except RecursionError:
        raise InputError(f"{path}: not valid YAML: nested too deeply") from None
    except ValueError as exc:  # PyYAML's own int(): an integer of more than 4300 digits
        raise InputError(f"{path}: not valid YAML: {_show(str(exc))}") from None
    if doc is None:
        doc = {}  # an empty file: every default
    from_dict(doc, source=str(path))  # checked here, before anything runs
    return doc


def canonical(doc) -> str:
    """A parameter file's contents as canonical JSON (hashable: what a job's arguments carry)."""
    import json

    return json.dumps(doc, sort_keys=True, separators=(",", ":"))


def digest(doc) -> str:
    """A short digest of a parameter file's contents (its values, not its layout or comments)."""
    import hashlib

    return "sha256:" + hashlib.sha256(canonical(doc).encode()).hexdigest()[:16]


def from_job(params) -> MissionParams | None:
    """A job's parameters (``canonical()`` text, a mapping, or None: the defaults)."""
    import json

    if params is None:
        return None
    return from_dict(json.loads(params) if isinstance(params, str) else params)


def from_dict(doc, *, source: str = "parameters") -> MissionParams:
    """``MissionParams`` with the overrides in ``doc`` (a mapping as in the file)."""
    if not isinstance(doc, dict):
        raise InputError(f"{source}: expected a mapping of namespaces (run, services, behaviours, perception), "
                         f"got {_type_name(doc)}")
    for k in doc:
        if k in _REFUSED_NAMESPACES:
            raise InputError(f"{source}: {k}: {_REFUSED_NAMESPACES[k]}")
    return _merge(MissionParams(), doc, "", source)


def _merge(base, doc, path: str, source: str):
    """``base`` (a dataclass instance) with the values of ``doc`` (a mapping) checked and set."""
    if not isinstance(doc, dict):
        raise InputError(f"{source}: {path}: expected a mapping of parameters, got {_type_name(doc)}")
    cls = type(base)
    hints = _hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init and _key(path, f.name) not in NOT_PARAMETERS]
    changes = {}
    for k, v in doc.items():
        key = _key(path, k) if isinstance(k, str) else path
        if not isinstance(k, str):
            raise InputError(f"{source}: {path or 'top level'}: expected parameter names, got the key {_show(k)}")
        if key in NOT_PARAMETERS:
            raise InputError(f"{source}: {key}: {NOT_PARAMETERS[key]}")
        if k not in names:
            what = "namespace" if not path else "key"
            raise InputError(f"{source}: {key}: unknown {what}; expected one of {', '.join(names)}")
        current = getattr(base, k)
        if dataclasses.is_dataclass(current):
            changes[k] = _merge(current, v, key, source)
        else:
            changes[k] = _convert(v, hints[k], key, source)
            problem = _VALUE_CHECKS[key](changes[k]) if key in _VALUE_CHECKS else None
            if problem:
                raise InputError(f"{source}: {key}: {problem}")
    if not changes:
        return base
    try:
        return dataclasses.replace(base, **changes)
    except (ValueError, TypeError) as exc:  # the dataclass's own range checks (__post_init__)
        msg = str(exc)
        head, sep, rest = msg.partition(": ")
        if sep and head in names:
            raise InputError(f"{source}: {_key(path, head)}: {_clip(rest)}") from None
        raise InputError(f"{source}: {path or 'top level'}: {_clip(msg)}") from None


def _cascade_problem(name: str) -> str | None:
    """Why the face detector could not load this Haar cascade (as it resolves the name), or None."""
    import cv2

    path = name if name.startswith("/") else cv2.data.haarcascades + name
    if not os.path.isfile(path):
        return f"expected a Haar cascade file (a name in OpenCV's haarcascades, or an absolute path), got {_show(name)}"
    try:  # (not loaded here: OpenCV would print its own parse errors on stderr)
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError as exc:
        return f"cannot read the Haar cascade file {_show(name)} ({exc.strerror})"
    if b"<opencv_storage>" not in head:
        return f"expected a Haar cascade file (OpenCV's XML, <opencv_storage>), got {_show(name)}"
    return None


#: checks of single values beyond their type: key path -> value -> the problem, or None
_VALUE_CHECKS = {"perception.faces.cascade": _cascade_problem}


def _convert(v, tp, key: str, source: str):
    """A YAML value as a parameter of type ``tp`` (float, int, bool, str, X | None, tuples)."""
    def fail(expected: str):
        return InputError(f"{source}: {key}: expected {expected}, got {_show(v)}")

    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if v is None:
            return None
        if len(args) == 1:
            return _convert(v, args[0], key, source)
        raise fail(str(tp))  # pragma: no cover - no such parameter
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(v, (list, tuple)):
            raise fail(f"a list ({_describe(tp)})")
        if len(args) == 2 and args[1] is Ellipsis:
            if not v:
                raise fail(f"a non-empty list ({_describe(tp)})")
            return tuple(_convert(x, args[0], f"{key}[{i}]", source) for i, x in enumerate(v))
        if len(v) != len(args):
            raise fail(f"a list of {len(args)} ({_describe(tp)})")
        return tuple(_convert(x, a, f"{key}[{i}]", source) for i, (x, a) in enumerate(zip(v, args)))
    if tp is bool:
        if not isinstance(v, bool):
            raise fail("true or false")
        return v
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise fail("an integer")
        return v
    if tp is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise fail("a number")
        if not math.isfinite(v):
            raise fail("a finite number")
        return float(v)
    if tp is str:
        if not isinstance(v, str):
            raise fail("a string")
        return v
    raise fail(str(tp))  # pragma: no cover - no such parameter


def _describe(tp) -> str:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return f"{_describe(args[0])} or null"
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"[{_describe(args[0])}, ...]"
        return "[" + ", ".join(_describe(a) for a in args) + "]"
    return {bool: "true/false", int: "integer", float: "number", str: "string"}.get(tp, str(tp))


def _key(path: str, name) -> str:
    return f"{path}.{name}" if path else str(name)


def _type_name(v) -> str:
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean", int: "an integer",
            float: "a number", type(None): "nothing (null)"}.get(type(v), type(v).__name__)


def _clip(text: str, limit: int = 200) -> str:
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _show(v, limit: int = 60) -> str:
    text = repr(v) if not isinstance(v, (dict, list)) else _type_name(v)
    return text if len(text) <= limit else text[:limit - 3] + "..."


class _DuplicateKey(Exception):
    pass


def _unique_loader():
    import yaml

    class Loader(yaml.SafeLoader):
        """PyYAML's safe loader, refusing a key given twice in one mapping (the later one would
        silently win)."""

        def construct_mapping(self, node, deep=False):
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    dup = key in seen
                except TypeError:  # an unhashable key: PyYAML's own error
                    break
                if dup:
                    raise _DuplicateKey(f"line {key_node.start_mark.line + 1}: the key {key!r} given twice in "
                                        "one mapping (expected each parameter once)")
                seen.add(key)
            return super().construct_mapping(node, deep=deep)

    return Loader


# ------------------------------------------------------------------------------------ dumping


def to_dict(params: MissionParams) -> dict:
    """Every parameter as plain data (tuples as lists), as ``from_dict`` reads it back."""
    def walk(obj, path):
        out = {}
        for f in dataclasses.fields(obj):
            key = _key(path, f.name)
            if not f.init or key in NOT_PARAMETERS:
                continue
            v = getattr(obj, f.name)
            out[f.name] = walk(v, key) if dataclasses.is_dataclass(v) else _plain(v)
        return out

    return walk(params, "")


def _plain(v):
    return [_plain(x) for x in v] if isinstance(v, (tuple, list)) else v


def dump(params: MissionParams | None = None, *, comments: bool = True) -> str:
    """The parameter file of ``params`` (default: the mission's): every parameter, one a line,
    with a comment (unit, meaning) where the code has one."""
    params = params or MissionParams()
    out = [HEADER] if comments else []
    _dump_node(params, "", 0, out, comments)
    return "\n".join(out).rstrip("\n") + "\n"


def _dump_node(obj, path: str, depth: int, out: list[str], comments: bool) -> None:
    cls = type(obj)
    docs = field_docs(cls)
    pad = "  " * depth
    for f in dataclasses.fields(cls):
        key = _key(path, f.name)
        if not f.init or key in NOT_PARAMETERS:
            continue
        v = getattr(obj, f.name)
        doc = docs.get(f.name) if comments else None
        if dataclasses.is_dataclass(v):
            sub = doc or _class_summary(type(v))
            out.append(f"{pad}{f.name}:" + (f"  # {sub}" if comments and sub else ""))
            _dump_node(v, key, depth + 1, out, comments)
        else:
            out.append(f"{pad}{f.name}: {_scalar(v)}" + (f"  # {doc}" if doc else ""))


def _scalar(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        r = repr(v)
        if "e" in r and "." not in r:  # YAML 1.1 (PyYAML) reads 1e-05 as a string
            r = r.replace("e", ".0e")
        return r
    if isinstance(v, str):
        import json

        return json.dumps(v)
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    raise TypeError(f"no YAML form for {v!r}")  # pragma: no cover


def _class_summary(cls) -> str:
    doc = inspect.getdoc(cls) or ""
    if doc.startswith(cls.__name__ + "("):  # the dataclass's generated signature
        return ""
    first = doc.split("\n\n")[0].replace("\n", " ").strip()
    return _tidy(first.split(". ")[0].rstrip(".")) if first else ""


def field_docs(cls) -> dict[str, str]:
    """Each field's description from the code: its ``#:`` comment above or ``#`` comment beside
    it in the class body, else its entry in the docstring's ``Args:`` / ``Attributes:``."""
    out = _docstring_args(inspect.getdoc(cls) or "")
    try:
        src = inspect.getsource(cls)
    except (OSError, TypeError):  # pragma: no cover - no source
        return out
    names = {f.name for f in dataclasses.fields(cls)}
    lines = src.splitlines()
    comments: dict[int, str] = {}
    try:
        for tok in tokenize.generate_tokens(io.StringIO(src).readline):
            if tok.type == tokenize.COMMENT:
                comments[tok.start[0]] = tok.string
    except (tokenize.TokenError, IndentationError):  # pragma: no cover
        return out
    for i, line in enumerate(lines, start=1):
        stripped = line.strip()
        name = stripped.split(":", 1)[0].strip() if ":" in stripped else ""
        if name not in names or not line.startswith("    ") or line.startswith("     "):
            continue
        text = None
        c = comments.get(i)
        if c is not None and not stripped.startswith("#"):
            text = c.lstrip("#").strip()
            if text.startswith("type:"):
                text = None
        if text is None:  # a block of #: lines just above
            above, j = [], i - 1
            while j >= 1 and lines[j - 1].strip().startswith("#:"):
                above.insert(0, lines[j - 1].strip()[2:].strip())
                j -= 1
            text = " ".join(above) or None
        if text:
            out[name] = text
    return {k: _tidy(v) for k, v in out.items()}


def _docstring_args(doc: str) -> dict[str, str]:
    out: dict[str, str] = {}
    section, current = False, None
    for line in doc.splitlines():
        s = line.strip()
        if s in ("Args:", "Attributes:", "Parameters:"):
            section, current = True, None
            continue
        if not section:
            continue
        if not s:
            current = None
            continue
        indent = len(line) - len(line.lstrip())
        head, sep, rest = s.partition(":")
        names = [h.strip() for h in head.split(",")]
        if sep and indent <= 4 and all(n.isidentifier() for n in names):
            for n in names:
                out[n] = rest.strip()
            current = names
        elif current is not None:
            for n in current:
                out[n] += " " + s
        elif indent == 0:
            section = False
    return out


def _tidy(text: str, limit: int = 110) -> str:
    text = re.sub(r":(class|func|meth|attr):`~?([^`]+)`", r"\2", " ".join(text.split())).replace("``", "")
    return text if len(text) <= limit else text[:limit - 3].rsplit(" ", 1)[0] + " ..."


@functools.cache
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)
