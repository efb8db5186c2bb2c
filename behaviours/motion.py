"""Motion behaviours: approach a goal pose (coarse or fine), with a recovery ladder; look around.

Neither has a time budget of its own: ``approach(...)`` and ``look(...)`` build them under a
``behaviours.budget.SimBudget`` (simulated time, shown in the tree), which is how the mission uses
them; ``Approach`` and ``Look`` alone are for tests and harnesses that bound the time themselves.
"""

from __future__ import annotations

import logging

import math
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
import py_trees

from behaviours import events, keys, recovery
from behaviours.arm import TIP_REACH
from behaviours.budget import SimBudget
from behaviours.connect import Connected
from navigation.errors import PlanningError, StartOccupied
from navigation.follower import (BackUp, Command, FinalPoseParams, PathExecutor, ProgressChecker, ProgressParams,
                                 PurePursuitParams, Spin, Status as Ctrl, Wait, limit_outward_push)
from robot_api.geometry import wrap_angle

Access = py_trees.common.Access
Status = py_trees.common.Status


#: m/s^2: the most a ring on the hook is pushed outward along the tine while the base moves. It
#: rests on the tine by friction alone, so turning hard (in place, or round to the left) slides it
#: off the tip; unladen, this robot's turns push a point at the tip by 0.2 m/s^2 (RMS over the
#: default mission's motion), up to 0.5.
CARRY_PUSH = 0.05


def drive(behaviour, v: float, omega: float) -> None:
    """Send (v, omega) to the base; with a ring on the hook (``RING`` held), slowed along the
    same curve so that the ring is pushed outward by at most ``CARRY_PUSH``
    (``navigation.follower.limit_outward_push``). The behaviour's client reads ``RING``."""
    try:
        carrying = behaviour.bb.get(keys.RING) is not None
    except KeyError:  # never written: nothing was ever picked
        carrying = False
    if carrying:
        v, omega = limit_outward_push(v, omega, TIP_REACH, CARRY_PUSH)
    behaviour.robot.cmd_vel(v, omega)


@dataclass(frozen=True)
class ApproachParams:
    fine_switch: float = 0.25  # m from the goal: fine mode hands over to the final-pose controller
    coarse_xy_tolerance: float = 0.10
    coarse_yaw_tolerance: float = math.radians(8)
    no_progress: float = 6.0  # s without progress before a recovery
    escape_radius: float = 0.3  # m: a start within the robot radius of an obstacle plans from a free cell this near


class Approach(Connected, py_trees.behaviour.Behaviour):
    """Drive to a goal pose.

    ``coarse``: grid planner (cost-aware A*) and regulated pure pursuit, ending within about
    10 cm and 8 degrees. ``fine``: orientation-lattice A* (the final heading matched), pure pursuit
    along it, then the precise final-pose controller (2 cm, 2 degrees) for arm work.

    When the robot stops making progress it climbs a recovery ladder like Nav2's: replan on a
    refreshed costmap, back up, spin, wait; then FAILURE. Its time budget is a ``SimBudget``
    around it (``approach()``). Preemption stops the base.

    Args:
        name: behaviour name.
        goal: called at initialise with the blackboard client and the services; returns the goal
            (x, y, yaw), or a list of candidate goals best first (the first one a path reaches
            is taken; taking another than the first is an ``alternative_goal`` recovery), or
            None / an empty list (FAILURE: nothing to approach).
        mode: ``coarse`` or ``fine``.
        params: tolerances and progress checks (default: the robot's ``behaviours.approach``).

    Its path follower's parameters are the robot's ``behaviours.follower`` (taken at setup), but
    for the goal tolerances and the no-progress time, which are the approach's.

    Blackboard:
        POSE [r], RING [r] (a ring on the hook: turns gentle, see ``drive``)
    """

    params_path = "behaviours.approach"

    def __init__(self, name: str, goal: Callable[[object], tuple | list | None], *, mode: str = "coarse",
                 params: ApproachParams | None = None, extra_keys: tuple[str, ...] = ()):
        super().__init__(name)
        if mode not in ("coarse", "fine"):
            raise ValueError(f"mode: expected coarse or fine, got {mode!r}")
        self.goal_fn = goal
        self.mode = mode
        self.use_params(params, ApproachParams())
        self.pursuit, self.final_pose, self.progress = PurePursuitParams(), FinalPoseParams(), ProgressParams()
        self.bb = self.attach_blackboard_client(name=name)
        for k in (keys.POSE, keys.RING):
            self.bb.register_key(key=k, access=Access.READ)
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)
        self.services = None
        self.goal = None
        self.candidates: list = []
        self.path = None
        self.replans = 0

    def take_params(self, robot_params) -> None:
        super().take_params(robot_params)
        f = robot_params.behaviours.follower
        self.pursuit, self.final_pose, self.progress = f.pure_pursuit, f.final_pose, f.progress

    def initialise(self) -> None:
        self._t0 = self.robot.now()
        self.candidates = _as_candidates(self.goal_fn(self.bb, self.services))
        self.goal = self.candidates[0] if self.candidates else None
        self._ctrl = None
        self._recovery = None
        self._ladder = 0
        self._progress = ProgressChecker(replace(self.progress, time_allowance=self.params.no_progress))
        self._error = None
        self._cleared = False
        self._recomputed = False
        self.replans = 0
        if self.goal is not None:
            self._plan()

    def _plan(self) -> None:
        """Plan to the current goal; where no path reaches it, to the other candidates in order."""
        order = [self.goal] + [c for c in self.candidates if c is not self.goal]
        errors = []
        for i, goal in enumerate(order):
            self.goal = goal
            self._error = None
            self._plan_one()
            if self._error is None:
                if goal is not self.candidates[0]:
                    k = self.candidates.index(goal) + 1
                    recovery.record(self.bb, self.robot.now(), "alternative_goal",
                                    f"{self.name}: candidate {k} of {len(self.candidates)} "
                                    f"({errors[-1] if errors else 'the first is unreachable'})")
                return
            if self._error == "no pose estimate":
                return
            errors.append(self._error.split(":")[0])
        if len(order) > 1:
            common = sorted(set(errors), key=errors.index)
            self._error = f"no path to any of {len(order)} candidate poses ({', '.join(common)})"
        if not self._recomputed:
            # the goal was chosen on an older costmap (an obstacle found since stands on it): ask
            # the goal function again, on the current costmap, and try what is new
            self._recomputed = True
            tried = set(order)
            fresh = [c for c in _as_candidates(self.goal_fn(self.bb, self.services)) if c not in tried]
            if fresh:
                why = self._error
                self.candidates = fresh
                self.goal = fresh[0]
                self._plan()
                if self._error is None:
                    recovery.record(self.bb, self.robot.now(), "alternative_goal",
                                    f"{self.name}: goal recomputed on the current costmap ({why})")
                return
        obstacles = getattr(self.services, "obstacles", None)
        if (not self._cleared and obstacles is not None and obstacles.marked.any()
                and any(e.startswith(("NoPathFound", "GoalOccupied")) for e in errors)):
            # as Nav2 does on a planner failure: the marks may be old (an obstacle gone since,
            # seen from a wrong pose): forget the scan obstacles and plan once more
            self._cleared = True
            recovery.record(self.bb, self.robot.now(), "clear_costmap", f"{self.name}: {self._error}")
            self.services.clear_obstacles()
            self.services.costmap(None)
            self._plan()

    def _plan_one(self) -> None:
        pose = self.bb.get(keys.POSE)
        if pose is None:
            self._error = "no pose estimate"
            return
        kind = "lattice" if self.mode == "fine" else "grid"
        start = tuple(pose)
        try:
            self.path = self._plan_from(kind, start)
        except StartOccupied as exc:
            # standing within the robot radius of an obstacle (a well or a laser mark seen after
            # the robot got there): plan from the nearest free cell and drive out to it first
            escape = self._escape_point(start)
            if escape is None:
                self._error = f"{type(exc).__name__}: {exc}"
                return
            try:
                self.path = self._plan_from(kind, escape)
            except PlanningError as exc2:
                self._error = f"{type(exc2).__name__}: {exc2}"
                return
            self.path = replace(self.path, poses=np.vstack([np.asarray(start, dtype=float)[None, :], self.path.poses]))
            events.log(self.bb, self.robot.now(), f"{self.name}: start within the robot radius of an "
                                                                f"obstacle, out via ({escape[0]:.2f}, {escape[1]:.2f})", level=logging.WARNING)
        except PlanningError as exc:
            self._error = f"{type(exc).__name__}: {exc}"
            return
        self.replans += 1
        self._cm_version = self.services.costmap_version
        params = replace(self.pursuit, goal_xy_tolerance=self.params.coarse_xy_tolerance,
                         goal_yaw_tolerance=self.params.coarse_yaw_tolerance, use_goal_heading=True)
        self._ctrl = PathExecutor(self.path.poses, self.goal, params=params, clearance=self.services.clearance,
                                  final=self.mode == "fine", fine_switch=self.params.fine_switch,
                                  final_params=self.final_pose)

    def _plan_from(self, kind: str, start: tuple):
        try:
            return self.services.planner(kind, self.robot.now()).plan(start, tuple(self.goal))
        except StartOccupied:
            raise
        except PlanningError:
            if self.mode != "fine":
                raise
            # the lattice may not reach every pose: a grid path, then the final controller
            return self.services.planner("grid", self.robot.now()).plan(start, tuple(self.goal))

    def _escape_point(self, pose) -> tuple | None:
        """The nearest free place (beyond the inscribed radius) within ``escape_radius`` of the
        pose, with the pose's heading; None when there is none."""
        cm = self.services.costmap(self.robot.now())
        at = cm.nearest_clear(pose[0], pose[1], clearance=cm.params.robot_radius + 0.01, radius=self.params.escape_radius)
        return None if at is None else (at[0], at[1], float(pose[2]))

    def update(self) -> Status:
        now = self.robot.now()
        if self.goal is None:
            self.feedback_message = "no goal (no candidate pose with clearance)"
            return Status.FAILURE
        if self._error is not None:
            self.feedback_message = self._error
            self.robot.cmd_vel(0.0, 0.0)
            return Status.FAILURE
        pose = tuple(self.bb.get(keys.POSE))
        if self._recovery is not None:
            cmd = self._recovery.step(pose, now)
            if cmd.status is Ctrl.RUNNING:
                drive(self, cmd.v, cmd.omega)
                return Status.RUNNING
            self._recovery = None
            self._progress.reset()
            self._plan()
            if self._error is not None:
                return self.update()
        if self._ctrl.stage == "follow" and self.services.costmap(now) is not None \
                and self.services.costmap_version != self._cm_version:
            self._cm_version = self.services.costmap_version
            ahead = self._ctrl.ahead()
            if self.services.path_blocked(ahead[1:], now):  # a new obstacle on the way: replan now
                events.log(self.bb, now, f"{self.name}: obstacle on the path, replanning", level=logging.WARNING)
                self._plan()
                if self._error is not None:
                    return self.update()
        cmd: Command | None = self._ctrl.step(pose, now)
        if cmd is None:  # the pursuit ended: the final-pose controller takes over
            return Status.RUNNING
        if cmd.status is Ctrl.SUCCEEDED:
            self.robot.cmd_vel(0.0, 0.0)
            self.feedback_message = "arrived"
            return Status.SUCCESS
        if not self._progress.check(pose, now):
            return self._recover(now)
        drive(self, cmd.v, cmd.omega)
        self.feedback_message = f"{self._ctrl.stage}: {math.hypot(pose[0] - self.goal[0], pose[1] - self.goal[1]):.2f} m to go"
        return Status.RUNNING

    LADDER = ("replan", "clear_costmap", "back_up", "spin", "wait")

    def _recover(self, now: float) -> Status:
        """Nav2's ladder: replan, clear the costmap's laser marks and replan, back up, spin, wait."""
        self._ladder += 1
        if self._ladder > len(self.LADDER):
            self.feedback_message = f"no progress after every recovery ({', '.join(self.LADDER)})"
            self.robot.cmd_vel(0.0, 0.0)
            return Status.FAILURE
        what = self.LADDER[self._ladder - 1]
        prim = {"back_up": BackUp(0.15, 0.1), "spin": Spin(math.pi / 2), "wait": Wait(2.0)}.get(what)
        events.log(self.bb, now, f"{self.name}: no progress, recovery: {what}", level=logging.WARNING)
        recovery.record(self.bb, now, what, f"{self.name}: no progress for {self.params.no_progress:g} s")
        self.robot.cmd_vel(0.0, 0.0)
        self._progress.reset()
        if prim is None:
            if what == "clear_costmap" and hasattr(self.services, "clear_obstacles"):
                self.services.clear_obstacles()
            self.services.costmap(now)
            self._plan()
            return Status.RUNNING if self._error is None else Status.FAILURE
        self._recovery = prim
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.connected:
            self.robot.cmd_vel(0.0, 0.0)


def _as_candidates(goal) -> list:
    """A goal function's answer as a list of candidate poses (tuples), best first."""
    if goal is None:
        return []
    if len(goal) == 3 and all(isinstance(v, (int, float, np.floating)) for v in goal):
        return [tuple(float(v) for v in goal)]
    return [tuple(float(v) for v in g) for g in goal if g is not None]


class Look(Connected, py_trees.behaviour.Behaviour):
    """Turn in place to each heading in turn and hold still there for ``dwell`` seconds (so the
    camera sees the scene without motion), and on until all but one of the pairs the camera takes
    in that time at its standing rate reached the detectors (``services.stand_frames``; 3 for
    the exploration's 0.8 s, where ``TrackViews`` counts a look: under camera faults a dropped,
    frozen or late frame is waited for), at most ``max_dwell_factor`` times the dwell.
    Headings come from a callable at initialise.

    ``resume``: a callable of the blackboard giving a key for the heading list (the exploration
    point, say); a look preempted and started again under the same key goes on from the heading
    it was at instead of turning through the ones it has seen already.

    Blackboard:
        POSE [r], RING [r] (a ring on the hook: turns gentle, see ``drive``)
    """

    def __init__(self, name: str, headings: Callable[[object], tuple], *, dwell: float = 1.2,
                 tolerance: float = math.radians(6), extra_keys: tuple[str, ...] = (),
                 resume: Callable[[object], object] | None = None, turn_rate: float = 1.5):
        super().__init__(name)
        self.turn_rate = turn_rate
        self.headings_fn = headings
        self.resume_fn = resume
        self._resume_key, self._resume_i = None, 0
        self.dwell, self.tolerance = dwell, tolerance
        self.camera_rate = 5.0  # Hz standing (``ServiceParams.camera_rate``, taken at setup)
        self.max_dwell_factor = 2.0
        self.bb = self.attach_blackboard_client(name=name)
        for k in (keys.POSE, keys.RING):
            self.bb.register_key(key=k, access=Access.READ)
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)

    def setup(self, **kwargs) -> None:
        super().setup(**kwargs)
        rate = getattr(getattr(self.services, "params", None), "camera_rate", None)
        if rate:
            self.camera_rate = float(rate)

    def initialise(self) -> None:
        self._heads = list(self.headings_fn(self.bb) or ())
        self._i = 0
        if self.resume_fn is not None:
            key = self.resume_fn(self.bb)
            if key is not None and key == self._resume_key:
                self._i = min(self._resume_i, len(self._heads))
            self._resume_key = key
        self._held = None
        self._t0 = self.robot.now()

    def update(self) -> Status:
        now = self.robot.now()
        if self._i >= len(self._heads):
            self.robot.cmd_vel(0.0, 0.0)
            return Status.SUCCESS
        yaw = self.bb.get(keys.POSE)[2]
        err = wrap_angle(self._heads[self._i] - yaw)
        if self._held is None and abs(err) > self.tolerance:
            w = float(np.clip(2.0 * err, -self.turn_rate, self.turn_rate))
            if abs(w) < 0.25:
                w = math.copysign(0.25, err)
            drive(self, 0.0, w)
            return Status.RUNNING
        self.robot.cmd_vel(0.0, 0.0)
        frames = getattr(self.services, "stand_frames", None)
        if self._held is None:
            self._held = now
            self._frames0 = len(frames) if frames is not None else 0
            if self.services is not None:  # the camera at its full standing rate for the dwell
                self.services.frames_wanted_until = max(self.services.frames_wanted_until,
                                                        now + self.max_dwell_factor * self.dwell)
        held = now - self._held
        # the dwell, and until the pairs it takes at the standing rate reached the detectors (a
        # frame dropped, frozen or late is waited for, up to max_dwell_factor times the dwell)
        want = max(1, int(round(self.dwell * self.camera_rate)) - 1) if frames is not None else 0
        got = len(frames) - self._frames0 if frames is not None else 0
        if held >= self.dwell and (got >= want or held >= self.max_dwell_factor * self.dwell):
            self._i += 1
            self._held = None
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        # done: a later look under the same key starts afresh; preempted: it goes on from here
        self._resume_i = 0 if new_status == Status.SUCCESS else getattr(self, "_i", 0)
        if new_status == Status.SUCCESS:
            self._resume_key = None
        if self.connected:
            self.robot.cmd_vel(0.0, 0.0)


APPROACH_BUDGET = 90.0  # s of simulated time for a whole approach
LOOK_BUDGET = 40.0  # s of simulated time for a look (every heading and its dwell)


def approach(name: str, goal: Callable, *, budget: float = APPROACH_BUDGET, **kwargs) -> SimBudget:
    """An ``Approach`` (same arguments) under a ``SimBudget`` of ``budget`` s."""
    return SimBudget(Approach(name, goal, **kwargs), budget)


def look(name: str, headings: Callable, *, budget: float = LOOK_BUDGET, **kwargs) -> SimBudget:
    """A ``Look`` (same arguments) under a ``SimBudget`` of ``budget`` s."""
    return SimBudget(Look(name, headings, **kwargs), budget)
