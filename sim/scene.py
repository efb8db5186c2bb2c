"""The bodies of a world in pybullet, as the simulator built them: walls, faces, posters, rings on
their pegs, wells, coins, the blocked_path fault's boxes (``Scene``), and the dimensions they are
built with. Shared by the simulator, which builds and steps them, the simulated robot, which senses
them and hooks rings, and the fault injector.
"""

from __future__ import annotations

from dataclasses import dataclass, field

RING_STANDOFF = 0.08  # ring centre in front of the wall surface (on its peg), m
WELL_WALL = 0.01  # thickness of a well's tube wall, m
COIN_RADIUS = 0.012
COIN_THICKNESS = 0.004
COIN_MASS = 0.005


@dataclass
class RingBody:
    index: int
    colour: str
    body: int
    peg: int | None  # constraint holding it on the wall, None once taken
    centre: tuple[float, float, float]
    normal: tuple[float, float]
    held_by_hook: bool = False
    hook_constraint: int | None = None
    orn: tuple = (0.0, 0.0, 0.0, 1.0)  # on its peg (a ring hung back goes to the peg it hangs on)


@dataclass
class WellBody:
    index: int
    colour: str
    body: int
    x: float
    y: float
    radius: float
    height: float


@dataclass
class FaceBody:
    name: str
    body: int
    centre: tuple[float, float, float]
    normal: tuple[float, float]


@dataclass
class PosterBody:
    image: str
    body: int
    centre: tuple[float, float, float]
    normal: tuple[float, float]


@dataclass
class Scene:
    floor: int = -1
    walls: list[int] = field(default_factory=list)
    faces: list[FaceBody] = field(default_factory=list)
    posters: list[PosterBody] = field(default_factory=list)
    rings: list[RingBody] = field(default_factory=list)
    pegs: list = field(default_factory=list)  # (centre, orientation, wall normal) of every ring's peg
    wells: list[WellBody] = field(default_factory=list)
    coins: list[int] = field(default_factory=list)
    boxes: list[int] = field(default_factory=list)  # the blocked_path fault's boxes, while they stand
