"""``Connected``: the one way a behaviour gets its robot (and the robot-side services).

``setup(robot=..., services=...)`` connects the node (py_trees passes a tree's ``setup`` keyword
arguments to every node). A node ticked before that says so in one sentence instead of failing
with ``'NoneType' object has no attribute ...`` somewhere inside.
"""

from __future__ import annotations


class Connected:
    """Mixin for py_trees behaviours and decorators that talk to the robot (put it first among the
    bases). ``robot`` raises a clear error until ``setup(robot=...)``; ``services`` is what setup
    got (None without)."""

    _robot = None
    services = None

    def setup(self, **kwargs) -> None:
        robot = kwargs.get("robot")
        if robot is None:
            raise ValueError(f"{type(self).__name__} {self.name!r}: setup() needs robot=... "
                             "(a tree: tree.setup(robot=robot, services=services))")
        self._robot = robot
        self.services = kwargs.get("services", self.services)

    @property
    def robot(self):
        if self._robot is None:
            raise RuntimeError(f"{type(self).__name__} {self.name!r} is not set up: call setup(robot=..., "
                               "services=...) on it (or tree.setup(...) on its tree) before ticking it")
        return self._robot

    @property
    def connected(self) -> bool:
        """Whether setup gave it a robot."""
        return self._robot is not None
