"""The fuzz's harness: ``mission.cli.main`` run in process, and the check of its one-line error."""

from __future__ import annotations

import contextlib
import copy
import io
import os
import tempfile
import traceback
import warnings

from hypothesis import HealthCheck

from mission.cli import main

from conftest import SMALL_WORLD, room_rows

#: conftest's small room at 0.1 m (the same walls, a quarter of the cells: faster to parse)
SMALL_DOC = copy.deepcopy(SMALL_WORLD)
SMALL_DOC["grid"] = {"resolution": 0.1, "origin": [-2.0, -1.5, 0.0], "rows": room_rows(40, 30, 1)}

#: parameter files that ``--params`` must refuse (``_bases/params/bad-N.yaml``)
BAD_PARAMS = ["run:\n  tick: fast\n", "sim:\n  noise: harsh\n", "nosuch: {}\n", "run: [1\n",
              "services:\n  grid:\n    smooth: 1\n", "services:\n  lattice:\n    headings: 12\n",
              "behaviours:\n  arm:\n    ring_pastt: 0.1\n", "run:\n  tick: 0.1\n  tick: 0.2\n", "- 1\n",
              "run:\n  tick: .inf\n", "services:\n  inflation:\n    inflation_radius: 0.01\n",
              "perception:\n  faces:\n    min_size: [1]\n", "run:\n  grace: -1\n", "\xff\n"]
#: bad --substitute rules files (mission.substitute), each refused in one line before anything runs
BAD_RULES = ["rules: [1\n", "- 1\n", "rulez: {}\n", "mocks: {}\n", "rules: {'type:Approach': nosuch}\n",
             "mocks: {a: {status: SUCESS}}\nrules: {'type:Approach': a}\n", "rules: {'Nobody*': AlwaysSuccess}\n",
             "mocks: {a: {writes: {/no/such: 1}}}\nrules: {'type:Approach': a}\n", "\xff\n"]


FUZZ = dict(deadline=None, derandomize=True, database=None, print_blob=False,
            suppress_health_check=list(HealthCheck))
PREFIX = "mission: error: "
#: warnings Python shows by default (they would be extra stderr lines for a user)
SHOWN = (UserWarning, RuntimeWarning, FutureWarning, SyntaxWarning, BytesWarning, ResourceWarning)


# ------------------------------------------------------------------------------------------ harness


class HeavyWorkStarted(BaseException):
    """A generated argument list reached real work (a mission, a bench, ...): a bug in the test or
    an input check that comes too late. BaseException: nothing in the code under test catches it."""


def call(argv: list[str], *, allow_heavy: bool = False) -> tuple[object, str, str]:
    """Run ``mission.cli.main(argv)`` in process: (exit status, stdout, stderr). A crash becomes
    status 'crash' with its traceback in stderr; shown warnings are appended to stderr. With
    ``allow_heavy`` a valid argv stopped by the guard gives status 'heavy' instead of failing."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, tempfile.TemporaryFile() as fd2:
        warnings.simplefilter("always")
        saved = os.dup(2)  # what C libraries (libpng, ...) write to file descriptor 2 counts too
        os.dup2(fd2.fileno(), 2)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    rc = main(argv)
                except SystemExit as exc:
                    rc = exc.code
                except HeavyWorkStarted:
                    if not allow_heavy:
                        raise
                    rc = "heavy"
                except Exception:  # noqa: BLE001 - a crash is what we look for
                    rc = "crash"
                    err.write(traceback.format_exc())
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        fd2.seek(0)
        text = fd2.read().decode(errors="backslashreplace") + err.getvalue()
    for w in caught:
        if issubclass(w.category, SHOWN):
            text += f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}\n"
    return rc, out.getvalue(), text


def assert_clean_error(rc, out: str, err: str, *, names=(), argv=None) -> str:
    """Exit 2, one stderr line ``mission: error: ...`` naming one of ``names``, nothing else."""
    ctx = f"argv={argv!r}\nstatus={rc!r}\nstdout={out[-2000:]!r}\nstderr={err[-4000:]}"
    assert "Traceback" not in err, ctx
    assert rc == 2, ctx
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), ctx
    line = lines[0]
    assert line.startswith(PREFIX), ctx
    assert len(line) > len(PREFIX) + 8, ctx  # says something
    assert len(line) <= 800, ctx  # one readable line, not a dump
    if names:
        assert any(n in line for n in names), f"the line names none of {names!r}\n{ctx}"
    assert out == "", ctx
    return line


def one_error(argv, capsys) -> str:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2, (rc, out, err)
    assert "Traceback" not in err and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(PREFIX), lines
    return lines[0]
