"""The robot's parameter set: every parameter dataclass of the robot side, nested by namespace,
with the values the mission uses (which are not always a dataclass's own defaults: the mission's
localization spins up to 4 times, its second exploration tour looks from nearer, ...).

``RobotParams()`` is the mission as it has always run. ``mission.params`` reads and writes it as a
YAML parameter file (``mission params``, ``mission run --params FILE``); the services carry it
(``RobotServices(robot_params=...)``) and each node takes its part at setup
(``behaviours.connect.Connected.params_path``). Nothing here is simulator or ground-truth
configuration.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from behaviours.arm import ArmParams
from behaviours.localize import LocalizeParams
from behaviours.motion import ApproachParams
from behaviours.services import ServiceParams
from behaviours.wander import SECOND_PASS
from navigation.exploration import ExplorationParams
from navigation.follower import FinalPoseParams, ProgressParams, PurePursuitParams
from perception.coins import CoinParams
from perception.cylinders import CylinderParams
from perception.faces import FaceParams
from perception.rings import RingParams
from perception.robustifier import RobustifierParams


@dataclass(frozen=True)
class FollowerParams:
    """The path follower of ``Approach`` (``navigation.follower``). Its goal tolerances and its
    no-progress time come from ``behaviours.approach`` (``coarse_xy_tolerance``,
    ``coarse_yaw_tolerance``, ``no_progress``), not from here."""

    pure_pursuit: PurePursuitParams = field(default_factory=PurePursuitParams)
    final_pose: FinalPoseParams = field(default_factory=FinalPoseParams)
    progress: ProgressParams = field(default_factory=ProgressParams)


@dataclass(frozen=True)
class BehaviourParams:
    """The tree's nodes: approach (with its follower), arm, localize, exploration."""

    approach: ApproachParams = field(default_factory=ApproachParams)
    follower: FollowerParams = field(default_factory=FollowerParams)
    arm: ArmParams = field(default_factory=ArmParams)
    #: the mission's localization: up to 4 spins, 3 s apart
    localize: LocalizeParams = field(default_factory=lambda: LocalizeParams(attempts=4, retry_delay=3.0))
    #: the first exploration tour
    exploration: ExplorationParams = field(default_factory=ExplorationParams)
    #: the second tour (a search for what the first missed): walls seen from nearer, more head-on
    second_pass: ExplorationParams = SECOND_PASS


@dataclass(frozen=True)
class PerceptionParams:
    """The detectors and the robustifier (``mission.run.build_perception``)."""

    faces: FaceParams = field(default_factory=FaceParams)
    rings: RingParams = field(default_factory=RingParams)
    cylinders: CylinderParams = field(default_factory=CylinderParams)
    coins: CoinParams = field(default_factory=CoinParams)
    robustifier: RobustifierParams = field(default_factory=RobustifierParams)


@dataclass(frozen=True)
class RobotParams:
    """Everything the robot side is parameterized by (see the module docstring)."""

    services: ServiceParams = field(default_factory=ServiceParams)
    behaviours: BehaviourParams = field(default_factory=BehaviourParams)
    perception: PerceptionParams = field(default_factory=PerceptionParams)

    def get(self, path: str):
        """The part at a dotted path (``behaviours.approach``)."""
        node = self
        for name in path.split("."):
            node = getattr(node, name)
        return node
