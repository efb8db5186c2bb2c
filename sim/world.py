"""The world model (WORLD_FORMAT.md): a world's map, the robot's start, its people, rings,
cylinders (wells) and posters, where they stand on their walls, and the gallery of faces.

The world model is ground truth: only the simulator, the scoring and test harnesses read it.
Reading and validating world files (``load_world``, ``validate_world``) is ``sim/world_file.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from navigation.grid import OccupancyGrid
from sim.placement import WallField, WallMount, wall_mount

N_FACES = 100  # skimage.data.lfw_subset(): 100 faces then 100 non-faces
FACE_SIZE = 0.30  # edge of a face picture on a wall, metres
POSTER_SIZE = 0.30
RING_RADIUS = 0.07  # centre-line radius of the torus
RING_TUBE = 0.015  # tube radius; the hole is RING_RADIUS - RING_TUBE = 5.5 cm
RING_MASS = 0.05  # kg


class WorldError(ValueError):
    """A world file that cannot be loaded or is invalid; the message is one line."""


@dataclass(frozen=True)
class Person:
    name: str
    face: int
    at: tuple[float, float]
    height: float = 0.35
    role: str = "woman"
    prefers: tuple[str, str] | None = None  # (hair_length, hair_colour), gargamel only
    approves: tuple[str, ...] | None = None  # gargamel only; None = every matching woman
    hair: tuple[str, str] | None = None  # (length, colour)
    favourite_colour: str | None = None
    will_marry: bool | None = None


@dataclass(frozen=True)
class Ring:
    colour: str
    at: tuple[float, float]
    height: float = 0.4


@dataclass(frozen=True)
class Cylinder:
    colour: str
    at: tuple[float, float]
    radius: float = 0.12
    height: float = 0.4


@dataclass(frozen=True)
class Poster:
    image: str  # nonface:<i>, ring:<colour>, or an absolute path to a PNG
    at: tuple[float, float]
    height: float = 0.35


@dataclass(frozen=True, eq=False)
class World:
    path: str
    name: str
    grid: OccupancyGrid
    wall_height: float
    time_budget: float
    start: tuple[float, float, float]
    initial_guess: tuple[float, float, float]
    people: tuple[Person, ...]
    rings: tuple[Ring, ...]
    cylinders: tuple[Cylinder, ...]
    posters: tuple[Poster, ...]
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def gargamel(self) -> Person:
        return next(p for p in self.people if p.role == "gargamel")

    @property
    def women(self) -> tuple[Person, ...]:
        return tuple(p for p in self.people if p.role == "woman")

    def person(self, name: str) -> Person:
        return next(p for p in self.people if p.name == name)

    def wall_mount(self, at: tuple[float, float]) -> WallMount:
        """The wall mount for a point near a wall (cached per point)."""
        key = ("mount", at)
        if key not in self._cache:
            self._cache[key] = wall_mount(self.grid, at, self._wall_field())
        return self._cache[key]

    def _wall_field(self):
        if "field" not in self._cache:
            self._cache["field"] = WallField.from_grid(self.grid)
        return self._cache["field"]

    def wall_clearance(self, x: float, y: float) -> float:
        """Distance (m) from a point to the nearest occupied cell's boundary."""
        return self._wall_field().clearance(x, y)


def object_footprints(world: World) -> list[tuple[str, float, float, float]]:
    """(key, x, y, radius) of every object where it really stands (wall objects snapped)."""
    out = []
    for i, p in enumerate(world.people):
        m = world.wall_mount(p.at)
        out.append((f"people[{i}]", m.x, m.y, FACE_SIZE / 2))
    for i, r in enumerate(world.rings):
        m = world.wall_mount(r.at)
        out.append((f"rings[{i}]", m.x, m.y, RING_RADIUS + RING_TUBE))
    for i, p in enumerate(world.posters):
        m = world.wall_mount(p.at)
        out.append((f"posters[{i}]", m.x, m.y, POSTER_SIZE / 2))
    for i, c in enumerate(world.cylinders):
        out.append((f"cylinders[{i}]", c.at[0], c.at[1], c.radius))
    return out


def gallery_faces() -> np.ndarray:
    """The 100 LFW faces (uint8, 25x25) then 100 non-faces of ``skimage.data.lfw_subset()``."""
    from skimage.data import lfw_subset

    return np.clip(np.rint(lfw_subset() * 255.0), 0, 255).astype(np.uint8)
