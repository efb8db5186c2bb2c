"""Seeded fault injection on the simulator side: sensor, base, world, arm and people faults.

The robot side never sees the fault plan: a fault shows only through the sensor data (a lost
frame, an infinite beam, odometry that disagrees with the motion, a box where the map is free, a
ring that is not on the hook any more, an answer that does not come), as a real fault would.

A spec (``Simulation(..., faults=SPEC)``, ``mission run --faults SPEC``) is a preset (``none``,
``mild``, ``moderate``, ``severe``) or a comma list ``name=intensity[@start[+duration]]``, with
start and duration in seconds of simulated time (no start: from 0; no duration: to the end). A
preset may stand in the list too; a fault named after it overrides the preset's entry
(``moderate,kidnap=0.5@100``). Intensity is a number in [0, 1]; it scales a fault's rate and size
as below (0 injects nothing that changes data, 1 is the worst the model allows).

Faults (intensity ``i``):

camera
    ``camera_drop``     each RGB frame and each depth frame is lost with probability 0.5 i (the
                        sequence numbers show the gap).
    ``camera_freeze``   episodes at i / 30 per second, each 0.5 to 0.5 + 3 i s long: both streams
                        repeat the last frame delivered before it, with new stamps and sequence
                        numbers (a hung driver).
    ``rgbd_lag``        each depth frame arrives 0.1 i s later on average (uniform 0.5 to 1.5 times
                        that) and is stamped on arrival: its content is older than its stamp, so
                        pairs by stamp are misregistered.
    ``depth_noise``     the Kinect axial noise becomes (1 + 4 i) times the profile's (the default
                        Kinect model where the profile has none), from the fault's own stream.
    ``depth_holes``     Poisson(15 i) elliptic NaN patches per depth frame, semi-axes 3 to 3 + 25 i px.
laser
    ``scan_drop``       each beam is lost with probability 0.3 i; a lost beam reads inf or NaN
                        (half each), as real drivers report no return and invalid returns.
    ``scan_spurious``   each beam is a false short return with probability 0.06 i, uniform between
                        range_min and min(true range, 2 m) (dust, reflections, a passing leg).
    ``scan_blackout``   a blind sector 120 i degrees wide at a bearing drawn once (robot frame)
                        reads inf (a cable or a bracket over the window).
base
    ``odom_slip``       slip bursts at i / 15 per second, 0.2 to 0.2 + 1.3 i s long: the measured
                        distance and turn are scaled by factors drawn per burst, over (wheels spin:
                        1 + i U(0.5, 1.5), motion that did not happen) or under (skid:
                        1 - i U(0.5, 1), motion missed), plus a turn error of i U(-1, 1) rad per
                        metre.
    ``odom_bias``       a systematic calibration error: distance scale 1 +- 0.1 i and turn scale
                        1 +- 0.1 i (signs drawn once).
    ``motor_lag``       velocity commands take effect 0.5 i s late (uniform 0.7 to 1.3 times that,
                        in order).
    ``motor_stall``     episodes at i / 60 per second, 1 to 1 + 4 i s long: the motor driver
                        ignores commands and holds zero velocity; the latest command applies after.
    ``kidnap``          once, at a time drawn uniformly in the window (in the first 300 s when it is
                        open-ended), the robot is lifted and put down 2 i m away in a drawn
                        direction, turned by +-(pi / 2) i rad, at rest, with whatever hangs on its
                        hook; only onto a free place of the same free region (never into a wall, a
                        well or a box); odometry is not told.
world
    ``blocked_path``    boxes (0.3 to 0.5 m square, 0.4 m tall, static) appear at i / 90 per second
                        1 to 2 m ahead of the robot along its heading, in free space in line of
                        sight, not on a well and not in front of a face, ring or poster, one at
                        a time; each goes away again after 30 to 150 s. They are obstacles for
                        contacts, the laser and the camera.
arm
    ``grasp_slip``      a ring on the hook slides off the tine's tip and falls to the floor. While
                        it is held and the base moves, the hazard is i / 10 per second times
                        (0.05 + (push / 0.2 m/s^2)^2), push being how hard the turn pushes the
                        ring outward along the tine (w (v + w r), r its distance out; turning in
                        place, or round to the left): about i / 10 per second of motion for a
                        robot that drives laden as this one does unladen.
    ``coin_bounce``     a coin that comes to rest in a well bounces out of it with probability i.
people
    ``mishear``         each reply is garbled with probability i: each word dropped or replaced by
                        a noise word with probability 0.4 (at least one).
    ``silence``         each reply is lost with probability i (nobody answers).
    ``paraphrase``      each answer (hair length or colour, favourite colour, yes/no to marriage
                        or approval) is said instead with probability i in a phrasing from
                        ``sim/paraphrases.py``, outside the simulator's usual tables (1 in 7 of
                        them a pure hedge that answers nothing).

Streams: each fault draws from its own generator, ``SeedSequence([seed, crc32(name)])``, and the
nominal streams (sensor noise, odometry drift, speech) are drawn exactly as without faults, so
adding a fault changes neither the other faults' draws nor the nominal noise (in open loop; in a
closed-loop mission the robot reacts, and everything after that differs). With no faults the
simulator takes none of these paths and is byte for byte what it was.

Every injection is logged with its sim time and a detail string (``sim.truth.faults``).

This module is the spec; ``sim/faults/injector.py`` applies it, with the faults of each group in
``sim/faults/<group>.py`` (``camera``, ``laser``, ``base``, ``world``, ``arm``, ``people``).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

GROUPS: dict[str, tuple[str, ...]] = {
    "camera": ("camera_drop", "camera_freeze", "rgbd_lag", "depth_noise", "depth_holes"),
    "laser": ("scan_drop", "scan_spurious", "scan_blackout"),
    "base": ("odom_slip", "odom_bias", "motor_lag", "motor_stall", "kidnap"),
    "world": ("blocked_path",),
    "arm": ("grasp_slip", "coin_bounce"),
    "people": ("mishear", "silence", "paraphrase"),
}
FAULT_NAMES: tuple[str, ...] = tuple(n for names in GROUPS.values() for n in names)

#: Presets: what a robotics engineer would call a mild, a moderate and a severe day.
PRESETS: dict[str, str] = {
    "none": "",
    "mild": ("camera_drop=0.1,depth_noise=0.25,depth_holes=0.2,scan_drop=0.1,scan_spurious=0.2,odom_slip=0.2,"
             "motor_lag=0.2,mishear=0.1,paraphrase=0.3"),
    "moderate": ("camera_drop=0.3,camera_freeze=0.3,rgbd_lag=0.4,depth_noise=0.5,depth_holes=0.4,scan_drop=0.3,"
                 "scan_spurious=0.4,odom_slip=0.4,odom_bias=0.3,motor_lag=0.4,motor_stall=0.3,blocked_path=0.4,"
                 "mishear=0.25,silence=0.2,paraphrase=0.5"),
    "severe": ("camera_drop=0.6,camera_freeze=0.6,rgbd_lag=0.7,depth_noise=0.8,depth_holes=0.7,scan_drop=0.6,"
               "scan_spurious=0.7,scan_blackout=0.5@60,odom_slip=0.7,odom_bias=0.6,motor_lag=0.6,motor_stall=0.6,"
               "kidnap=0.6@60+240,blocked_path=0.7,grasp_slip=0.5,coin_bounce=0.5,mishear=0.5,silence=0.4,"
               "paraphrase=0.8"),
}

ITEM_FORM = "name=intensity[@start[+duration]]"


class FaultSpecError(ValueError):
    """A malformed fault spec; the message is one line naming the bad part and what was expected."""


@dataclass(frozen=True)
class Fault:
    """One fault: its name, intensity in [0, 1], and its window [start, start + duration) in
    seconds of simulated time (duration None: to the end)."""

    name: str
    intensity: float
    start: float = 0.0
    duration: float | None = None

    @property
    def end(self) -> float:
        return math.inf if self.duration is None else self.start + self.duration

    def active(self, t: float) -> bool:
        return self.start <= t < self.end

    def text(self) -> str:
        s = f"{self.name}={self.intensity:g}"
        if self.start or self.duration is not None:
            s += f"@{self.start:g}"
        if self.duration is not None:
            s += f"+{self.duration:g}"
        return s


@dataclass(frozen=True)
class FaultPlan:
    """A parsed spec: the text as given and the faults, one per name."""

    spec: str
    faults: tuple[Fault, ...] = ()

    def get(self, name: str) -> Fault | None:
        return next((f for f in self.faults if f.name == name), None)

    def __bool__(self) -> bool:
        return bool(self.faults)

    def canonical(self) -> str:
        return ",".join(f.text() for f in self.faults) or "none"


def _number(text: str, what: str, name: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise FaultSpecError(f"{name}: {what} {text!r} is not a number") from None
    if not math.isfinite(v):
        raise FaultSpecError(f"{name}: {what} {text!r} is not a finite number")
    return v


def _parse_item(item: str, index: int) -> Fault:
    if "=" not in item:
        raise FaultSpecError(f"item {index} {item!r}: expected {ITEM_FORM} or a preset ({', '.join(PRESETS)})")
    name, rest = (s.strip() for s in item.split("=", 1))
    if name not in FAULT_NAMES:
        raise FaultSpecError(f"item {index}: unknown fault {name!r}: expected one of {', '.join(FAULT_NAMES)}")
    window = None
    if "@" in rest:
        rest, window = (s.strip() for s in rest.split("@", 1))
    if not rest:
        raise FaultSpecError(f"{name}: no intensity: expected {ITEM_FORM}")
    intensity = _number(rest, "intensity", name)
    if not 0.0 <= intensity <= 1.0:
        raise FaultSpecError(f"{name}: intensity {rest} is outside [0, 1]")
    start, duration = 0.0, None
    if window is not None:
        s_text, d_text = window, None
        if "+" in window:
            s_text, d_text = (s.strip() for s in window.split("+", 1))
        if not s_text:
            raise FaultSpecError(f"{name}: no start after '@': expected {ITEM_FORM} (seconds)")
        start = _number(s_text, "start", name)
        if start < 0:
            raise FaultSpecError(f"{name}: start {s_text} s: expected seconds >= 0")
        if d_text is not None:
            if not d_text:
                raise FaultSpecError(f"{name}: no duration after '+': expected {ITEM_FORM} (seconds)")
            duration = _number(d_text, "duration", name)
            if duration <= 0:
                raise FaultSpecError(f"{name}: duration {d_text} s: expected seconds > 0")
    return Fault(name, intensity, start, duration)


def parse_faults(spec: str | None) -> FaultPlan:
    """Parse a fault spec (see the module docstring). ``None`` and ``none`` are the empty plan.

    Raises:
        FaultSpecError: one line naming the bad part and what was expected.
    """
    if spec is None:
        return FaultPlan("none")
    text = str(spec)
    if not text.strip():
        raise FaultSpecError(f"empty: expected a preset ({', '.join(PRESETS)}) or a comma list of {ITEM_FORM}")
    from_preset: dict[str, Fault] = {}
    explicit: dict[str, Fault] = {}
    for i, raw in enumerate(text.split(","), start=1):
        item = raw.strip()
        if not item:
            raise FaultSpecError(f"item {i} is empty: expected {ITEM_FORM} or a preset")
        if item in PRESETS:
            for sub in PRESETS[item].split(",") if PRESETS[item] else ():
                f = _parse_item(sub, i)
                from_preset[f.name] = f
            continue
        f = _parse_item(item, i)
        if f.name in explicit:
            raise FaultSpecError(f"{f.name} is given twice: expected each fault at most once")
        explicit[f.name] = f
    merged = {**from_preset, **explicit}
    return FaultPlan(text.strip(), tuple(merged[n] for n in FAULT_NAMES if n in merged))


def fault_rng(seed: int, name: str) -> np.random.Generator:
    """The fault's own stream: from the run seed and a stable hash of its name (never ``hash()``)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))
