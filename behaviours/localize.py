"""Localization: spin in place (one full turn) while the particle filter converges."""

from __future__ import annotations

import math
from dataclasses import dataclass

import py_trees

from behaviours import keys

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


class Localize(py_trees.behaviour.Behaviour):
    """Turn in place at least one full turn; SUCCESS once the filter has converged, FAILURE when
    the budget (simulated time) runs out.

    Args:
        name: behaviour name.
        params: turn rate, budget and convergence thresholds.

    Blackboard:
        POSE [r], POSE_SPREAD [r], LOCALIZED [w], EVENTS [w]
    """

    def __init__(self, name: str = "Localize", params: LocalizeParams | None = None):
        super().__init__(name)
        self.params = params or LocalizeParams()
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.POSE, access=Access.READ)
        self.bb.register_key(key=keys.POSE_SPREAD, access=Access.READ)
        self.bb.register_key(key=keys.LOCALIZED, access=Access.WRITE)
        self.bb.register_key(key=keys.EVENTS, access=Access.WRITE)
        self.robot = None

    def setup(self, **kwargs) -> None:
        self.robot = kwargs["robot"]

    def initialise(self) -> None:
        self._t0 = self.robot.now()
        self._turned = 0.0
        self._last = None
        self._stopped_at = None

    def update(self) -> Status:
        p = self.params
        now = self.robot.now()
        pose = self.bb.get(keys.POSE)
        if pose is not None:
            if self._last is not None:
                self._turned += abs(math.remainder(pose[2] - self._last, 2 * math.pi))
            self._last = pose[2]
        if now - self._t0 > p.budget:
            self.feedback_message = f"not converged within {p.budget:g} s"
            self.robot.cmd_vel(0.0, 0.0)
            return Status.FAILURE
        if self._turned < p.turn:
            self.robot.cmd_vel(0.0, p.omega)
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
            self.bb.get(keys.EVENTS).append((now, f"localized at ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.2f}), "
                                                  f"spread {xy * 100:.1f} cm {math.degrees(yaw):.1f} deg"))
            self.feedback_message = "converged"
            return Status.SUCCESS
        # not yet: another turn
        self._turned = 0.0
        self._stopped_at = None
        self.feedback_message = f"spread {xy:.2f} m {math.degrees(yaw):.1f} deg: turning again"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.robot is not None:
            self.robot.cmd_vel(0.0, 0.0)
