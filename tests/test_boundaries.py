"""The dependency direction of DESIGN.md, checked on the source (every import statement)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("mission", "story", "behaviours", "perception", "navigation", "sim", "robot_api")
THIRD_PARTY_ALGO = {"numpy", "scipy", "cv2", "skimage", "networkx", "numba"}
STDLIB = set(sys.stdlib_module_names)

# what each package may import, besides the standard library
ALLOWED = {
    "robot_api": {"numpy", "robot_api"},  # the neutral layer: nothing else of ours
    "navigation": THIRD_PARTY_ALGO | {"navigation", "yaml", "robot_api"},
    "perception": THIRD_PARTY_ALGO | {"perception", "robot_api"},
    "behaviours": THIRD_PARTY_ALGO | {"behaviours", "navigation", "perception", "py_trees", "robot_api"},
    # the story's domain (the node library, the tree files): never the simulator nor the application
    "story": THIRD_PARTY_ALGO | {"story", "behaviours", "navigation", "perception", "py_trees", "robot_api"},
    "sim": THIRD_PARTY_ALGO | {"sim", "pybullet", "pybullet_data", "yaml", "robot_api", "navigation.grid"},
    "mission": None,  # the top: may import anything
}


def imports(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module, node.lineno


def allowed(pkg: str, module: str) -> bool:
    rule = ALLOWED[pkg]
    if rule is None:
        return True
    top = module.split(".")[0]
    if top in STDLIB or top == "__future__":
        return True
    if top in PACKAGES and top != pkg:  # another of our packages: only the listed modules
        return module in rule or top in rule
    return top in rule


def test_every_import_respects_the_dependency_direction():
    bad = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            for module, line in imports(path):
                if not allowed(pkg, module):
                    bad.append(f"{path.relative_to(ROOT)}:{line}: {module}")
    assert not bad, "imports that break DESIGN.md's dependency direction:\n" + "\n".join(bad)


def test_the_checker_catches_a_violation():
    assert not allowed("perception", "pybullet")
    assert not allowed("navigation", "perception.faces")
    assert not allowed("sim", "perception.types") and not allowed("sim", "perception.faces")
    assert not allowed("robot_api", "navigation.grid") and not allowed("robot_api", "perception")
    assert not allowed("sim", "behaviours.services")
    assert not allowed("sim", "navigation.lattice")
    assert not allowed("behaviours", "sim.simulator")
    assert not allowed("story", "sim.simulator") and not allowed("story", "mission.run")
    assert not allowed("story", "pybullet") and allowed("story", "behaviours.nodes")
    assert allowed("sim", "navigation.grid") and allowed("behaviours", "navigation.grid")


def test_robot_side_imports_without_pybullet():
    code = ("import sys, robot_api.protocol, robot_api.messages, navigation.grid\n"
            "import importlib, pkgutil\n"
            "for pkg in ('story', 'behaviours', 'perception', 'navigation', 'robot_api'):\n"
            "    m = importlib.import_module(pkg)\n"
            "    for info in pkgutil.walk_packages(m.__path__, pkg + '.'):\n"
            "        importlib.import_module(info.name)\n"
            "assert 'pybullet' not in sys.modules, 'robot side pulled in pybullet'\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def _module_graph():
    import networkx as nx

    mods = {}
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    g = nx.DiGraph()
    g.add_nodes_from(mods)
    for name, path in mods.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):  # function-level imports included
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for t in targets:
                if t in mods and t != name:
                    g.add_edge(name, t)
    return g


def test_no_import_circles_between_modules():
    import networkx as nx

    cycles = sorted(" -> ".join(c + [c[0]]) for c in nx.simple_cycles(_module_graph()))
    assert not cycles, "import circles (function-level imports included):\n" + "\n".join(cycles)


def test_the_circle_check_sees_function_level_imports():
    g = _module_graph()
    assert g.has_edge("sim.simulator", "sim.robot")  # a function-level import in Simulation
    assert g.has_edge("mission.cli", "mission.commands.run")


#: Private (underscore) modules imported from outside their package, and why.
PRIVATE_MODULE_USERS = {
    ("mission/bench/mission.py", "sim._bullet"): "the profiler wraps pybullet's own calls to time them",
}


def private_imports(path: Path):
    """(what, line) for each import of a private name or module of ours from another module:
    ``from a.b import _c``, ``import a._b`` or ``from a._b import c`` outside package ``a``."""
    rel = path.relative_to(ROOT).as_posix()
    own_pkg = rel.split("/")[0]
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            mod = node.module
            if mod.split(".")[0] not in PACKAGES:
                continue
            for a in node.names:
                sub = ROOT.joinpath(*mod.split("."), a.name)
                own_private_module = mod.split(".")[0] == own_pkg and (sub.with_suffix(".py").exists() or sub.is_dir())
                if a.name.startswith("_") and not own_private_module:
                    yield f"from {mod} import {a.name}", node.lineno
            private_mod = any(part.startswith("_") for part in mod.split(".")[1:])
            if private_mod and mod.split(".")[0] != own_pkg and (rel, mod) not in PRIVATE_MODULE_USERS:
                yield f"from {mod} import ...", node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] in PACKAGES and any(p.startswith("_") for p in parts[1:]) and parts[0] != own_pkg \
                        and (rel, a.name) not in PRIVATE_MODULE_USERS:
                    yield f"import {a.name}", node.lineno


def test_no_private_name_is_imported_across_modules():
    bad = [f"{p.relative_to(ROOT)}:{line}: {what}"
           for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))
           for what, line in private_imports(p)]
    assert not bad, "\n".join(bad)


def test_the_private_import_check_catches_one(tmp_path, monkeypatch):
    fake = ROOT / "mission" / "_probe_private_import.py"
    try:
        fake.write_text("from behaviours.nodes import _declare\nfrom sim._bullet import pb\n")
        found = [w for w, _ in private_imports(fake)]
    finally:
        fake.unlink()
    assert found == ["from behaviours.nodes import _declare", "from sim._bullet import ..."]


#: The test kit and the substitution it applies: installed for users' tests, which must run
#: without the simulator; they may import what the robot side does, and mission's own modules.
KIT_MODULES = ("mission/testing", "mission/substitute.py")
KIT_FORBIDDEN = ("sim", "pybullet", "pybullet_data")


def kit_imports_of_the_simulator(paths) -> list[str]:
    """``path:line: module`` for each import (function-level ones too) of the simulator in
    ``paths``. What the kit imports in turn is checked at run time (``tests/test_testkit.py``:
    ``sys.modules`` after importing it)."""
    bad = []
    for path in paths:
        for module, line in imports(path):
            top = module.split(".")[0]
            if top in KIT_FORBIDDEN:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {module}")
    return bad


def _kit_files():
    for m in KIT_MODULES:
        p = ROOT / m
        yield from (sorted(p.rglob("*.py")) if p.is_dir() else [p])


def test_the_test_kit_imports_no_simulator():
    files = list(_kit_files())
    assert len(files) >= 5, files
    bad = kit_imports_of_the_simulator(files)
    assert not bad, "the test kit (mission.testing) imports the simulator:\n" + "\n".join(bad)


def test_the_kit_check_catches_a_simulator_import():
    probe = ROOT / "mission" / "testing" / "_probe_sim_import.py"
    try:
        probe.write_text("def f():\n    from sim.simulator import Simulation\n")
        assert kit_imports_of_the_simulator([probe]) == ["mission/testing/_probe_sim_import.py:2: sim.simulator"]
    finally:
        probe.unlink()
