"""``mission eval``'s summary of many reports: success with its interval, crashes, hangs, reasons."""

from __future__ import annotations

import pytest

from mission.commands.eval import summarize


def _report(seed, success, reason, *, crash=False, hang=False, sim=500.0):
    r = {"seed": seed, "success": success, "reason": reason, "sim_time_s": sim, "real_time_factor": 4.0,
         "perception": {}, "stopped_by_run_loop": hang}
    if crash:
        r.update(crash=True, sim_time_s=None, real_time_factor=None)
    return r


def test_summary_counts_crashes_hangs_and_groups_reasons_by_their_head():
    reports = [_report(1, True, "eva said yes"), _report(2, True, "ana said yes"),
               _report(3, False, "time budget exceeded (courting eva; recoveries: re_ask x2)", hang=True),
               _report(4, False, "time budget exceeded (courting ana)"),
               _report(5, False, "crash: ValueError: x", crash=True)]
    s = summarize(reports)
    assert (s["missions"], s["succeeded"], s["crashes"], s["hangs"]) == (5, 2, 1, 1)
    assert s["failure_reasons"] == {"time budget exceeded": 2, "crash: ValueError: x": 1}
    lo, hi = s["success_wilson95"]
    assert lo == pytest.approx(0.1176, abs=1e-3) and hi == pytest.approx(0.7693, abs=1e-3)  # 2 of 5
    assert s["median_sim_time_s"] == 500.0  # the crash has no sim time and is left out


def test_all_succeeded_interval_reaches_one():
    s = summarize([_report(i, True, "yes") for i in range(20)])
    assert s["success_wilson95"][1] == 1.0 and s["success_wilson95"][0] == pytest.approx(0.8389, abs=1e-3)
    assert s["crashes"] == 0 and s["hangs"] == 0
