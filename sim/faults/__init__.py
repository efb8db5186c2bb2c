"""Seeded fault injection on the simulator side: sensor, base, world, arm and people faults.

The fault spec, and what every fault does at each intensity, are documented in ``spec.py``.

    spec.py       the spec: fault names and groups, presets, parsing, each fault's own stream
    injector.py   FaultInjector: each fault's state, the per-step calls, the log, free places
    camera.py     camera_drop, camera_freeze, rgbd_lag, depth_noise, depth_holes
    laser.py      scan_drop, scan_spurious, scan_blackout
    base.py       odom_slip, odom_bias, motor_lag, motor_stall, kidnap
    world.py      blocked_path
    arm.py        grasp_slip, coin_bounce
    people.py     mishear, silence, paraphrase

One module per group of ``GROUPS``, named after it. This package exposes the public API.
"""

from sim.faults.injector import KIDNAP_OPEN_WINDOW, FaultInjector
from sim.faults.people import MAX_WORDS, NOISE_WORDS
from sim.faults.spec import (FAULT_NAMES, GROUPS, ITEM_FORM, PRESETS, Fault, FaultPlan, FaultSpecError, fault_rng,
                             parse_faults)

__all__ = ["FAULT_NAMES", "GROUPS", "ITEM_FORM", "KIDNAP_OPEN_WINDOW", "MAX_WORDS", "NOISE_WORDS", "PRESETS", "Fault",
           "FaultInjector", "FaultPlan", "FaultSpecError", "fault_rng", "parse_faults"]
