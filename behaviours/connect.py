"""``Connected``: the one way a behaviour gets its robot (and the robot-side services).

``setup(robot=..., services=...)`` connects the node (py_trees passes a tree's ``setup`` keyword
arguments to every node). A node ticked before that says so in one sentence instead of failing
with ``'NoneType' object has no attribute ...`` somewhere inside.

Parameters, like a ROS node's, are taken at setup: a node with a ``params_path`` whose constructor
was given no parameters takes them from the robot's parameter set (``services.robot_params``, a
``behaviours.params.RobotParams``, from ``mission run --params FILE``) when the services carry
one; otherwise it keeps its defaults.
"""

from __future__ import annotations


class Connected:
    """Mixin for py_trees behaviours and decorators that talk to the robot (put it first among the
    bases). ``robot`` raises a clear error until ``setup(robot=...)``; ``services`` is what setup
    got (None without)."""

    _robot = None
    services = None
    #: where this node's parameters are in ``behaviours.params.RobotParams`` (a dotted path, e.g.
    #: ``behaviours.approach``); None: it has none there
    params_path: str | None = None
    _params_fixed = False

    def use_params(self, params, default) -> None:
        """``self.params``: ``params`` when given (kept at setup), else ``default`` (replaced at
        setup by the robot's parameter set where the services carry one)."""
        self._params_fixed = params is not None
        self.params = default if params is None else params

    def take_params(self, robot_params) -> None:
        """This node's parameters from the robot's parameter set (unless its constructor got its own)."""
        if self.params_path is not None and not self._params_fixed:
            self.params = robot_params.get(self.params_path)

    def setup(self, **kwargs) -> None:
        robot = kwargs.get("robot")
        if robot is None:
            raise ValueError(f"{type(self).__name__} {self.name!r}: setup() needs robot=... "
                             "(a tree: tree.setup(robot=robot, services=services))")
        self._robot = robot
        self.services = kwargs.get("services", self.services)
        robot_params = getattr(self.services, "robot_params", None)
        if robot_params is not None:
            self.take_params(robot_params)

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
