"""Package data of the simulator: the bundled default world and its map."""

from __future__ import annotations

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent / "data"


def default_world_path() -> Path:
    """The bundled default world file."""
    return DATA_DIR / "default" / "world.yaml"


def default_map_path() -> Path:
    """The bundled default world's map (a map_server YAML)."""
    return DATA_DIR / "default" / "map.yaml"
