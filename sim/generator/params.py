"""Sizes and margins of generated worlds (``GeneratorParams``), in metres and radians."""

from __future__ import annotations

import math
from dataclasses import dataclass

from robot_api.platform import ROBOT_RADIUS

RESOLUTION = 0.05


@dataclass(frozen=True)
class GeneratorParams:
    """Sizes and margins of generated worlds (metres, radians). Defaults are the documented ones."""

    resolution: float = RESOLUTION
    arena_min: float = 5.0  # interior edge length range
    arena_max: float = 6.6
    wall_thickness: tuple[float, float] = (0.055, 0.095)  # drawn polygon width; rasterises to 2-3 cells
    max_rotation: float = math.radians(4.0)
    rotation_probability: float = 0.75
    margin: float = 0.25  # unknown border around the arena
    robot_clearance: float = ROBOT_RADIUS + 0.05  # free space the robot needs around its centre
    comfort_radius: float = 0.45  # passages narrower than twice this are "narrow"
    approach_distance: float = 0.5  # approach spot in front of faces, rings and posters
    well_approach: float = 0.45  # approach spots around a well
    wall_offset: tuple[float, float] = (0.15, 0.30)  # `at` in front of the wall surface
    corner_clearance: float = 0.45  # no other wall in front of the wall plane within this
    max_normal_error: float = math.radians(5.0)  # snapped normal vs the drawn wall's direction
    face_spacing: float = 1.2  # between faces and face-like posters (robustifier merge distance)
    ring_spacing: float = 0.8  # between rings and ring pictures
    object_spacing: float = 0.6  # between any two wall objects
    well_wall_passage: float = 0.65  # between a well and the walls (validity asks 0.5)
    well_well_passage: float = 0.8  # between two wells
    well_object_distance: float = 0.9  # between a well's centre and any wall object
    well_radius: float = 0.12
    start_clearance: float = 0.4
    layout_tries: int = 40
    placement_tries: int = 8
    candidate_tries: int = 400


@dataclass(frozen=True)
class HardParams:
    """Hard placements (``generate_world(..., hard=...)``, ``generate_map_world``): a share of the
    wall objects and wells drawn, by the seed, at places our plain arenas never have.

    Wall-object kinds (``WALL_KINDS``): ``pillar`` (on a pillar or free-standing post: a small
    occupied blob), ``clutter`` (on a wall with a small blob within ``clutter_reach``), ``corner``
    (another wall within ``corner_reach`` in front of the object's plane: a concave corner),
    ``wall_end`` (the wall behind ends within 5 cm of the object's edge), ``door`` (a wall end with
    another wall ``door_width`` across the gap). Well kind: ``narrow`` (``narrow_passage`` to the
    nearest wall instead of the plain ``well_wall_passage``; the validity rule's 0.5 m kept).
    Every hard object must still be feasible: a face or poster some reachable pose within
    ``view_distances`` in front of it, within ``view_angles`` of its normal, with line of sight;
    a ring a reachable pick pose ``pick_distances`` from the wall surface (the ring detector's
    ``pick_range``).
    """

    fraction: float = 0.5  # share of objects drawn as hard
    blob_max_extent: float = 0.7  # m: an occupied component at most this wide (bounding box) is a post
    blob_min_cells: int = 2
    #: m: a wall object's support (the occupied blob behind it) is at least this across: a face
    #: picture's width (``sim.world.FACE_SIZE``), and the exploration's ``min_wall_length``
    #: (shorter specks are a SLAM map's noise, no target of the tour)
    min_support: float = 0.3
    clutter_reach: float = 0.6
    corner_reach: float = 0.45
    door_width: tuple[float, float] = (0.6, 1.6)
    narrow_passage: tuple[float, float] = (0.52, 0.64)
    view_distances: tuple[float, ...] = (0.5, 0.6, 0.7, 0.8, 0.9)
    view_angles: tuple[float, ...] = (0.0, math.radians(20.0), -math.radians(20.0), math.radians(40.0),
                                      -math.radians(40.0))
    pick_distances: tuple[float, float] = (0.30, 0.46)
    candidate_tries: int = 60  # per hard object, then a plain place
    plain_tries: int = 80  # GeneratorParams.candidate_tries for hard worlds and maps (the floor fills up soon)
    # the arena's posts (generate_world with hard only): round pillars and square posts
    posts: tuple[int, int] = (2, 4)
    post_radius: tuple[float, float] = (0.10, 0.18)
    square_probability: float = 0.35
    post_clearance: float = 0.55  # between a post's edge and any other wall (the robot passes; clutter beside walls)


@dataclass(frozen=True)
class BudgetRule:
    """The time budget of a world from its reachable free area A (m^2):
    ``max(floor, ceil(per_m2 * A / step) * step)`` seconds.

    A mission has a fixed part (localize, the dialogues, the coin, the ring: the plain arenas of
    25 to 45 m^2 have always had 900 s, the floor) and an exploring part that grows with the area
    the robot must see. The slope, 11.6 s/m^2, is the issue's calibration: a building part of about
    155 m^2 gets at most 1800 s (11.6 x 155 = 1798 -> 1800); below 77.6 m^2 the floor holds, so
    every plain arena keeps 900 s.
    """

    floor: float = 900.0
    per_m2: float = 11.6
    step: float = 10.0

    def budget(self, area_m2: float) -> int:
        return int(max(self.floor, math.ceil(self.per_m2 * area_m2 / self.step - 1e-9) * self.step))
