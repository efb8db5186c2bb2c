"""``mission eval`` at scale: results streamed to JSONL, ``--resume``, the engines (local processes,
Ray), ``--junit`` and ``--json``.

The missions here are real and short: the 4 m x 3 m box world with a 3 s time budget, where the
mission ends with "time budget exceeded (gargamel not found yet)" after a few seconds of wall time.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from mission.cli import main
from mission.commands.common import InputError
from mission.engines import EngineUnavailable, check_engine, run_jobs
from mission.results import (ResultsError, ResultsWriter, job_key, plan_resume, read_results, write_junit)

ROOT = Path(__file__).resolve().parents[2]


def _job(seed, noise="default", faults="none", world="generated", kind="eval"):
    return {"kind": kind, "world": world, "seed": seed, "noise": noise, "faults": faults}


def _rc(argv):
    """``main``'s exit status (argparse's own errors leave by SystemExit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def _line(job, **report):
    return json.dumps({"job": job, "report": {"seed": job["seed"], "success": True, "reason": "ok", **report}}) + "\n"


@pytest.fixture
def tiny_world(tmp_path):
    """The box world with a 3 s time budget: a real mission of a few seconds."""
    from simworlds import box_world_doc, write_world

    return write_world(tmp_path / "tiny", box_world_doc(time_budget=3.0))


# ------------------------------------------------------------------------------------------ the key


def test_the_key_holds_every_part_of_the_job_and_ignores_field_order():
    base = _job(3)
    assert job_key(base) == job_key(dict(reversed(list(base.items()))))
    others = [_job(4), _job(3, noise="harsh"), _job(3, faults="mild"), _job(3, world="/w/world.yaml"),
              _job(3, kind="matrix"), {**base, "cell": "nominal"}]
    keys = {job_key(j) for j in others}
    assert len(keys) == len(others) and job_key(base) not in keys


# ------------------------------------------------------------------------------------------ reading and writing


def test_a_cut_last_line_is_ignored_and_truncated_before_appending(tmp_path):
    path = tmp_path / "r.jsonl"
    whole = _line(_job(1)) + _line(_job(2))
    path.write_text(whole + _line(_job(3))[:25])  # killed while writing seed 3's line
    records, good_end, dropped = read_results(path)
    assert [r["job"]["seed"] for r in records] == [1, 2] and dropped and good_end == len(whole.encode())
    with ResultsWriter(path, resume_at=good_end) as w:
        w.add(_job(3), {"seed": 3, "success": False, "reason": "lost"})
    records, _, dropped = read_results(path)
    assert [r["job"]["seed"] for r in records] == [1, 2, 3] and not dropped
    assert records[2]["report"]["reason"] == "lost"
    assert path.read_text().count("\n") == 3 and path.read_text().endswith("\n")


def test_a_complete_last_line_without_its_newline_is_kept(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_text(_line(_job(1)) + _line(_job(2)).rstrip("\n"))
    records, good_end, dropped = read_results(path)
    assert len(records) == 2 and not dropped
    with ResultsWriter(path, resume_at=good_end) as w:
        w.add(_job(3), {"seed": 3, "success": True, "reason": "ok"})
    assert [r["job"]["seed"] for r in read_results(path)[0]] == [1, 2, 3]


def test_a_bad_line_before_the_end_is_an_error_and_a_duplicate_counts_once(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_text(_line(_job(1)) + "not json\n" + _line(_job(2)))
    with pytest.raises(ResultsError, match="line 2: not a JSON object"):
        read_results(path)
    path.write_text(_line(_job(1)) + json.dumps({"job": {"seed": 1}, "report": {}}) + "\n" + _line(_job(2)))
    with pytest.raises(ResultsError, match="line 2: job without kind, world, noise, faults"):
        read_results(path)
    path.write_text(_line(_job(1), reason="first") + _line(_job(1), reason="second") + "\n\n")
    records, _, dropped = read_results(path)
    assert [r["report"]["reason"] for r in records] == ["first"] and not dropped


def test_a_new_results_file_is_never_written_over(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_text(_line(_job(1)))
    with pytest.raises(FileExistsError):
        ResultsWriter(path)
    assert read_results(path)[0][0]["job"] == _job(1)


# ------------------------------------------------------------------------------------------ what a resume runs


def test_resume_skips_the_finished_jobs_and_refuses_foreign_ones(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_text(_line(_job(1)) + _line(_job(3)) + _line(_job(2))[:10])
    jobs = [_job(s) for s in (1, 2, 3, 4)]
    finished, pending, good_end = plan_resume(path, True, jobs)
    assert [r["job"]["seed"] for r in finished] == [1, 3] and pending == [_job(2), _job(4)]
    assert good_end == len((_line(_job(1)) + _line(_job(3))).encode())
    with pytest.raises(InputError, match=r"^--resume .*2 of its 2 missions are not jobs of this eval \(first: eval seed 1, "
                                         r"noise default, faults none; this eval's first: eval seed 1, noise harsh"):
        plan_resume(path, True, [_job(s, noise="harsh") for s in (1, 2, 3)])
    with pytest.raises(InputError, match="faults mild"):
        plan_resume(path, True, [_job(s, faults="mild") for s in (1, 2, 3)])
    with pytest.raises(InputError, match="exists"):
        plan_resume(path, False, jobs)  # not resumed: the earlier results are not written over
    with pytest.raises(InputError, match="does not exist"):
        plan_resume(tmp_path / "none.jsonl", True, jobs)
    with pytest.raises(InputError, match="^--resume: expected --jsonl FILE or -o FILE"):
        plan_resume(None, True, jobs)


# ------------------------------------------------------------------------------------------ JUnit


def test_junit_has_one_testcase_per_mission_and_the_failures_reasons(tmp_path):
    path = tmp_path / "j.xml"
    write_junit(path, "mission eval", [
        {"classname": "mission.eval", "name": "seed 1", "time": 12.5, "reason": None},
        {"classname": "mission.eval", "name": "seed 2", "time": 3.0, "reason": "time budget exceeded (x)"},
        {"classname": "mission.eval", "name": "seed 3", "time": None, "reason": "crash: ValueError: a\x01b", "crash": True}])
    suite = ET.parse(path).getroot().find("testsuite")
    assert suite.get("tests") == "3" and suite.get("failures") == "2"
    cases = suite.findall("testcase")
    assert [c.get("name") for c in cases] == ["seed 1", "seed 2", "seed 3"] and cases[0].get("time") == "12.500"
    assert cases[0].find("failure") is None
    assert cases[1].find("failure").get("message") == "time budget exceeded (x)"
    assert cases[2].find("failure").get("type") == "crash" and "\\x01" in cases[2].find("failure").text


# ------------------------------------------------------------------------------------------ engines


def test_the_local_engine_yields_every_result_once():
    jobs = [(2, k) for k in range(6)]
    got = list(run_jobs(pow, jobs, engine="local", workers=2))
    assert sorted(got) == [((2, k), 2 ** k) for k in range(6)]
    assert list(run_jobs(pow, [], engine="local")) == []


def test_engine_checks():
    with pytest.raises(ValueError, match="unknown engine 'dask'"):
        check_engine("dask")
    with pytest.raises(ValueError, match="only for the ray engine"):
        check_engine("local", "127.0.0.1:6379")


def test_ray_not_installed_is_unavailable(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError, as without Ray
    with pytest.raises(EngineUnavailable, match=r'pip install "\.\[ray\]"'):
        check_engine("ray")


# ------------------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize("extra, words", [
    (["--engine", "dask"], ["--engine", "invalid choice"]),
    (["--address", "127.0.0.1:6379"], ["--address 127.0.0.1:6379", "only with --engine ray"]),
    (["--resume"], ["--resume", "expected --jsonl FILE or -o FILE"]),
    (["--resume", "--jsonl", "none.jsonl"], ["--resume", "does not exist"]),
    (["--worlds", "none.yaml"], ["--worlds none.yaml", "not found"]),
    (["--worlds", "a.yaml,,b.yaml"], ["--worlds", "without empty items"]),
    (["-o", "e.jsonl"], ["-o e.jsonl", "its results file would be itself"]),
    (["-o", "e.json", "--jsonl", "e.json"], ["--jsonl e.json", "the same file as -o"]),
    (["--jsonl", "e.jsonl", "--junit", "e.jsonl"], ["--jsonl e.jsonl", "the same file as --junit"]),
    (["--engine", "ray", "--address", " "], ["--address", "empty address"]),
])
def test_bad_eval_arguments_one_line_exit_2_nothing_written(extra, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _rc(["eval", "--seeds", "1-2"] + extra) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mission: error: ") and "\n" not in err
    for w in words:
        assert w in err, (w, err)
    assert list(tmp_path.iterdir()) == []


def test_engine_ray_without_ray_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    assert main(["eval", "--seeds", "1", "--engine", "ray", "-o", str(tmp_path / "e.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mission: error: --engine ray: Ray is not installed") and "\n" not in err
    assert list(tmp_path.iterdir()) == []


def test_an_existing_results_file_is_refused_without_resume_and_foreign_on_resume(tmp_path, capsys):
    jsonl = tmp_path / "e.jsonl"
    jsonl.write_text(_line(_job(1)))
    before = jsonl.read_bytes()
    assert main(["eval", "--seeds", "1-2", "-o", str(tmp_path / "e.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert f"--jsonl {jsonl}: exists" in err and "--resume" in err and "\n" not in err
    assert main(["eval", "--seeds", "1-2", "--noise", "none", "-o", str(tmp_path / "e.json"), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"mission: error: --resume {jsonl}: 1 of its 1 missions are not jobs of this eval") and "\n" not in err
    assert jsonl.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["e.jsonl"]


# ------------------------------------------------------------------------------------------ the fault matrix


def fake_cell(cell, spec, seed, noise, world_path):
    """Stands in for a mission in the matrix (the matrix's bookkeeping is under test here)."""
    return {"cell": cell, "seed": seed, "success": cell == "nominal", "reason": "ok" if cell == "nominal" else "lost",
            "sim_time_s": 100.0 + seed, "stopped_by_run_loop": False, "recoveries": {"counts": {}},
            "faults": {"spec": spec, "counts": {}}}


def test_the_matrix_streams_and_resumes_with_more_seeds(tmp_path, capsys):
    import argparse

    from rich.console import Console

    from mission.fault_matrix import run_matrix

    def args(**kw):
        return argparse.Namespace(cells="kidnap", keep_worlds=None, jobs=2, noise="none", output=str(tmp_path / "m.json"),
                                  jsonl=None, resume=False, engine="local", address=None, json=False,
                                  junit=str(tmp_path / "m.xml"), **kw)

    assert run_matrix(args(), [1, 2], Console(stderr=True), runner=fake_cell) == 0
    assert len(read_results(tmp_path / "m.jsonl")[0]) == 4
    a = args()
    a.resume = True
    assert run_matrix(a, [1, 2, 3], Console(stderr=True), runner=fake_cell) == 0
    records = read_results(tmp_path / "m.jsonl")[0]
    keys = [(r["job"]["cell"], r["job"]["seed"]) for r in records]
    assert sorted(keys) == sorted((c, s) for c in ("nominal", "kidnap") for s in (1, 2, 3)) and len(set(keys)) == 6
    assert (tmp_path / "m.jsonl").read_text().count("\n") == 6  # the first four were not run again
    doc = json.loads((tmp_path / "m.json").read_text())
    assert (doc["run_now"], doc["resumed"]) == (2, 4)
    cells = {c["cell"]: c for c in doc["cells"]}
    assert cells["nominal"]["missions"] == 3 and cells["kidnap"]["successes"] == 0
    assert len(ET.parse(tmp_path / "m.xml").getroot().find("testsuite").findall("testcase")) == 6


# ------------------------------------------------------------------------------------------ real missions


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def _complete_lines(path: Path) -> int:
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def test_a_killed_eval_resumes_with_every_mission_exactly_once(tiny_world, tmp_path):
    """Kill -9 an eval of three short missions after its first result, cut a line as a kill in the
    middle of a write would, resume: each mission once in the JSONL, the summary counts all three."""
    out = tmp_path / "e.json"
    jsonl = tmp_path / "e.jsonl"  # the default: beside -o
    argv = [sys.executable, "-m", "mission", "eval", "--worlds", str(tiny_world), "--seeds", "1-3", "--jobs", "1",
            "--noise", "none", "--no-recordings", "-o", str(out)]
    proc = subprocess.Popen(argv, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while _complete_lines(jsonl) < 1 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the eval and its worker process
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read()
    first = read_results(jsonl)[0]
    assert 1 <= len(first) < 3 and not out.exists()
    done = {r["job"]["seed"] for r in first}
    cut = next(s for s in (1, 2, 3) if s not in done)
    with open(jsonl, "ab") as f:  # a line cut short by the kill, for a job that did not finish
        f.write(_line(_job(cut, noise="none", world=str(tiny_world.resolve())))[:40].encode())

    res = subprocess.run(argv + ["--resume", "--json"], env=_env(), capture_output=True, text=True, timeout=300)
    assert res.returncode == 1, res.stderr  # every mission fails (the time budget): exit 1, not an error
    summary = json.loads(res.stdout)
    records, _, dropped = read_results(jsonl)
    assert not dropped and jsonl.read_text().count("\n") == 3
    assert sorted(r["job"]["seed"] for r in records) == [1, 2, 3]
    assert all(r["job"] == _job(r["job"]["seed"], noise="none", world=str(tiny_world.resolve())) for r in records)
    assert (summary["missions"], summary["resumed"], summary["run_now"]) == (3, len(first), 3 - len(first))
    assert summary["failure_reasons"] == {"time budget exceeded": 3} and summary["missions_per_hour"] > 0
    doc = json.loads(out.read_text())
    assert [r["seed"] for r in doc["reports"]] == [1, 2, 3] and doc["summary"]["missions"] == 3
    assert all(r["sim_time_s"] >= 3.0 for r in doc["reports"])

    again = subprocess.run(argv + ["--resume", "--json"], env=_env(), capture_output=True, text=True, timeout=120)
    assert json.loads(again.stdout)["run_now"] == 0 and jsonl.read_text().count("\n") == 3  # nothing left to run


def test_ray_runs_the_same_missions_as_the_local_engine(tiny_world, tmp_path, capsys):
    pytest.importorskip("ray")
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    common = ["eval", "--worlds", str(tiny_world), "--seeds", "1-2", "--jobs", "2", "--no-recordings", "--json"]
    assert main(common + ["--jsonl", str(tmp_path / "local.jsonl")]) == 1
    summaries = [json.loads(capsys.readouterr().out)]
    assert main(common + ["--engine", "ray", "--jsonl", str(tmp_path / "ray.jsonl"),
                          "--junit", str(tmp_path / "ray.xml")]) == 1
    summaries.append(json.loads(capsys.readouterr().out))  # stdout holds the summary alone
    assert [s["engine"] for s in summaries] == ["local", "ray"] and all(s["missions"] == 2 for s in summaries)

    def figures(name):
        return sorted((r["job"]["seed"], r["report"]["success"], r["report"]["reason"], r["report"]["sim_time_s"])
                      for r in read_results(tmp_path / name)[0])

    local, ray_ = figures("local.jsonl"), figures("ray.jsonl")
    assert [f[0] for f in local] == [1, 2] and local == ray_
    cases = ET.parse(tmp_path / "ray.xml").getroot().find("testsuite").findall("testcase")
    assert sorted(c.get("name") for c in cases) == ["tiny seed 1", "tiny seed 2"]
    assert all(c.find("failure").get("message").startswith("time budget exceeded") for c in cases)
