"""Shared fixtures: a small valid world (inline grid), a writer for world files, and the web view's (a short default mission, a headless Chromium)."""

from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import mission.testing.plugin as _kit_plugin


def pytest_configure(config):
    """The test kit's fixtures (``mission.testing.plugin``): installed, its entry point registers
    them; from a checkout on PYTHONPATH (not installed) this does."""
    if not config.pluginmanager.is_registered(_kit_plugin):
        config.pluginmanager.register(_kit_plugin, "mission_testing")

#: The real ROS maps shipped next to the repository (may be absent in a bare checkout).
SHARED_MAPS = Path(__file__).resolve().parents[1].parent / "shared" / "maps"


def room_rows(cols: int = 80, rows: int = 60, thick: int = 2) -> str:
    """A rectangular room: `thick` wall cells on every side, free inside, as inline grid rows."""
    wall = "#" * cols
    inner = "#" * thick + "." * (cols - 2 * thick) + "#" * thick
    lines = [wall] * thick + [inner] * (rows - 2 * thick) + [wall] * thick
    return "\n".join(lines) + "\n"


# A 4 m x 3 m room at 0.05 m, origin (-2, -1.5): walls 0.1 m thick, so the inner wall surfaces are
# x = -1.9, x = 1.9, y = -1.4 and y = 1.4.
SMALL_WORLD = {
    "format": 1,
    "name": "small-room",
    "grid": {"resolution": 0.05, "origin": [-2.0, -1.5, 0.0], "rows": room_rows()},
    "robot": {"start": {"x": -0.8, "y": -0.6, "yaw": 0.0}},
    "people": [
        {"name": "gargamel", "face": 12, "at": {"x": 0.0, "y": 1.2}, "role": "gargamel",
         "prefers": {"hair_length": "long", "hair_colour": "dark"}},
        {"name": "anna", "face": 40, "at": {"x": -1.7, "y": 0.3},
         "hair": {"length": "long", "colour": "dark"}, "favourite_colour": "green", "will_marry": True},
        {"name": "berta", "face": 41, "at": {"x": 1.7, "y": 0.3},
         "hair": {"length": "short", "colour": "bright"}, "favourite_colour": "red", "will_marry": False},
    ],
    "rings": [
        {"colour": "green", "at": {"x": 1.0, "y": -1.2}},
        {"colour": "red", "at": {"x": -1.0, "y": 1.2}},
    ],
    "cylinders": [
        {"colour": "green", "at": {"x": 0.5, "y": -0.4}},
        {"colour": "white", "at": {"x": 0.5, "y": 0.45}},
    ],
    "posters": [
        {"image": "nonface:7", "at": {"x": 1.0, "y": 1.2}},
        {"image": "ring:red", "at": {"x": -1.0, "y": -1.2}},
    ],
}


@pytest.fixture
def world_doc() -> dict:
    """A fresh deep copy of SMALL_WORLD, free to mutate."""
    return copy.deepcopy(SMALL_WORLD)


@pytest.fixture
def write_world(tmp_path):
    """``write_world(doc, name="world.yaml") -> Path``: dump a world mapping (or raw text) into tmp_path."""

    def write(doc, name: str = "world.yaml") -> Path:
        path = tmp_path / name
        text = doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False)
        path.write_text(text)
        return path

    return write


# --- the web view's tests (tests/mission/test_web_*.py): a short real mission on the default world
# (recorded once per test session), the default world with a short budget as a file, a headless Chromium

REPO = Path(__file__).resolve().parents[1]
SHORT_BUDGET = 45.0  # s: localized, the tour planned, a well and a ring confirmed, then the budget ends it


@pytest.fixture(scope="session")
def short_default_world(tmp_path_factory) -> Path:
    """The bundled default world, its time budget cut to ``SHORT_BUDGET`` (the rest unchanged)."""
    from sim.assets import default_world_path

    src = default_world_path()
    out = tmp_path_factory.mktemp("short-default")
    for f in src.parent.iterdir():
        if f.is_file():
            shutil.copy(f, out / f.name)
    doc = yaml.safe_load(src.read_text())
    doc["time_budget"] = SHORT_BUDGET
    (out / src.name).write_text(yaml.safe_dump(doc, sort_keys=False))
    return out / src.name


@pytest.fixture(scope="session")
def short_default_report(short_default_world, tmp_path_factory) -> Path:
    """``mission run --report DIR`` on the short default world (a real run: 45 s simulated):
    DIR with flight.mcap and view.html."""
    out = tmp_path_factory.mktemp("short-default-report")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    res = subprocess.run([sys.executable, "-m", "mission", "run", "--world", str(short_default_world),
                          "--report", str(out), "--quiet"], capture_output=True, text=True, env=env, timeout=900)
    assert res.returncode in (0, 1), res.stderr[-2000:]
    assert (out / "flight.mcap").is_file() and (out / "view.html").is_file(), res.stderr[-2000:]
    return out


def _chromium() -> tuple[str, str] | None:
    binary = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    driver = shutil.which("chromedriver")
    return (binary, driver) if binary and driver else None


@pytest.fixture(scope="session")
def browser():
    """Headless Chromium from the system's packages driven by Selenium; a clean skip without them."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed (pip install -e '.[test]')")
    found = _chromium()
    if found is None:
        pytest.skip("no chromium and chromedriver on PATH (apt-get install chromium chromium-driver)")
    opts = Options()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1600,1000",
              "--hide-scrollbars"):
        opts.add_argument(a)
    opts.binary_location = found[0]
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        driver = webdriver.Chrome(service=Service(found[1]), options=opts)
    except Exception as exc:  # noqa: BLE001 - a browser that will not start here: say why, skip
        pytest.skip(f"chromium would not start: {str(exc).splitlines()[0]}")
    yield driver
    driver.quit()


_MEASURED = pytest.StashKey[list]()


@pytest.fixture
def measured(request):
    """``measured(line)``: a figure a test measured (a stress test's run count and worst delay),
    shown in the session's summary, so CI's output carries it (pytest hides a passing test's prints)."""
    lines = request.config.stash.setdefault(_MEASURED, [])
    return lambda line: lines.append(f"{request.node.name}: {line}")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    lines = config.stash.get(_MEASURED, [])
    if lines:
        terminalreporter.section("measured by the tests")
        for line in lines:
            terminalreporter.write_line(line)
