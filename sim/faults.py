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
    ``grasp_slip``      a ring on the hook slides off the tine's tip and falls to the floor, with a
                        hazard of i / 10 per second of base motion while it is held.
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
"""

from __future__ import annotations

import math
import zlib
from collections import deque
from dataclasses import dataclass, field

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
KIDNAP_OPEN_WINDOW = 300.0  # s: an open-ended kidnap window draws its time from its first 300 s
MAX_WORDS = 64  # mishear garbles at most this many words of a reply
NOISE_WORDS = ("uh", "um", "er", "hmm", "mm", "the", "a", "so", "and", "then", "well", "it")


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


# ---------------------------------------------------------------------------------------------
# episodes


@dataclass
class _Episodes:
    """A Poisson process of episodes inside a fault's window, drawn lazily in time order from the
    fault's own stream (the draws depend on nothing but the stream and the clock)."""

    fault: Fault
    rng: np.random.Generator
    rate: float  # episodes per second
    lo: float  # duration bounds (s)
    hi: float
    next_start: float = math.nan
    current: tuple[float, float] | None = None

    def __post_init__(self):
        self.next_start = self._gap(self.fault.start)

    def _gap(self, after: float) -> float:
        if self.rate <= 0:
            return math.inf
        return after + float(self.rng.exponential(1.0 / self.rate))

    def update(self, t: float) -> tuple[float, float] | None:
        """Advance to time ``t``; returns a newly started episode (start, end), else None."""
        if self.current is not None and t >= self.current[1]:
            self.current = None
        if self.current is None and t >= self.next_start and self.next_start < self.fault.end:
            t0 = self.next_start
            t1 = min(t0 + float(self.rng.uniform(self.lo, self.hi)), self.fault.end)
            self.current = (t0, t1)
            self.next_start = self._gap(t1)
            return self.current
        return None

    def on(self, t: float) -> bool:
        return self.current is not None and self.current[0] <= t < self.current[1]


@dataclass
class _Box:
    body: int
    x: float
    y: float
    half: float
    until: float


@dataclass
class _State:
    """Per-fault mutable state."""

    fault: Fault
    rng: np.random.Generator
    on: bool = False  # for window faults: logged as started
    extra: dict = field(default_factory=dict)


class FaultInjector:
    """Applies a ``FaultPlan`` to a running simulation through the hooks in ``sim.robot`` and
    ``sim.simulator``. Logs every injection as ``(sim time, name, detail)``."""

    def __init__(self, plan: FaultPlan, sim):
        self.plan = plan
        self.sim = sim
        self.log: list[tuple[float, str, str]] = []
        self.counts: dict[str, int] = {}
        self.s: dict[str, _State] = {f.name: _State(f, fault_rng(sim.seed, f.name)) for f in plan.faults}
        i = {f.name: f.intensity for f in plan.faults}
        self._episodes: dict[str, _Episodes] = {}
        for name, rate, lo, hi in (("camera_freeze", i.get("camera_freeze", 0) / 30.0, 0.5, 0.5 + 3 * i.get("camera_freeze", 0)),
                                   ("odom_slip", i.get("odom_slip", 0) / 15.0, 0.2, 0.2 + 1.3 * i.get("odom_slip", 0)),
                                   ("motor_stall", i.get("motor_stall", 0) / 60.0, 1.0, 1.0 + 4 * i.get("motor_stall", 0)),
                                   ("blocked_path", i.get("blocked_path", 0) / 90.0, 30.0, 150.0)):
            if name in self.s:
                self._episodes[name] = _Episodes(self.s[name].fault, self.s[name].rng, rate, lo, hi)
        # draws made once per run, in a fixed order per fault
        if "scan_blackout" in self.s:
            st = self.s["scan_blackout"]
            st.extra["centre"] = float(st.rng.uniform(-math.pi, math.pi))
            st.extra["half_width"] = math.radians(120.0) * st.fault.intensity / 2
        if "odom_bias" in self.s:
            st = self.s["odom_bias"]
            signs = st.rng.choice((-1.0, 1.0), size=2)
            st.extra["scale"] = (1.0 + 0.1 * st.fault.intensity * signs[0], 1.0 + 0.1 * st.fault.intensity * signs[1])
        if "kidnap" in self.s:
            st = self.s["kidnap"]
            f = st.fault
            hi = f.end if f.duration is not None else f.start + KIDNAP_OPEN_WINDOW
            st.extra["at"] = float(st.rng.uniform(f.start, hi))
            st.extra["done"] = False
        self._boxes: list[_Box] = []
        self._lag_q: deque = deque()  # (due, (v, omega))
        self._lag_last_due = 0.0
        self._applied_cmd = (0.0, 0.0)
        self._depth_q: deque = deque()  # (due, DepthImage)
        self._depth_last_due = 0.0
        self._last_image: dict[str, object] = {}
        self._frozen: dict[str, object] | None = None
        self._slip: tuple[float, float, float] | None = None  # (distance factor, turn factor, rad per m)
        self._grasp: dict[int, list[float]] = {}  # ring body -> [moving time, threshold]
        self._coins_done: set[int] = set()
        self._free_region = None
        self._box_wanted, self._box_next_try = False, math.inf
        # faults that are a state while their window is open: logged when it opens and closes
        self._window_faults = [n for n in ("depth_noise", "scan_blackout", "odom_bias", "motor_lag") if n in self.s]

    # ------------------------------------------------------------------------------ log
    def inject(self, t: float, name: str, detail: str, *, count: bool = True) -> None:
        self.log.append((float(t), name, detail))
        if count:
            self.counts[name] = self.counts.get(name, 0) + 1

    def _i(self, name: str, t: float) -> float:
        """The fault's intensity when it is configured and active at ``t``, else 0."""
        st = self.s.get(name)
        return st.fault.intensity if st is not None and st.fault.active(t) else 0.0

    def report(self) -> dict:
        return {"spec": self.plan.spec,
                "injections": [[round(t, 3), n, d] for t, n, d in sorted(self.log, key=lambda e: e[0])],
                "counts": {n: self.counts.get(n, 0) for n in (f.name for f in self.plan.faults)}}

    # ------------------------------------------------------------------------------ per physics step
    def step(self, robot) -> None:
        """Called at the start of every physics step's after-physics hook."""
        t = robot.now()
        for name in self._window_faults:
            st = self.s[name]
            active = st.fault.active(t)
            if active and not st.on:
                st.on = True
                self.inject(t, name, self._window_detail(name))
            elif st.on and not active:
                st.on = False
                self.inject(t, name, "window ended", count=False)
        ep = self._episodes
        if "camera_freeze" in ep:
            new = ep["camera_freeze"].update(t)
            if new is not None:
                self._frozen = dict(self._last_image)
                self.inject(new[0], "camera_freeze", f"both streams frozen for {new[1] - new[0]:.2f} s")
            elif not ep["camera_freeze"].on(t):
                self._frozen = None
        if "odom_slip" in ep:
            new = ep["odom_slip"].update(t)
            if new is not None:
                self._slip = self._draw_slip()
                fs, ft, k = self._slip
                self.inject(new[0], "odom_slip", f"slip for {new[1] - new[0]:.2f} s: distance x{fs:.2f}, "
                                                 f"turn x{ft:.2f}, {k:+.2f} rad/m")
            elif not ep["odom_slip"].on(t):
                self._slip = None
        if "motor_stall" in ep:
            new = ep["motor_stall"].update(t)
            if new is not None:
                self.inject(new[0], "motor_stall", f"motors ignore commands for {new[1] - new[0]:.2f} s")
        if "kidnap" in self.s:
            self._kidnap(robot, t)
        if "blocked_path" in ep:
            self._blocked_path(robot, t)
        if "grasp_slip" in self.s and robot.arm._held:
            self._grasp_slip(robot, t)
        if "coin_bounce" in self.s and len(self._coins_done) < len(self.sim.scene.coins):
            self._coin_bounce(robot, t)
        while self._depth_q and self._depth_q[0][0] <= t + 1e-9:
            robot._img_q.append(self._depth_q.popleft()[1])

    def _window_detail(self, name: str) -> str:
        st = self.s[name]
        i = st.fault.intensity
        if name == "depth_noise":
            return f"depth noise x{1 + 4 * i:.2f}"
        if name == "scan_blackout":
            return (f"blind sector {math.degrees(2 * st.extra['half_width']):.0f} deg wide at bearing "
                    f"{math.degrees(st.extra['centre']):.0f} deg")
        if name == "odom_bias":
            s, w = st.extra["scale"]
            return f"odometry distance x{s:.3f}, turn x{w:.3f}"
        return f"commands {0.5 * i:.2f} s late"

    # ------------------------------------------------------------------------------ camera
    def image(self, robot, img) -> None:
        """An RGB or depth frame just captured (nominal noise applied): deliver it, or not."""
        from robot_api.messages import DepthImage

        t = img.stamp
        kind = "depth" if isinstance(img, DepthImage) else "rgb"
        if kind == "depth":
            img = self._depth_faults(robot, img, t)
        # every configured fault draws for every frame, whatever the others do
        drop = False
        if "camera_drop" in self.s:
            u = float(self.s["camera_drop"].rng.random())
            drop = u < 0.5 * self._i("camera_drop", t)
        lag_u = float(self.s["rgbd_lag"].rng.uniform(0.5, 1.5)) if kind == "depth" and "rgbd_lag" in self.s else 0.0
        if self._frozen is not None and kind in self._frozen:
            stale = self._frozen[kind]
            img = type(img)(img.stamp, stale.data.copy(), img.seq)
            self.inject(t, "camera_freeze", f"{kind} frame {img.seq}: stale frame {stale.seq} repeated", count=False)
        else:
            self._last_image[kind] = img
            if self._frozen is not None:  # frozen before this stream had a frame: this one sticks
                self._frozen[kind] = img
        if drop:
            self.inject(t, "camera_drop", f"{kind} frame {img.seq} lost")
            return
        if kind == "depth" and "rgbd_lag" in self.s:
            extra = 0.1 * self._i("rgbd_lag", t) * lag_u
            if extra > 0:
                due = max(t + extra, self._depth_last_due)
                self._depth_last_due = due
                self._depth_q.append((due, type(img)(due, img.data, img.seq)))
                self.inject(t, "rgbd_lag", f"depth frame {img.seq} {due - t:.3f} s late, stamped on arrival")
                return
        if kind == "depth" and self._depth_q:  # keep the stream in order behind delayed frames
            due = max(t, self._depth_last_due)
            self._depth_q.append((due, type(img)(due, img.data, img.seq)))
            return
        robot._img_q.append(img)

    def _depth_faults(self, robot, img, t):
        cc = robot._cfg.camera
        z = None
        if "depth_noise" in self.s:
            st = self.s["depth_noise"]
            n = st.rng.standard_normal(img.data.shape)
            i = self._i("depth_noise", t)
            if i > 0:
                base = max(robot._noise.depth_scale, 1.0)
                m = 1.0 + 4.0 * i
                scale = base * math.sqrt(m * m - (robot._noise.depth_scale / base) ** 2)
                z = img.data.astype(np.float64)
                z = z + scale * (0.0012 + 0.0019 * (z - 0.4) ** 2) * n
                z[(z < cc.min_range) | (z > cc.max_range)] = np.nan
        if "depth_holes" in self.s:
            st = self.s["depth_holes"]
            i_conf = st.fault.intensity
            k = int(st.rng.poisson(15.0 * i_conf))
            h, w = img.data.shape
            cy, cx = st.rng.uniform(0, h, k), st.rng.uniform(0, w, k)
            ay, ax = st.rng.uniform(3, 3 + 25 * i_conf, k), st.rng.uniform(3, 3 + 25 * i_conf, k)
            if k and self._i("depth_holes", t) > 0:
                if z is None:
                    z = img.data.astype(np.float64)
                yy, xx = np.mgrid[0:h, 0:w]
                mask = np.zeros((h, w), dtype=bool)
                for j in range(k):
                    y0, y1 = max(0, int(cy[j] - ay[j])), min(h, int(cy[j] + ay[j]) + 1)
                    x0, x1 = max(0, int(cx[j] - ax[j])), min(w, int(cx[j] + ax[j]) + 1)
                    sub = ((yy[y0:y1, x0:x1] - cy[j]) / ay[j]) ** 2 + ((xx[y0:y1, x0:x1] - cx[j]) / ax[j]) ** 2 <= 1
                    mask[y0:y1, x0:x1] |= sub
                z[mask] = np.nan
                self.inject(t, "depth_holes", f"depth frame {img.seq}: {k} holes, {mask.mean():.1%} of pixels")
        if z is None:
            return img
        return type(img)(img.stamp, z.astype(np.float32), img.seq)

    # ------------------------------------------------------------------------------ laser
    def scan(self, robot, t: float, ranges: np.ndarray) -> np.ndarray:
        """Ranges of one scan (float64, inf = no return) after the nominal noise."""
        sc = robot._cfg.scan
        n = len(ranges)
        out = ranges
        if "scan_spurious" in self.s:
            rng = self.s["scan_spurious"].rng
            u, v = rng.random(n), rng.random(n)
            hit = u < 0.06 * self._i("scan_spurious", t)
            if hit.any():
                out = out.copy()
                top = np.minimum(np.where(np.isfinite(out), out, 2.0), 2.0)
                out[hit] = sc.range_min + v[hit] * np.maximum(top[hit] - sc.range_min, 0.0)
                self.inject(t, "scan_spurious", f"{int(hit.sum())} false short returns")
        if "scan_drop" in self.s:
            rng = self.s["scan_drop"].rng
            u, v = rng.random(n), rng.random(n)
            lost = u < 0.3 * self._i("scan_drop", t)
            if lost.any():
                out = out.copy()
                nan = lost & (v < 0.5)
                out[lost & ~nan] = np.inf
                out[nan] = np.nan
                self.inject(t, "scan_drop", f"{int(lost.sum())} beams lost ({int(nan.sum())} NaN)")
        if "scan_blackout" in self.s and self._i("scan_blackout", t) > 0:
            st = self.s["scan_blackout"]
            ang = robot._scan_angles
            off = np.abs(np.remainder(ang - st.extra["centre"] + math.pi, 2 * math.pi) - math.pi)
            blind = off <= st.extra["half_width"]
            if blind.any():
                out = out.copy()
                out[blind] = np.inf
        return out

    # ------------------------------------------------------------------------------ base
    def _draw_slip(self) -> tuple[float, float, float]:
        st = self.s["odom_slip"]
        i, rng = st.fault.intensity, st.rng
        over_s, over_t = rng.random(2) < 0.5
        fs = 1 + i * rng.uniform(0.5, 1.5) if over_s else max(0.0, 1 - i * rng.uniform(0.5, 1.0))
        ft = 1 + i * rng.uniform(0.5, 1.5) if over_t else max(0.0, 1 - i * rng.uniform(0.5, 1.0))
        k = i * float(rng.uniform(-1.0, 1.0))
        return float(fs), float(ft), k

    def odometry(self, t: float, ds: float, dth: float) -> tuple[float, float]:
        """One step's measured distance and turn, after the nominal model."""
        if "odom_bias" in self.s and self.s["odom_bias"].fault.active(t):
            s, w = self.s["odom_bias"].extra["scale"]
            ds, dth = ds * s, dth * w
        if self._slip is not None:
            fs, ft, k = self._slip
            dth = dth * ft + k * abs(ds)
            ds = ds * fs
        return ds, dth

    def command(self, t: float, cmd: tuple[float, float]) -> None:
        """A velocity command the robot just sent."""
        if "motor_lag" in self.s and self.s["motor_lag"].fault.active(t):
            delay = 0.5 * self.s["motor_lag"].fault.intensity * float(self.s["motor_lag"].rng.uniform(0.7, 1.3))
            due = max(t + delay, self._lag_last_due)
        else:
            due = max(t, self._lag_last_due)
        self._lag_last_due = due
        self._lag_q.append((due, cmd))

    def motor_target(self, t: float, cmd: tuple[float, float]) -> tuple[float, float]:
        """The command the motors follow this step (``cmd``: the latest the robot sent)."""
        if "motor_lag" in self.s:
            while self._lag_q and self._lag_q[0][0] <= t + 1e-9:
                self._applied_cmd = self._lag_q.popleft()[1]
            cmd = self._applied_cmd
        if "motor_stall" in self._episodes and self._episodes["motor_stall"].on(t):
            return (0.0, 0.0)
        return cmd

    # ------------------------------------------------------------------------------ free places
    def _region(self, robot):
        """Free cells, their distance (m) to the nearest non-free cell, and the free region's
        labels (computed once)."""
        if self._free_region is None:
            from scipy import ndimage

            g = self.sim.world.grid
            free = g.free
            dist = ndimage.distance_transform_edt(free) * g.resolution - g.resolution / 2
            labels, _ = ndimage.label(free)
            self._free_region = (dist, labels)
        return self._free_region

    def _place_ok(self, robot, x: float, y: float, radius: float, *, region: int, margin: float) -> bool:
        g = self.sim.world.grid
        r, c = g.world_to_cell(x, y)
        if not g.in_bounds(r, c):
            return False
        dist, labels = self._region(robot)
        if labels[r, c] != region or dist[r, c] < radius + margin:
            return False
        for w in self.sim.scene.wells:
            if math.hypot(x - w.x, y - w.y) < w.radius + radius + margin:
                return False
        for b in self._boxes:
            if math.hypot(x - b.x, y - b.y) < b.half * math.sqrt(2) + radius + margin:
                return False
        return True

    def _robot_region(self, robot) -> int:
        g = self.sim.world.grid
        x, y, _ = robot._true_pose()
        r, c = g.world_to_cell(x, y)
        _, labels = self._region(robot)
        return int(labels[r, c]) if g.in_bounds(r, c) else 0

    # ------------------------------------------------------------------------------ kidnap
    def _kidnap(self, robot, t: float) -> None:
        st = self.s["kidnap"]
        if st.extra["done"] or t < st.extra["at"]:
            return
        st.extra["done"] = True
        i, rng = st.fault.intensity, st.rng
        d, dth = 2.0 * i, (math.pi / 2) * i * float(rng.choice((-1.0, 1.0)))
        x, y, yaw = robot._true_pose()
        region = self._robot_region(robot)
        rad = robot._cfg.radius
        for scale in (1.0, 0.75, 0.5, 0.25):
            for _ in range(24):
                a = float(rng.uniform(-math.pi, math.pi))
                nx, ny = x + scale * d * math.cos(a), y + scale * d * math.sin(a)
                if region and self._place_ok(robot, nx, ny, rad, region=region, margin=0.1):
                    robot._teleport(nx, ny, yaw + dth)
                    self.inject(t, "kidnap", f"moved {math.hypot(nx - x, ny - y):.2f} m and {dth:+.2f} rad, "
                                             f"from ({x:.2f}, {y:.2f}) to ({nx:.2f}, {ny:.2f})")
                    return
        self.inject(t, "kidnap", "no free place to put the robot down: not moved", count=False)

    # ------------------------------------------------------------------------------ blocked path
    def _blocked_path(self, robot, t: float) -> None:
        from sim._bullet import pb

        c = self.sim.client
        ep = self._episodes["blocked_path"]
        if ep.update(t) is not None:
            self._box_wanted, self._box_next_try = True, t
        for b in list(self._boxes):
            if t >= b.until:
                pb.removeBody(b.body, physicsClientId=c)
                self._boxes.remove(b)
                self.sim.scene.boxes.remove(b.body)
                robot._obstacles.discard(b.body)
                self.inject(t, "blocked_path", f"box at ({b.x:.2f}, {b.y:.2f}) gone", count=False)
        if ep.current is None:
            self._box_wanted = False
        if not self._box_wanted or t < self._box_next_try:
            return
        self._box_next_try = t + 1.0  # no place now: try again in a second
        rng = self.s["blocked_path"].rng
        half = float(rng.uniform(0.15, 0.25))
        x, y, yaw = robot._true_pose()
        region = self._robot_region(robot)
        w = self.sim.world
        mounts = [w.wall_mount(p.at) for p in (*w.people, *w.rings, *w.posters)]
        for _ in range(12):
            dist = float(rng.uniform(1.0, 2.0))
            lat = float(rng.uniform(-0.3, 0.3))
            bx = x + dist * math.cos(yaw) - lat * math.sin(yaw)
            by = y + dist * math.sin(yaw) + lat * math.cos(yaw)
            if not region or not self._place_ok(robot, bx, by, half * math.sqrt(2), region=region, margin=0.05):
                continue
            if any(math.hypot(bx - m.x, by - m.y) < 0.8 + half for m in mounts):
                continue
            if not self._line_free(robot, x, y, bx, by, half):
                continue
            body = self.sim.add_box((bx, by), half, yaw)
            robot._obstacles.add(body)
            until = ep.current[1]
            self._boxes.append(_Box(body, bx, by, half, until))
            self._box_wanted = False
            self.inject(t, "blocked_path", f"box {2 * half:.2f} m at ({bx:.2f}, {by:.2f}), {dist:.2f} m ahead, "
                                           f"until {until:.1f} s")
            return

    def _line_free(self, robot, x0: float, y0: float, x1: float, y1: float, half: float) -> bool:
        g = self.sim.world.grid
        dist, _ = self._region(robot)
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / (g.resolution / 2)))
        for s in np.linspace(0.0, 1.0, n):
            r, c = g.world_to_cell(x0 + s * (x1 - x0), y0 + s * (y1 - y0))
            if not g.in_bounds(r, c) or dist[r, c] < 0.0:
                return False
        for w in self.sim.scene.wells:  # the segment must not pass through a well
            dx, dy = x1 - x0, y1 - y0
            L2 = dx * dx + dy * dy
            s = max(0.0, min(1.0, ((w.x - x0) * dx + (w.y - y0) * dy) / L2)) if L2 > 0 else 0.0
            if math.hypot(x0 + s * dx - w.x, y0 + s * dy - w.y) < w.radius + half:
                return False
        return True

    # ------------------------------------------------------------------------------ arm
    def _grasp_slip(self, robot, t: float) -> None:
        from sim._bullet import pb

        c, dt = self.sim.client, self.sim.dt
        st = self.s["grasp_slip"]
        for ring in list(robot.arm._held):
            if ring.body not in self._grasp:
                # the slip threshold, in seconds of motion, drawn when the ring is first seen on the hook
                self._grasp[ring.body] = [0.0, float(st.rng.exponential(1.0))]
            acc = self._grasp[ring.body]
            i = self._i("grasp_slip", t)
            if i <= 0:
                continue
            (lx, ly, _), (_, _, az) = pb.getBaseVelocity(robot._body, physicsClientId=c)
            if math.hypot(lx, ly) < 0.02 and abs(az) < 0.1:
                continue
            acc[0] += dt * i / 10.0
            if acc[0] < acc[1]:
                continue
            pos = robot._slip_ring_off(ring)
            self.inject(t, "grasp_slip", f"ring {ring.colour} slid off the hook at ({pos[0]:.2f}, {pos[1]:.2f})")

    def _coin_bounce(self, robot, t: float) -> None:
        from sim._bullet import pb

        c = self.sim.client
        st = self.s["coin_bounce"]
        for body in self.sim.scene.coins:
            if body in self._coins_done:
                continue
            (x, y, z), _ = pb.getBasePositionAndOrientation(body, physicsClientId=c)
            well = next((w for w in self.sim.scene.wells
                         if math.hypot(x - w.x, y - w.y) < w.radius and z < w.height), None)
            if well is None:
                if z < 0.02:  # on the floor: it never landed in a well
                    self._coins_done.add(body)
                continue
            lin, _ = pb.getBaseVelocity(body, physicsClientId=c)
            if math.sqrt(sum(v * v for v in lin)) > 0.05:
                continue
            self._coins_done.add(body)
            u = float(st.rng.random())
            a = float(st.rng.uniform(-math.pi / 3, math.pi / 3))
            if u >= self._i("coin_bounce", t):
                continue
            rx, ry, _ = robot._true_pose()
            away = math.atan2(well.y - ry, well.x - rx) + a  # away from the robot
            pb.resetBasePositionAndOrientation(body, (well.x, well.y, well.height + 0.05), (0, 0, 0, 1),
                                               physicsClientId=c)
            pb.resetBaseVelocity(body, (1.2 * math.cos(away), 1.2 * math.sin(away), 1.0), (0, 0, 0),
                                 physicsClientId=c)
            self.inject(t, "coin_bounce", f"coin bounced out of the {well.colour} well")

    # ------------------------------------------------------------------------------ people
    def reply(self, t: float, who: str, text: str, meaning) -> str | None:
        """A person's reply (``meaning``: what it answers, or None): the text heard, or None."""
        if "paraphrase" in self.s:
            from sim import paraphrases

            rng = self.s["paraphrase"].rng
            u, pick = float(rng.random()), float(rng.random())
            if meaning and u < self._i("paraphrase", t):
                new = paraphrases.paraphrase(meaning, pick, float(rng.random()))
                self.inject(t, "paraphrase", f"{who}: {text!r} said as {new!r}")
                text = new
        if "mishear" in self.s:
            rng = self.s["mishear"].rng
            # a fixed number of draws per reply, whatever its length (another fault may have changed it)
            u, forced_u = float(rng.random()), float(rng.random())
            r1, r2 = rng.random(MAX_WORDS), rng.random(MAX_WORDS)
            noise = rng.integers(len(NOISE_WORDS), size=MAX_WORDS)
            words = text.split()
            if u < self._i("mishear", t) and words:
                out = []
                n = min(len(words), MAX_WORDS)
                changed = np.zeros(len(words), dtype=bool)
                changed[:n] = r1[:n] < 0.4
                if not changed.any():
                    changed[int(forced_u * n)] = True
                for j, w in enumerate(words):
                    if not changed[j]:
                        out.append(w)
                    elif r2[j] >= 0.5:  # else dropped
                        out.append(NOISE_WORDS[noise[j]])
                new = " ".join(out) or NOISE_WORDS[noise[0]]
                self.inject(t, "mishear", f"{who}: {text!r} heard as {new!r}")
                text = new
        if "silence" in self.s:
            u = float(self.s["silence"].rng.random())
            if u < self._i("silence", t):
                self.inject(t, "silence", f"{who}: no answer (would have said {text!r})")
                return None
        return text
