"""An evaluation's results as a JSONL file, one line per finished mission, and its JUnit XML.

Every line is one JSON object ``{"job": {...}, "report": {...}}``, written as the mission ends
(flushed and fsync'd: a kill loses at most the mission running). ``job`` says which mission it
was: ``kind`` (``eval`` or ``matrix``), ``world`` (``generated``: the generated world of the seed;
else the world file's absolute path), ``seed``, ``noise``, ``faults`` (the fault spec) and, in
the matrix, ``cell``. The whole ``job`` object is the key: a resumed evaluation skips exactly the
jobs whose key has a line, so a resume with other options never takes a mission for another.

A last line cut short by a kill is not a result: reading ignores it, and continuing the file
truncates it first (its job runs again). A bad line anywhere else is an error: the file is not
an evaluation's.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

JOB_FIELDS = ("kind", "world", "seed", "noise", "faults")


class ResultsError(Exception):
    """A results file that cannot be read as an evaluation's JSONL."""


def job_key(job: dict) -> str:
    """The key of a job: its whole job object, canonical (sorted keys, no spaces)."""
    return json.dumps(job, sort_keys=True, separators=(",", ":"))


def describe(job: dict) -> str:
    """A job in words, for messages: ``seed 3, noise default, faults none``."""
    world = "" if job.get("world") == "generated" else f"world {job.get('world')}, "
    cell = f"cell {job['cell']}, " if "cell" in job else ""
    params = f", params {job['params']}" if "params" in job else ""
    return (f"{job.get('kind')} {cell}{world}seed {job.get('seed')}, noise {job.get('noise')}, "
            f"faults {job.get('faults')}{params}")


def read_results(path: Path) -> tuple[list[dict], int, bool]:
    """``(records, good_end, dropped)``: the records of the file in order (a later duplicate of a
    key is left out), the byte offset just after the last good line, and whether a cut last line
    was ignored. Raises ``ResultsError`` for a bad line that is not the last one."""
    data = Path(path).read_bytes()
    records, seen = [], set()
    pos = good_end = 0
    dropped = False
    lines = data.split(b"\n")
    for i, raw in enumerate(lines):
        end = pos + len(raw) + (1 if i < len(lines) - 1 else 0)
        if raw.strip():
            try:
                rec = _record(raw)
            except ValueError as exc:
                if any(rest.strip() for rest in lines[i + 1:]):
                    raise ResultsError(f"line {i + 1}: {exc}") from None
                dropped = True  # the last line, cut short by a kill: its job runs again
                break
            key = job_key(rec["job"])
            if key not in seen:
                seen.add(key)
                records.append(rec)
            good_end = end
        pos = end
    return records, good_end, dropped


def _record(raw: bytes) -> dict:
    try:
        rec = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        raise ValueError("not a JSON object (expected one result per line)") from None
    if not isinstance(rec, dict) or not isinstance(rec.get("job"), dict) or not isinstance(rec.get("report"), dict):
        raise ValueError('expected an object with "job" and "report" objects')
    missing = [f for f in JOB_FIELDS if f not in rec["job"]]
    if missing:
        raise ValueError(f"job without {', '.join(missing)}")
    return rec


class ResultsWriter:
    """Appends one line per finished job; every line flushed and fsync'd before ``add`` returns."""

    def __init__(self, path: Path, *, resume_at: int | None = None):
        """A new file (``resume_at`` None; it must not exist), or an existing one continued after
        its last good line (``resume_at``: ``good_end`` from ``read_results``)."""
        self.path = Path(path)
        if resume_at is None:
            self._f = open(self.path, "xb")
        else:
            self._f = open(self.path, "r+b")
            self._f.truncate(resume_at)  # a cut last line goes
            self._f.seek(resume_at)
            if resume_at > 0:
                self._f.seek(resume_at - 1)
                if self._f.read(1) != b"\n":  # a complete last object without its newline
                    self._f.write(b"\n")
            self._sync()

    def add(self, job: dict, report: dict) -> None:
        line = json.dumps({"job": job, "report": report}, separators=(",", ":")) + "\n"
        self._f.write(line.encode())
        self._sync()

    def _sync(self) -> None:
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_junit(path: Path, suite: str, cases: list[dict]) -> None:
    """A JUnit XML file: one ``testcase`` per mission (``classname``, ``name``, ``time`` in seconds of
    wall time, and for a failed one ``reason``; ``crash`` True makes its failure's type ``crash``)."""
    import xml.etree.ElementTree as ET

    failures = sum(1 for c in cases if c.get("reason") is not None)
    total = sum(c.get("time") or 0.0 for c in cases)
    root = ET.Element("testsuites", name=suite, tests=str(len(cases)), failures=str(failures), errors="0",
                      time=f"{total:.3f}")
    ts = ET.SubElement(root, "testsuite", name=suite, tests=str(len(cases)), failures=str(failures), errors="0",
                       skipped="0", time=f"{total:.3f}")
    for c in cases:
        tc = ET.SubElement(ts, "testcase", classname=c["classname"], name=c["name"], time=f"{c.get('time') or 0.0:.3f}")
        if c.get("reason") is not None:
            reason = _xml_text(str(c["reason"]))
            fail = ET.SubElement(tc, "failure", message=reason, type="crash" if c.get("crash") else "mission failed")
            fail.text = reason
    ET.indent(root)
    write_atomic(path, ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n")


def _xml_text(text: str) -> str:
    """Characters XML 1.0 cannot hold (control characters a crash message may carry) escaped."""
    return "".join(ch if ch in "\t\n\r" or ord(ch) >= 0x20 and ch not in "\ufffe\uffff" else repr(ch)[1:-1]
                   for ch in text)


def write_atomic(path: Path, text: str) -> None:
    """The whole file or nothing: written beside it, then renamed over it."""
    path = Path(path)
    part = path.with_name(path.name + ".tmp")
    part.write_text(text)
    part.replace(path)


# ------------------------------------------------------------------------------------------ the driver


def results_path(jsonl: str | None, output: str | None) -> Path | None:
    """The JSONL file: ``--jsonl FILE``, else beside ``-o FILE`` (its name without the suffix plus
    ``.jsonl``), else none."""
    if jsonl is not None:
        return Path(jsonl)
    if output is not None:
        return Path(output).with_suffix(".jsonl")
    return None


def plan_resume(path: Path | None, resume: bool, jobs: list[dict], *, option: str = "--jsonl"):
    """What is left to run: ``(finished records, pending jobs, good_end)``; checks only, writes
    nothing. Without ``resume`` the file must not exist (an earlier evaluation's results are never
    overwritten); with it, the file must be there and hold only jobs of this evaluation."""
    from mission.commands.common import InputError, check_output_file

    if path is None:
        if resume:
            raise InputError("--resume: expected --jsonl FILE or -o FILE (the results file of the eval to continue)")
        return [], list(jobs), 0
    check_output_file(option, str(path))
    if not resume:
        if path.exists():
            raise InputError(f"{option} {path}: exists (the results of an earlier eval): expected --resume to "
                             f"continue it, or another file name")
        return [], list(jobs), 0
    if not path.exists():
        raise InputError(f"--resume: {path} does not exist: expected the results file (JSONL) of an earlier eval")
    try:
        records, good_end, _ = read_results(path)
    except ResultsError as exc:
        raise InputError(f"--resume {path}: {exc}") from None
    except OSError as exc:
        raise InputError(f"--resume {path}: cannot read it ({exc.strerror})") from None
    wanted = {job_key(j) for j in jobs}
    foreign = [r for r in records if job_key(r["job"]) not in wanted]
    if foreign:
        raise InputError(f"--resume {path}: {len(foreign)} of its {len(records)} missions are not jobs of this eval "
                         f"(first: {describe(foreign[0]['job'])}; this eval's first: {describe(jobs[0]) if jobs else 'none'}): expected the options of the eval that wrote it "
                         f"(the same --noise, --faults, --params, --matrix and --cells, and its seeds and worlds among these)")
    done = {job_key(r["job"]) for r in records}
    return records, [j for j in jobs if job_key(j) not in done], good_end


def run_streamed(fn, planned: list[tuple[dict, tuple]], *, path: Path | None, resume_at: int | None, engine: str,
                 workers: int, address: str | None, console, title: str, label) -> list[tuple[dict, dict]]:
    """Run ``fn(*args)`` for every ``(job, args)`` on the engine, each result written to the JSONL
    (when there is one) as it comes, with a progress bar; returns ``(job, report)`` in the order
    they finished. ``label(job, report)`` is the bar's line for a finished one."""
    from contextlib import nullcontext

    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from mission.engines import run_jobs

    by_args = {a: job for job, a in planned}
    if len(by_args) != len(planned):
        raise ValueError("two jobs with the same arguments")
    done = []
    writer = ResultsWriter(path, resume_at=resume_at) if path is not None else nullcontext()
    from mission.logs import progress_enabled

    # the bar on a terminal only, not with -q (mission.logs)
    with writer, Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                          TimeElapsedColumn(), console=console, disable=not progress_enabled()) as bar:
        task = bar.add_task(title, total=len(planned))
        if planned:
            for a, report in run_jobs(fn, list(by_args), engine=engine, workers=workers, address=address):
                job = by_args[a]
                if path is not None:
                    writer.add(job, report)
                done.append((job, report))
                bar.update(task, advance=1, description=str(label(job, report))[:60])
    return done
