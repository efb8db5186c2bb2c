"""A valid world loads with every field right, defaults applied."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.grid import FREE, OCCUPIED
from sim.world import Cylinder, Person, Poster, Ring, gallery_faces
from sim.world_file import load_world


def test_small_world_loads_every_field(world_doc, write_world):
    path = write_world(world_doc)
    w = load_world(path)
    assert w.path == str(path)
    assert w.name == "small-room"
    # grid: 80 x 60 cells at 0.05 m from (-2, -1.5); two wall cells all round
    g = w.grid
    assert g.shape == (60, 80) and g.resolution == 0.05 and g.origin == (-2.0, -1.5, 0.0)
    assert g.extent() == pytest.approx((-2.0, 2.0, -1.5, 1.5))
    assert g.value_at(-1.95, 0.0) == OCCUPIED and g.value_at(-1.85, 0.0) == FREE
    assert g.value_at(0.0, 1.45) == OCCUPIED and g.value_at(0.0, 1.35) == FREE
    assert int(g.free.sum()) == 76 * 56
    # defaults
    assert w.wall_height == 0.5
    assert w.time_budget == 900.0
    assert w.start == (-0.8, -0.6, 0.0)
    assert w.initial_guess == w.start
    # people, in file order, with defaults
    assert w.people == (
        Person("gargamel", 12, (0.0, 1.2), 0.35, "gargamel", prefers=("long", "dark"), approves=None, hair=None),
        Person("anna", 40, (-1.7, 0.3), 0.35, "woman", hair=("long", "dark"), favourite_colour="green", will_marry=True),
        Person("berta", 41, (1.7, 0.3), 0.35, "woman", hair=("short", "bright"), favourite_colour="red",
               will_marry=False),
    )
    assert w.gargamel.name == "gargamel"
    assert [p.name for p in w.women] == ["anna", "berta"]
    assert w.person("berta").favourite_colour == "red"
    assert w.rings == (Ring("green", (1.0, -1.2), 0.4), Ring("red", (-1.0, 1.2), 0.4))
    assert w.cylinders == (Cylinder("green", (0.5, -0.4), 0.12, 0.4), Cylinder("white", (0.5, 0.45), 0.12, 0.4))
    assert w.posters == (Poster("nonface:7", (1.0, 1.2), 0.35), Poster("ring:red", (-1.0, -1.2), 0.35))
    # types: plain floats and ints, tuples (frozen, hashable)
    assert all(isinstance(v, float) for v in (*w.start, *w.rings[0].at, w.cylinders[0].radius))
    assert isinstance(w.people[0].face, int)
    hash(w.people)


def test_explicit_values_override_defaults(world_doc, write_world, tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "art.png"), np.full((20, 20, 3), 90, np.uint8))
    world_doc.update(wall_height=0.7, time_budget=300)
    world_doc["robot"]["initial_guess"] = {"x": -0.7, "y": -0.65, "yaw": 0.05}
    world_doc["robot"]["start"] = {"x": -0.8, "y": -0.6}  # yaw defaults to 0
    g = world_doc["people"][0]
    g.update(height=0.5, approves=["anna"], hair={"length": "short", "colour": "dark"})
    world_doc["people"][1]["height"] = 0.3
    world_doc["people"][1]["role"] = "woman"
    world_doc["rings"][0]["height"] = 0.6
    world_doc["cylinders"][0].update(radius=0.1, height=0.3)
    world_doc["posters"][0].update(image="art.png", height=0.5)
    world_doc["posters"][1]["image"] = "nonface:07"
    w = load_world(write_world(world_doc))
    assert w.wall_height == 0.7 and w.time_budget == 300.0
    assert w.start == (-0.8, -0.6, 0.0)
    assert w.initial_guess == (-0.7, -0.65, 0.05)
    assert w.gargamel.height == 0.5 and w.gargamel.approves == ("anna",) and w.gargamel.hair == ("short", "dark")
    assert w.people[1].height == 0.3
    assert w.rings[0].height == 0.6
    assert w.cylinders[0] == Cylinder("green", (0.5, -0.4), 0.1, 0.3)
    assert w.posters[0].image == str((tmp_path / "art.png").resolve()) and w.posters[0].height == 0.5
    assert w.posters[1].image == "nonface:7"  # normalised


def test_optional_lists_may_be_absent_or_empty(world_doc, write_world):
    del world_doc["rings"], world_doc["posters"]
    world_doc["cylinders"] = None
    w = load_world(write_world(world_doc))
    assert w.rings == () and w.cylinders == () and w.posters == ()
    assert len(w.people) == 3


def test_map_server_world_loads_the_same_grid(world_doc, write_world, tmp_path):
    inline = load_world(write_world(world_doc, "inline.yaml"))
    inline.grid.to_pgm(tmp_path / "room.pgm")
    (tmp_path / "room.map.yaml").write_text(inline.grid.map_server_yaml("room.pgm"))
    del world_doc["grid"]
    world_doc["map"] = "room.map.yaml"  # relative to the world file
    w = load_world(write_world(world_doc, "mapped.yaml"))
    np.testing.assert_array_equal(w.grid.data, inline.grid.data)
    assert w.grid.resolution == inline.grid.resolution and w.grid.origin == inline.grid.origin
    assert w.people == inline.people


def test_wall_mounts_of_small_world(world_doc, write_world):
    """Every wall object of the small room sits on its wall, 3 mm proud, facing into the room."""
    w = load_world(write_world(world_doc))
    expect = {  # at -> (mount x, mount y, normal)
        (0.0, 1.2): (0.0, 1.397, (0.0, -1.0)),
        (-1.7, 0.3): (-1.897, 0.3, (1.0, 0.0)),
        (1.7, 0.3): (1.897, 0.3, (-1.0, 0.0)),
        (1.0, -1.2): (1.0, -1.397, (0.0, 1.0)),
    }
    for at, (x, y, n) in expect.items():
        m = w.wall_mount(at)
        assert (m.x, m.y) == pytest.approx((x, y), abs=1e-9)
        assert (m.nx, m.ny) == pytest.approx(n, abs=1e-9)
        assert m.wall_distance == pytest.approx(0.197, abs=1e-9)
        assert m.yaw == pytest.approx(math.atan2(n[1], n[0]))
    assert w.wall_mount((0.0, 1.2)) is w.wall_mount((0.0, 1.2))  # cached
    assert w.wall_clearance(0.0, 0.0) == pytest.approx(1.4)
    assert w.wall_clearance(-1.95, 0.0) == 0.0


def test_gallery_faces():
    faces = gallery_faces()
    assert faces.shape == (200, 25, 25) and faces.dtype == np.uint8
    assert faces.max() > 200 and faces.min() < 50
