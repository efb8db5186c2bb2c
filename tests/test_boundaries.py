"""The dependency direction of DESIGN.md, checked on the source (every import statement)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("mission", "behaviours", "perception", "navigation", "sim")
THIRD_PARTY_ALGO = {"numpy", "scipy", "cv2", "skimage", "networkx", "numba"}
STDLIB = set(sys.stdlib_module_names)

# what each package may import, besides the standard library
ALLOWED = {
    "navigation": THIRD_PARTY_ALGO | {"navigation", "yaml"},
    "perception": THIRD_PARTY_ALGO | {"perception"},
    "behaviours": THIRD_PARTY_ALGO | {"behaviours", "navigation", "perception", "py_trees"},
    "sim": THIRD_PARTY_ALGO | {"sim", "pybullet", "pybullet_data", "yaml", "perception.types", "navigation.grid"},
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
    assert not allowed("navigation", "perception.types")
    assert not allowed("sim", "behaviours.robot")
    assert not allowed("sim", "navigation.lattice")
    assert not allowed("behaviours", "sim.simulator")
    assert allowed("sim", "navigation.grid") and allowed("behaviours", "navigation.grid")


def test_robot_side_imports_without_pybullet():
    code = ("import sys, behaviours.robot, perception.types, navigation.grid\n"
            "import importlib, pkgutil\n"
            "for pkg in ('behaviours', 'perception', 'navigation'):\n"
            "    m = importlib.import_module(pkg)\n"
            "    for info in pkgutil.walk_packages(m.__path__, pkg + '.'):\n"
            "        importlib.import_module(info.name)\n"
            "assert 'pybullet' not in sys.modules, 'robot side pulled in pybullet'\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
