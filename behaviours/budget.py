"""``SimBudget``: a time budget in simulated time around any behaviour, shown in the tree.

py_trees' own ``Timeout`` decorator counts wall-clock time, which is wrong for a simulation that
runs faster (or slower) than real time; this one reads the robot's clock. The budget is in the
node's name ("Within 90 s"), so ``mission tree`` shows every budget where it applies.
"""

from __future__ import annotations

import py_trees

from behaviours.connect import Connected

Status = py_trees.common.Status


class SimBudget(Connected, py_trees.decorators.Decorator):
    """Ticks its child; FAILURE (the child stopped) once the child has been running more than
    ``budget`` s of simulated time since it started, with the feedback message ``"budget of 90 s
    exceeded (<what the child was doing>)"``. Otherwise the child's status.

    Args:
        child: the behaviour under the budget.
        budget: seconds of simulated time (> 0).
        name: the node's name; by default ``"Within <budget> s"``.
    """

    def __init__(self, child: py_trees.behaviour.Behaviour, budget: float, *, name: str | None = None):
        if not budget > 0:
            raise ValueError(f"budget: expected > 0 s of simulated time, got {budget}")
        super().__init__(name=name or f"Within {budget:g} s", child=child)
        self.budget = float(budget)
        self._t0 = 0.0

    def initialise(self) -> None:
        self._t0 = self.robot.now()
        self.feedback_message = ""

    def update(self) -> Status:
        status = self.decorated.status
        if status == Status.RUNNING and self.robot.now() - self._t0 > self.budget:
            doing = self.decorated.feedback_message
            self.feedback_message = f"budget of {self.budget:g} s exceeded" + (f" ({doing})" if doing else "")
            return Status.FAILURE
        self.feedback_message = self.decorated.feedback_message
        return status
