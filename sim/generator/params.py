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
