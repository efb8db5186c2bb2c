"""Localization: spin in place (one full turn) while the particle filter converges; retried a few
seconds apart when it does not, the later attempts from particles spread over the whole free space."""

from __future__ import annotations

import math
from dataclasses import dataclass

import py_trees

from behaviours import events, keys, recovery
from behaviours.connect import Connected
from behaviours.motion import drive
from robot_api.geometry import wrap_angle

Access = py_trees.common.Access
Status = py_trees.common.Status


@dataclass(frozen=True)
class LocalizeParams:
    omega: float = 0.8  # rad/s
    turn: float = 2 * math.pi  # at least this much turning before converging counts
    budget: float = 40.0  # s of simulated time
    converged_xy: float = 0.08  # m, spread of the filter's main mode
    converged_yaw: float = math.radians(4)
    converged_mass: float = 0.9
    settle: float = 0.6  # s standing still after the turn (a last look without motion blur)
    attempts: int = 1  # spins of up to ``budget`` s each before FAILURE
    retry_delay: float = 3.0  # s standing still between two attempts
    global_retry: bool = True  # attempts after the first start from particles over the whole free space


class Localize(Connected, py_trees.behaviour.Behaviour):
    """Turn in place at least one full turn; SUCCESS once the filter has converged. An attempt
    that has not converged within its budget (simulated time) is retried ``retry_delay`` s later,
    standing still, up to ``attempts`` attempts (each retry is a ``retry_later`` recovery; with
    ``global_retry`` and the robot's services, a retry first spreads the particles over the whole
    free space); then FAILURE, the feedback naming what was tried.

    Args:
        name: behaviour name.
        params: turn rate, budget, attempts and convergence thresholds (kept at setup).
        default: the parameters without ``params`` until setup brings the robot's
            (``behaviours.localize``); ``LocalizeParams()`` if None.

    Blackboard:
        POSE [r], POSE_SPREAD [r], RING [r] (turns gentle with a ring on the hook), LOCALIZED [w]
    """

    params_path = "behaviours.localize"

    def __init__(self, name: str = "Localize", params: LocalizeParams | None = None, *,
                 default: LocalizeParams | None = None):
        super().__init__(name)
        self.use_params(params, default or LocalizeParams())
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.POSE, access=Access.READ)
        self.bb.register_key(key=keys.POSE_SPREAD, access=Access.READ)
        self.bb.register_key(key=keys.RING, access=Access.READ)
        self.bb.register_key(key=keys.LOCALIZED, access=Access.WRITE)
        self.services = None

    def initialise(self) -> None:
        self._attempt = 1
        self._first_t0 = self.robot.now()
        self._wait_until = None
        self._global = False
        self._start_attempt()

    def _start_attempt(self) -> None:
        self._t0 = self.robot.now()
        self._turned = 0.0
        self._last = None
        self._stopped_at = None

    def _tried(self) -> str:
        p = self.params
        spent = self.robot.now() - self._first_t0
        what = f"{self._attempt} spin{'s' if self._attempt > 1 else ''} of up to {p.budget:g} s"
        if self._attempt > 1:
            what += f", {p.retry_delay:g} s apart"
            if self._global:
                what += ", the later ones from particles over the whole free space"
        return f"{what}, {spent:.0f} s in all"

    def update(self) -> Status:
        p = self.params
        now = self.robot.now()
        pose = self.bb.get(keys.POSE)
        if pose is not None:
            if self._last is not None:
                self._turned += abs(wrap_angle(pose[2] - self._last))
            self._last = pose[2]
        if self._wait_until is not None:  # between two attempts: standing still
            self.robot.cmd_vel(0.0, 0.0)
            if now < self._wait_until:
                return Status.RUNNING
            self._wait_until = None
            self._attempt += 1
            pf = getattr(self.services, "pf", None)
            if p.global_retry and hasattr(pf, "initialise_global"):
                pf.initialise_global()
                pf.recovery = True
                self._global = True
            self._start_attempt()
        if now - self._t0 > p.budget:
            self.robot.cmd_vel(0.0, 0.0)
            xy, yaw, mass = self.bb.get(keys.POSE_SPREAD)
            why = f"not converged within {p.budget:g} s (spread {xy:.2f} m, {math.degrees(yaw):.0f} deg, mode {mass:.0%})"
            if self._attempt < p.attempts:
                self._wait_until = now + p.retry_delay
                recovery.record(self.bb, now, "retry_later", f"localization attempt {self._attempt} of {p.attempts} "
                                                              f"{why}: next in {p.retry_delay:g} s")
                self.feedback_message = f"{why}: attempt {self._attempt + 1} in {p.retry_delay:g} s"
                return Status.RUNNING
            self.feedback_message = f"{why}; tried {self._tried()}"
            return Status.FAILURE
        if self._turned < p.turn:
            drive(self, 0.0, p.omega)
            self.feedback_message = f"turned {math.degrees(self._turned):.0f} deg"
            return Status.RUNNING
        self.robot.cmd_vel(0.0, 0.0)
        if self._stopped_at is None:
            self._stopped_at = now
        if now - self._stopped_at < p.settle:
            return Status.RUNNING
        xy, yaw, mass = self.bb.get(keys.POSE_SPREAD)
        if xy <= p.converged_xy and yaw <= p.converged_yaw and mass >= p.converged_mass:
            self.bb.set(keys.LOCALIZED, True)
            events.log(self.bb, now, f"localized at ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.2f}), "
                                                  f"spread {xy * 100:.1f} cm {math.degrees(yaw):.1f} deg")
            self.feedback_message = "converged"
            return Status.SUCCESS
        # not yet: another turn
        self._turned = 0.0
        self._stopped_at = None
        self.feedback_message = f"spread {xy:.2f} m {math.degrees(yaw):.1f} deg: turning again"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.connected:
            self.robot.cmd_vel(0.0, 0.0)
