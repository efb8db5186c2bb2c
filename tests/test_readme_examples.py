"""The README's "Testing a behaviour" examples run as they are written: every fenced block marked
`python readme-test` becomes a test file in a fresh directory, run by pytest in a fresh interpreter
with the test kit's plugin, and nothing of the simulator may be imported meanwhile."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

from test_testkit import KIT_CONFTEST, SIM_MODULES

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```python readme-test\n(.*?)^```\n", re.S | re.M)


def readme_blocks() -> list[str]:
    return BLOCK.findall((ROOT / "README.md").read_text())


def test_the_readme_has_its_two_examples_under_testing_a_behaviour():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Testing a behaviour"):]
    section = section[:section.index("\n## ", 3)]
    assert len(BLOCK.findall(section)) == len(readme_blocks()) == 2


def test_the_readme_examples_pass_as_written_without_the_simulator(tmp_path):
    blocks = readme_blocks()
    (tmp_path / "conftest.py").write_text(KIT_CONFTEST)
    for i, code in enumerate(blocks):
        (tmp_path / f"test_readme_{i}.py").write_text(code)
    runner = textwrap.dedent(f"""
        import sys, pytest
        rc = pytest.main(["-p", "no:cacheprovider", "-rA", "-s", {str(tmp_path)!r}])
        print("SIMULATOR MODULES:", {SIM_MODULES})
        sys.exit(int(rc))
    """)
    import os

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    res = subprocess.run([sys.executable, "-c", runner], cwd=tmp_path, capture_output=True, text=True, env=env,
                         timeout=600)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-4000:]
    assert re.search(r"\b3 passed\b", out), out[-3000:]  # the behaviour's two tests, the tree's one
    assert "SIMULATOR MODULES: []" in out, out[-2000:]
    assert "'anna said yes' after" in out  # the example prints its tick count
