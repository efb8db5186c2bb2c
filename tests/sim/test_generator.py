"""The world generator: determinism, validity, solvability, counts, size, reachability, speed."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from scipy import ndimage

from mission.cli import main
from sim.generator import generate_world
from sim.solvability import check_story
from sim.world import WorldError
from sim.world_file import load_world
from robot_api.geometry import wrap_angle

SEEDS = range(20)
ROBOT = 0.18 + 0.05  # robot radius plus clearance


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """20 generated worlds: seed -> world. (How long generation takes is not asserted: timed asserts
    are flaky on shared machines; this one failed under the load of two missions beside it.)"""
    base = tmp_path_factory.mktemp("worlds")
    out = {}
    for seed in SEEDS:
        path = generate_world(seed, base / f"seed{seed}")
        out[seed] = load_world(path)
    return out


def _files(d):
    return {name: (d / name).read_bytes() for name in ("world.yaml", "map.yaml", "map.pgm")}


def test_same_seed_same_bytes_other_seed_other_world(tmp_path):
    a = generate_world(7, tmp_path / "a")
    b = generate_world(7, tmp_path / "b" / "nested")  # missing parents are created
    assert a == tmp_path / "a" / "world.yaml"
    assert _files(a.parent) == _files(b.parent)
    c = generate_world(8, tmp_path / "c")
    fa, fc = _files(a.parent), _files(c.parent)
    assert fa["world.yaml"] != fc["world.yaml"]
    assert fa["map.pgm"] != fc["map.pgm"]


@pytest.mark.parametrize("seed", SEEDS)
def test_valid_solvable_and_counts(generated, seed):
    world = generated[seed]  # load_world validated it
    story = check_story(world)
    assert story.solvable, story.summary()
    assert sum(p.role == "gargamel" for p in world.people) == 1
    assert 4 <= len(world.women) <= 6
    assert 4 <= len(world.rings) <= 8
    assert 3 <= len(world.cylinders) <= 6
    assert 1 <= len(world.posters) <= 3
    faces = [p.face for p in world.people]
    assert len(set(faces)) == len(faces) and all(0 <= f < 100 for f in faces)
    # the solution's colour has a ring and a well (what check_story says, checked directly)
    fav = world.person(story.solutions[0]).favourite_colour
    assert fav in {r.colour for r in world.rings} and fav in {c.colour for c in world.cylinders}
    # the initial guess is somewhat off the start
    (x, y, yaw), (gx, gy, gyaw) = world.start, world.initial_guess
    assert 0.09 <= math.hypot(gx - x, gy - y) <= 0.31
    dyaw = abs(wrap_angle(gyaw - yaw))
    assert math.radians(1.5) <= dyaw <= math.radians(10)


@pytest.mark.parametrize("seed", SEEDS)
def test_arena_size_and_walls(generated, seed):
    world = generated[seed]
    grid = world.grid
    rr, cc = np.nonzero(grid.occupied)
    (_, _), (w, h), _ = cv2.minAreaRect(np.stack([cc, rr], axis=1).astype(np.float32))
    assert 5.0 <= w * grid.resolution <= 7.0 and 5.0 <= h * grid.resolution <= 7.0
    # walls are 2 to 3 cells thick: the typical run of wall cells across a row or a column
    runs = []
    for occ in (grid.occupied, grid.occupied.T):
        for line in occ:
            d = np.diff(np.concatenate([[0], line.astype(np.int8), [0]]))
            runs += list(np.nonzero(d == -1)[0] - np.nonzero(d == 1)[0])
    runs = np.array(runs)
    short = runs[runs <= 6]  # runs across walls, not along them
    assert np.mean((short >= 2) & (short <= 3)) > 0.9


def _robot_labels(world):
    """Connected components of where the robot's centre fits (walls, unknown and wells as obstacles)."""
    grid = world.grid
    res = grid.resolution
    ok = (ndimage.distance_transform_edt(grid.free) - 0.5) * res >= ROBOT
    rr, cc = np.mgrid[0:grid.rows, 0:grid.cols]
    xs, ys = grid.cell_to_world(rr, cc)
    for c in world.cylinders:
        ok &= np.hypot(xs - c.at[0], ys - c.at[1]) - c.radius >= ROBOT
    return ndimage.label(ok)


@pytest.mark.parametrize("seed", SEEDS)
def test_everything_reachable_in_one_free_space(generated, seed):
    world = generated[seed]
    grid = world.grid
    labels, n = _robot_labels(world)
    assert n == 1

    def label(x, y):
        r, c = grid.world_to_cell(x, y)
        return labels[r, c] if grid.in_bounds(r, c) else 0

    assert label(*world.start[:2]) == 1
    for obj in (*world.people, *world.rings, *world.posters):
        m = world.wall_mount(obj.at)
        assert 0.1 <= m.wall_distance <= 0.35  # `at` stands 0.15-0.3 m in front of the wall surface
        assert label(m.x + 0.5 * m.nx, m.y + 0.5 * m.ny) == 1, obj
    for c in world.cylinders:
        around = [label(c.at[0] + 0.45 * math.cos(a), c.at[1] + 0.45 * math.sin(a))
                  for a in np.linspace(-math.pi, math.pi, 16, endpoint=False)]
        assert 1 in around, c


@pytest.mark.parametrize("seed", SEEDS)
def test_wall_objects_spaced_and_not_in_corners(generated, seed):
    world = generated[seed]
    grid = world.grid
    faces = [world.wall_mount(p.at) for p in world.people]
    for i, a in enumerate(faces):
        for b in faces[:i]:
            assert math.hypot(a.x - b.x, a.y - b.y) >= 1.2
    rr, cc = np.nonzero(grid.occupied)
    wx, wy = grid.cell_to_world(rr, cc)
    for obj in (*world.people, *world.rings, *world.posters):
        m = world.wall_mount(obj.at)
        near = np.hypot(wx - m.x, wy - m.y) <= 0.4
        ahead = (wx - m.x) * m.nx + (wy - m.y) * m.ny
        assert not np.any(near & (ahead > 0.05)), obj  # no other wall in front of its wall: no corner


def test_cli_generate_then_check(tmp_path, capsys):
    out = tmp_path / "w"
    assert main(["world", "generate", "--seed", "3", "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out / "world.yaml")
    assert main(["world", "validate", str(out / "world.yaml")]) == 0
    assert main(["world", "check", str(out / "world.yaml")]) == 0
    assert main(["world", "generate", "--seed", "-1", "-o", str(tmp_path / "neg")]) == 2
    with pytest.raises(WorldError):
        generate_world(-5, tmp_path / "neg")
