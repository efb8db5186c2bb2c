"""Shared fixtures: a small valid world (inline grid) and a writer for world files."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

#: The real ROS maps shipped next to the repository (may be absent in a bare checkout).
SHARED_MAPS = Path(__file__).resolve().parents[1].parent / "shared" / "maps"


def room_rows(cols: int = 80, rows: int = 60, thick: int = 2) -> str:
    """A rectangular room: `thick` wall cells on every side, free inside, as inline grid rows."""
    wall = "#" * cols
    inner = "#" * thick + "." * (cols - 2 * thick) + "#" * thick
    lines = [wall] * thick + [inner] * (rows - 2 * thick) + [wall] * thick
    return "\n".join(lines) + "\n"


# A 4 m x 3 m room at 0.05 m, origin (-2, -1.5): walls 0.1 m thick, so the inner wall surfaces are
# x = -1.9, x = 1.9, y = -1.4 and y = 1.4.
SMALL_WORLD = {
    "format": 1,
    "name": "small-room",
    "grid": {"resolution": 0.05, "origin": [-2.0, -1.5, 0.0], "rows": room_rows()},
    "robot": {"start": {"x": -0.8, "y": -0.6, "yaw": 0.0}},
    "people": [
        {"name": "gargamel", "face": 12, "at": {"x": 0.0, "y": 1.2}, "role": "gargamel",
         "prefers": {"hair_length": "long", "hair_colour": "dark"}},
        {"name": "anna", "face": 40, "at": {"x": -1.7, "y": 0.3},
         "hair": {"length": "long", "colour": "dark"}, "favourite_colour": "green", "will_marry": True},
        {"name": "berta", "face": 41, "at": {"x": 1.7, "y": 0.3},
         "hair": {"length": "short", "colour": "bright"}, "favourite_colour": "red", "will_marry": False},
    ],
    "rings": [
        {"colour": "green", "at": {"x": 1.0, "y": -1.2}},
        {"colour": "red", "at": {"x": -1.0, "y": 1.2}},
    ],
    "cylinders": [
        {"colour": "green", "at": {"x": 0.5, "y": -0.4}},
        {"colour": "white", "at": {"x": 0.5, "y": 0.45}},
    ],
    "posters": [
        {"image": "nonface:7", "at": {"x": 1.0, "y": 1.2}},
        {"image": "ring:red", "at": {"x": -1.0, "y": -1.2}},
    ],
}


@pytest.fixture
def world_doc() -> dict:
    """A fresh deep copy of SMALL_WORLD, free to mutate."""
    return copy.deepcopy(SMALL_WORLD)


@pytest.fixture
def write_world(tmp_path):
    """``write_world(doc, name="world.yaml") -> Path``: dump a world mapping (or raw text) into tmp_path."""

    def write(doc, name: str = "world.yaml") -> Path:
        path = tmp_path / name
        text = doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False)
        path.write_text(text)
        return path

    return write
