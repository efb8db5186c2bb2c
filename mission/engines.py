"""Where ``mission eval`` runs its jobs: local processes or Ray tasks, one interface.

``run_jobs(fn, jobs, engine=..., workers=..., address=...)`` calls ``fn(*job)`` for every job (a
tuple of picklable arguments; ``fn`` a module-level function) and yields ``(job, result)`` pairs
in the order they finish, so the caller can store each result at once. Both engines run the same
function on the same arguments: the results do not depend on the engine.

- ``local``: a ``concurrent.futures.ProcessPoolExecutor`` with ``workers`` processes.
- ``ray``: Ray tasks (one CPU each). Without ``address``: a local Ray instance started here with
  ``workers`` CPUs (``ray.init(num_cpus=workers, include_dashboard=False)``, usage statistics
  off), shut down at the end. With ``address``: an existing cluster (``ray.init(address=...)``;
  the project must be installed on its nodes), left running. Ray is an optional extra
  (``pip install ".[ray]"``).
"""

from __future__ import annotations

import os
from typing import Any, Callable, Iterator, Sequence

ENGINES = ("local", "ray")


class EngineUnavailable(Exception):
    """The engine asked for cannot run here (Ray not installed)."""


def check_engine(engine: str, address: str | None = None) -> None:
    """Raise ``ValueError`` for a bad engine or address, ``EngineUnavailable`` when Ray is asked for
    and not installed; before anything runs."""
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}: expected one of {', '.join(ENGINES)}")
    if address is not None and engine != "ray":
        raise ValueError("an address is only for the ray engine")
    if address is not None and not address.strip():
        raise ValueError("empty address: expected host:port, ray://host:port or auto")
    if engine == "ray":
        import importlib

        try:
            importlib.import_module("ray")
        except ImportError:
            raise EngineUnavailable('Ray is not installed: expected `pip install ".[ray]"` (or "ray>=2.9")') from None


def run_jobs(fn: Callable[..., Any], jobs: Sequence[tuple], *, engine: str = "local", workers: int = 2,
             address: str | None = None) -> Iterator[tuple[tuple, Any]]:
    """``(job, fn(*job))`` for every job, as each finishes. An exception raised by ``fn`` (or a
    worker that died) is raised here, after the results that finished before it; the remaining
    jobs are cancelled when the iterator is closed."""
    check_engine(engine, address)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if not jobs:
        return iter(())
    if engine == "local":
        return _local(fn, jobs, workers)
    return _ray(fn, jobs, workers, address)


def _local(fn, jobs, workers):
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from mission.logs import worker_setup

    # the workers are forked with this process's logging: theirs without the live events (-v)
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), initializer=worker_setup)
    try:
        futures = {pool.submit(fn, *job): job for job in jobs}
        for f in as_completed(futures):
            yield futures[f], f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _ray(fn, jobs, workers, address):
    import ray

    started = False
    if not ray.is_initialized():
        if address is None:
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            # worker output stays in Ray's logs: stdout is the summary's (``--json``)
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level="warning")
        else:
            ray.init(address=address, log_to_driver=False, logging_level="warning")
        started = True
    pending: dict = {}
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        pending = {remote.remote(*job): job for job in jobs}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                job = pending.pop(ref)
                yield job, ray.get(ref)
    finally:
        for ref in pending:  # closed early (an error, an interrupt): the rest is not wanted
            try:
                ray.cancel(ref, force=True)
            except Exception:  # already finished or gone
                pass
        if started:
            ray.shutdown()
