"""Arm behaviours: toss a coin into a well, pick a ring with the hook, hang it back or put it
down, stow the arm.

Each is a short sequence of joint targets; each waits for the joints to get there (from the arm's
own joint states) within a budget, and checks its outcome from the arm's own sensing (coins left,
load on the hook).
"""

from __future__ import annotations

import logging

import math
from dataclasses import dataclass
from typing import Callable

import py_trees

from behaviours import events, keys, recovery
from behaviours.connect import Connected

Access = py_trees.common.Access
Status = py_trees.common.Status

TIP_REACH = 0.14  # m right of the base centre with the arm retracted (the arm's geometry)


@dataclass(frozen=True)
class ArmParams:
    joint_tolerance: float = 0.006  # m
    step_budget: float = 6.0  # s for each joint move
    coin_lift: float = 0.52  # tine height over a well (m)
    coin_settle: float = 1.5  # s for the coin to fall
    ring_below: float = 0.02  # tine this far below the ring's centre when it goes in
    ring_lift: float = 0.10  # then lifted this much (the tine meets the hole's top 7.5 cm up; 2.5 cm spare for a low estimate)
    ring_past: float = 0.04  # tine tip this far past the ring's plane
    min_ring_load: float = 0.2  # N on the hook that means a ring hangs there
    stow_lift: float = 0.30
    stow_lift_loaded: float = 0.46  # with a ring on the hook: it hangs clear of the base

def right_offset(pose, point) -> tuple[float, float]:
    """(distance to the right, distance forward) of a map point from the base pose."""
    dx, dy = point[0] - pose[0], point[1] - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (s * dx - c * dy, c * dx + s * dy)


class _ArmSequence(Connected, py_trees.behaviour.Behaviour):
    """Runs a list of steps: joint targets to reach, or actions; subclasses build the list."""

    params_path = "behaviours.arm"

    def __init__(self, name: str, params: ArmParams | None = None):
        super().__init__(name)
        self.use_params(params, ArmParams())
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.POSE, access=Access.READ)

    def steps(self) -> list | None:  # pragma: no cover - abstract
        raise NotImplementedError

    def initialise(self) -> None:
        self._steps = self.steps()
        self._i = 0
        self._t = self.robot.now()
        self._started = False
        self.robot.cmd_vel(0.0, 0.0)

    def update(self) -> Status:
        if self._steps is None:
            return Status.FAILURE
        now = self.robot.now()
        while self._i < len(self._steps):
            kind, arg = self._steps[self._i]
            if kind == "move":
                if not self._started:
                    self.robot.arm.command(**arg)
                    self._started = True
                    self._t = now
                st = self.robot.arm.state()
                done = all(abs(st.positions["arm_" + j] - v) <= self.params.joint_tolerance for j, v in arg.items())
                if not done:
                    if now - self._t > self.params.step_budget:
                        self.feedback_message = f"arm did not reach {arg} (at {st.positions})"
                        return Status.FAILURE
                    return Status.RUNNING
            elif kind == "wait":
                if not self._started:
                    self._started = True
                    self._t = now
                if now - self._t < arg:
                    return Status.RUNNING
            elif kind == "do":
                result = arg()
                if result is not None and result is not True:
                    self.feedback_message = str(result)
                    return Status.FAILURE
            self._i += 1
            self._started = False
        return Status.SUCCESS

    def _through_ring(self, pose, target, what: str) -> float | None:
        """The extension that puts the tine ``ring_past`` beyond the plane of a ring at ``target``
        (a ring to pick, or the peg to hang one on), or None with the reason in the feedback."""
        p = self.params
        right, fwd = right_offset(pose, target)
        ext = right + p.ring_past - TIP_REACH
        lo, hi = self.robot.arm.limits()["arm_extend"]
        if hi < ext <= hi + p.ring_past / 2:  # a little far: the tine still passes the ring's plane
            ext = hi
        if not (lo <= ext <= hi) or abs(fwd) > 0.03:
            self.feedback_message = f"{what} out of reach: {right:.2f} m right, {fwd:.2f} m ahead"
            return None
        return ext

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.connected:  # preempted: retract safely
            self.robot.arm.command(extend=0.0)


class TossCoin(_ArmSequence):
    """Put the tine over the well (from the well's estimated position relative to the base) and
    release a coin; SUCCESS when the dispenser counted one coin out. Needs a free hook.

    Args:
        well: callable of the blackboard client -> well centre (x, y) in the map frame, or None.
    """

    def __init__(self, name: str, well: Callable, params: ArmParams | None = None, extra_keys=()):
        super().__init__(name, params)
        self.well = well
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)

    def steps(self):
        centre = self.well(self.bb)
        pose = self.bb.get(keys.POSE)
        if centre is None or pose is None:
            self.feedback_message = "no well to toss into"
            return None
        right, fwd = right_offset(pose, centre)
        lim = self.robot.arm.limits()["arm_extend"]
        ext = right - TIP_REACH
        if not (lim[0] <= ext <= lim[1]) or abs(fwd) > 0.06:
            self.feedback_message = f"well out of reach: {right:.2f} m right, {fwd:.2f} m ahead"
            return None
        p = self.params
        state = self.robot.arm.state()
        if state.hook_load >= p.min_ring_load:
            # the coin leaves at the tine's tip, where a ring on the hook hangs: it would land in
            # the ring's lower arc (and the ring sweep into the well's rim), not in the well
            self.feedback_message = f"a ring is on the hook ({state.hook_load:.2f} N): the coin would fall into it"
            return None
        before = state.coins_left

        def release():
            if not self.robot.arm.release_coin():
                return "no coins left"
            return None

        def check():
            if self.robot.arm.state().coins_left != before - 1:
                return "the dispenser did not release a coin"
            events.log(self.bb, self.robot.now(), "coin released over the well")
            return None

        return [("move", {"lift": p.coin_lift, "extend": 0.0}), ("move", {"extend": ext}), ("do", release),
                ("wait", p.coin_settle), ("do", check), ("move", {"extend": 0.0}),
                ("move", {"lift": stow_height(self.robot, p)})]


class PickRing(_ArmSequence):
    """Pass the tine through the ring's hole and lift; SUCCESS when the hook feels the ring.

    Args:
        ring: callable of the blackboard client -> (x, y, z) of the ring centre (map frame), or None.
    """

    def __init__(self, name: str, ring: Callable, params: ArmParams | None = None, extra_keys=()):
        super().__init__(name, params)
        self.ring = ring
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)

    def steps(self):
        target = self.ring(self.bb)
        pose = self.bb.get(keys.POSE)
        if target is None or pose is None:
            self.feedback_message = "no ring to pick"
            return None
        p = self.params
        ext = self._through_ring(pose, target, "ring")
        if ext is None:
            return None
        z = target[2]

        def check():
            load = self.robot.arm.state().hook_load
            if load < p.min_ring_load:
                return f"no ring on the hook (load {load:.2f} N)"
            events.log(self.bb, self.robot.now(), f"ring on the hook ({load:.2f} N)")
            return None

        return [("move", {"lift": z - p.ring_below, "extend": 0.0}), ("move", {"extend": ext}),
                ("move", {"lift": z - p.ring_below + p.ring_lift}), ("move", {"extend": 0.0}), ("do", check)]


def stow_height(robot, params: ArmParams) -> float:
    """Travel height of the tine: higher when a ring hangs on it (the ring must clear the base)."""
    return params.stow_lift_loaded if robot.arm.state().hook_load >= params.min_ring_load else params.stow_lift


class StowArm(_ArmSequence):
    """Retract and lower the arm to its travel position."""

    def steps(self):
        return [("move", {"extend": 0.0}), ("move", {"lift": stow_height(self.robot, self.params)})]


class _PutDown(_ArmSequence):
    """An arm sequence that lets the ring on the hook go on purpose: ``RELEASING`` is True while it
    runs, so that ``HookWatch`` does not take the hook's lost load for a ring that fell."""

    def __init__(self, name: str, params: ArmParams | None = None):
        super().__init__(name, params)
        self.bb.register_key(key=keys.RELEASING, access=Access.WRITE)

    def initialise(self) -> None:
        self.bb.set(keys.RELEASING, True)
        super().initialise()

    def terminate(self, new_status: Status) -> None:
        self.bb.set(keys.RELEASING, False)
        super().terminate(new_status)

    def _check(self, done: str):
        def check():
            load = self.robot.arm.state().hook_load
            if load >= self.params.min_ring_load:
                return f"the ring is still on the hook ({load:.2f} N)"
            events.log(self.bb, self.robot.now(), done)
            return None
        return check


class DropRing(_PutDown):
    """Put the ring down: reach out, lower the tine until the ring nearly touches the floor, open
    the hook, pull the tine out of the ring; then check the hook feels nothing.

    Blackboard:
        RELEASING [w] (True while it runs: the hook's load goes on purpose)
    """

    def steps(self):
        p = self.params
        lo, hi = self.robot.arm.limits()["arm_lift"]
        out = self.robot.arm.limits()["arm_extend"][1]

        def drop():
            self.robot.arm.drop_ring()

        return [("move", {"lift": p.stow_lift_loaded}), ("move", {"extend": out}), ("move", {"lift": lo + 0.01}),
                ("do", drop), ("wait", 0.5), ("move", {"extend": 0.0}), ("do", self._check("ring dropped")),
                ("move", {"lift": p.stow_lift})]


class HangRing(_PutDown):
    """Hang the ring on the hook back on the peg it was taken from: the pick in reverse. From the
    pick pose, the tine (at the height it lifted the ring to) reaches out as far as it did, comes
    down to where it went in (the peg takes the ring on the way), and is pulled out of the hole;
    SUCCESS when the hook feels nothing.

    Args:
        ring: callable of the blackboard client -> (x, y, z) of the ring's centre on its peg (map
            frame, as estimated before it was picked), or None.

    Blackboard:
        RELEASING [w] (True while it runs)
    """

    def __init__(self, name: str, ring: Callable, params: ArmParams | None = None, extra_keys=()):
        super().__init__(name, params)
        self.ring = ring
        for k in extra_keys:
            self.bb.register_key(key=k, access=Access.READ)

    def steps(self):
        target = self.ring(self.bb)
        pose = self.bb.get(keys.POSE)
        if target is None or pose is None:
            self.feedback_message = "no peg to hang the ring on"
            return None
        p = self.params
        ext = self._through_ring(pose, target, "peg")
        if ext is None:
            return None
        z = target[2]
        return [("move", {"lift": z - p.ring_below + p.ring_lift, "extend": 0.0}), ("move", {"extend": ext}),
                ("move", {"lift": z - p.ring_below}), ("move", {"extend": 0.0}),
                ("do", self._check("ring hung back on its peg")), ("move", {"lift": p.stow_lift})]


class HookWatch(Connected, py_trees.behaviour.Behaviour):
    """Notices a ring lost from the hook: the story holds a ring (``RING``) but the hook has felt
    no load for ``ticks`` ticks in a row while nothing put it down (``RELEASING``). Then the ring
    is no longer held (``RING`` None), the place where it fell (under the tine, right of the
    base) is not to be picked from, a ``ring_lost`` recovery is recorded, and SUCCESS for that
    tick; FAILURE otherwise (the selector goes on to the jobs).

    Blackboard:
        RING [w], DROPPED [w], POSE [r], RELEASING [r]
    """

    params_path = "behaviours.arm"

    def __init__(self, name: str = "Ring still on the hook?", params: ArmParams | None = None, ticks: int = 3):
        super().__init__(name)
        self.use_params(params, ArmParams())
        self.ticks = ticks
        self.bb = self.attach_blackboard_client(name=name)
        for k in (keys.RING, keys.DROPPED):
            self.bb.register_key(key=k, access=Access.WRITE)
        for k in (keys.POSE, keys.RELEASING):
            self.bb.register_key(key=k, access=Access.READ)
        self._light = 0

    def update(self) -> Status:
        ring = self.bb.get(keys.RING)
        if ring is None or self.bb.get(keys.RELEASING):
            self._light = 0
            return Status.FAILURE
        load = self.robot.arm.state().hook_load
        self._light = self._light + 1 if load < self.params.min_ring_load else 0
        if self._light < self.ticks:
            self.feedback_message = f"{ring} ring on the hook ({load:.2f} N)"
            return Status.FAILURE
        self._light = 0
        now = self.robot.now()
        pose = self.bb.get(keys.POSE)
        self.bb.set(keys.RING, None)
        if pose is not None:
            c, s = math.cos(pose[2]), math.sin(pose[2])
            reach = TIP_REACH + self.robot.arm.state().positions.get("arm_extend", 0.0)
            self.bb.set(keys.DROPPED, list(self.bb.get(keys.DROPPED)) + [(pose[0] + reach * s, pose[1] - reach * c)])
        events.log(self.bb, now, f"the {ring} ring is no longer on the hook (load {load:.2f} N)", level=logging.WARNING)
        recovery.record(self.bb, now, "ring_lost", f"hook load {load:.2f} N < {self.params.min_ring_load:g} N "
                                                    f"with the {ring} ring held")
        self.feedback_message = f"the {ring} ring fell off the hook"
        return Status.SUCCESS
