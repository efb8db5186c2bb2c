"""Worlds on real maps (``mission world generate --map``), hard placements, the budget rule.

The bundled maps are in ``worlds/maps/`` (depot and warehouse from navigation2, turtlebot3_world);
willow_garage is read from ``../shared/maps`` and its tests skip when that folder is absent. No
timed asserts: generation speed is measured, not tested.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from mission.cli import main
from navigation.grid import OccupancyGrid
from sim.generator import BudgetRule, HardParams, generate_map_world, generate_world, hard_kinds
from sim.generator.layout import components, robot_space
from sim.generator.maps import crop_grid
from sim.generator.placement import WALL_KINDS
from sim.solvability import check_story
from sim.world_file import load_world

ROOT = Path(__file__).resolve().parents[2]
MAPS = ROOT / "worlds" / "maps"
BUNDLED = ["depot", "warehouse", "turtlebot3_world"]
SHARED = ROOT.parent / "shared" / "maps"
CLEARANCE = 0.18 + 0.05  # robot radius plus the generator's margin


@pytest.fixture(scope="module")
def map_worlds(tmp_path_factory):
    """Two seeds on each bundled map: (map, seed) -> (MapWorld, loaded world)."""
    base = tmp_path_factory.mktemp("mapworlds")
    out = {}
    for name in BUNDLED:
        for seed in (0, 1):
            r = generate_map_world(MAPS / f"{name}.yaml", seed, base / f"{name}-{seed}")
            out[name, seed] = (r, load_world(r.path))
    return out


def _start_space(world, wells=True):
    """The robot space connected to the start (with the wells as obstacles)."""
    cyl = [(c.at[0], c.at[1], c.radius) for c in world.cylinders] if wells else []
    space = robot_space(world.grid, cyl, clearance=CLEARANCE)
    labels, _ = components(space)
    r, c = world.grid.world_to_cell(*world.start[:2])
    assert labels[r, c] > 0, "the start is not in the robot space"
    return labels == labels[r, c]


def _in(grid, mask, x, y) -> bool:
    r, c = grid.world_to_cell(x, y)
    return bool(grid.in_bounds(r, c) and mask[r, c])


def _usable(world, comp, kind, at) -> bool:
    """The robot can use a wall object: a ring a pick pose 0.30-0.46 m out from the wall; a face
    or poster a pose within 0.9 m in front of it, within 40 degrees of its normal (the listener
    hears within 1 m and 50 degrees), in the robot space connected to the start."""
    m = world.wall_mount(at)
    if kind == "ring":
        return any(_in(world.grid, comp, m.x + m.nx * d, m.y + m.ny * d) for d in np.arange(0.30, 0.461, 0.02))
    for d in (0.5, 0.6, 0.7, 0.8, 0.9):
        for a in np.radians([0, 20, -20, 40, -40]):
            vx = math.cos(a) * m.nx - math.sin(a) * m.ny
            vy = math.sin(a) * m.nx + math.cos(a) * m.ny
            if _in(world.grid, comp, m.x + vx * d, m.y + vy * d):
                return True
    return False


def _support_extent(world, at) -> float:
    """The larger side (m) of the occupied blob (8-connected) a wall object's picture touches."""
    m = world.wall_mount(at)
    lab, _ = ndimage.label(world.grid.occupied, structure=np.ones((3, 3)))
    for d in np.arange(0.0, 0.121, world.grid.resolution / 4):
        r, c = world.grid.world_to_cell(m.x - m.nx * d, m.y - m.ny * d)
        if world.grid.in_bounds(r, c) and lab[r, c]:
            sl = ndimage.find_objects(lab)[lab[r, c] - 1]
            return max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start) * world.grid.resolution
    return 0.0


@pytest.mark.skipif(not (SHARED / "willow_garage.yaml").is_file(), reason="shared maps not present")
def test_no_wall_object_hangs_on_a_slam_speck(tmp_path):
    """On willow_garage (region 0,20,25,45, seed 202) Gargamel's face hung on a speck of 3 cells
    (15 cm), which the exploration leaves out as SLAM noise (walls under 0.3 m): he was never
    seen, and the mission gave up with 1,100 s left. Every wall object's support is at least a
    picture's width (``HardParams.min_support``)."""
    r = generate_map_world(SHARED / "willow_garage.yaml", 202, tmp_path / "w", region="0,20,25,45")
    world = load_world(r.path)
    for at in [p.at for p in world.people] + [g.at for g in world.rings] + [p.at for p in world.posters]:
        assert _support_extent(world, at) >= HardParams().min_support - 1e-9, at


@pytest.mark.parametrize("name", BUNDLED)
@pytest.mark.parametrize("seed", [0, 1])
def test_map_world_valid_solvable_and_reachable(map_worlds, name, seed):
    r, world = map_worlds[name, seed]
    assert check_story(world).solvable
    assert world.time_budget == r.time_budget == BudgetRule().budget(r.area_m2)
    comp = _start_space(world)
    # no well cuts off a part of the start's space
    comp0 = _start_space(world, wells=False)
    wells_space = robot_space(world.grid, [(c.at[0], c.at[1], c.radius) for c in world.cylinders], clearance=CLEARANCE)
    assert not np.any(comp0 & wells_space & ~comp)
    # every object stands in the free floor the robot reaches: within its clearance of that space
    near = ndimage.distance_transform_edt(~comp0) * world.grid.resolution <= CLEARANCE + 0.3
    objects = ([("face", p.at) for p in world.people] + [("ring", g.at) for g in world.rings]
               + [("poster", p.at) for p in world.posters])
    for kind, at in objects:
        assert world.grid.is_free(*at)
        assert _in(world.grid, near, *at), f"{kind} at {at} is not by the robot's reachable space"
        assert _usable(world, comp, kind, at), f"{kind} at {at}: no pose the robot can reach to use it"
        assert _support_extent(world, at) >= HardParams().min_support - 1e-9, f"{kind} at {at} hangs on a speck"
    for c in world.cylinders:
        assert world.wall_clearance(*c.at) - c.radius >= 0.5
        assert _in(world.grid, near, *c.at)
        spots = [(c.at[0] + 0.45 * math.cos(a), c.at[1] + 0.45 * math.sin(a)) for a in np.linspace(-math.pi, math.pi, 16, endpoint=False)]
        assert any(_in(world.grid, comp, x, y) for x, y in spots)


def test_map_world_passes_validate_and_check_on_the_command_line(map_worlds, capsys):
    r, _ = map_worlds["depot", 0]
    assert main(["world", "validate", str(r.path)]) == 0
    assert main(["world", "check", str(r.path)]) == 0
    header = r.path.read_text().splitlines()[:3]
    assert header[0].startswith("# generated by sim.generator.maps from depot.yaml (seed 0)")
    assert f"reachable free area {r.area_m2:.1f} m^2 -> time_budget {r.time_budget} s" in header[1]


def test_same_map_and_seed_same_bytes(tmp_path):
    a = generate_map_world(MAPS / "depot.yaml", 5, tmp_path / "a", region="1,1,16,15").path
    b = generate_map_world(MAPS / "depot.yaml", 5, tmp_path / "b", region="1,1,16,15").path
    c = generate_map_world(MAPS / "depot.yaml", 6, tmp_path / "c", region="1,1,16,15").path
    for name in ("world.yaml", "map.yaml", "map.pgm"):
        assert (a.parent / name).read_bytes() == (b.parent / name).read_bytes()
    assert a.read_bytes() != c.read_bytes()


def test_region_crops_in_the_map_frame(tmp_path):
    full = OccupancyGrid.from_map_server(MAPS / "depot.yaml")
    path = generate_map_world(MAPS / "depot.yaml", 2, tmp_path / "w", region="3.02,2.5,17,14.9").path
    world = load_world(path)
    g = world.grid
    xmin, xmax, ymin, ymax = g.extent()
    assert 2.95 <= xmin <= 3.02 and 17 <= xmax <= 17.05 and 2.45 <= ymin <= 2.5 and 14.9 <= ymax <= 14.95
    assert g.cols * g.rows < full.cols * full.rows
    rng = np.random.default_rng(0)
    for _ in range(300):  # every cell keeps its world position and value (the border aside)
        x, y = rng.uniform(xmin + 0.06, xmax - 0.06), rng.uniform(ymin + 0.06, ymax - 0.06)
        assert g.value_at(x, y) == full.value_at(x, y)
    # the cut is a wall: no free cell on the border, so the robot cannot leave the world
    border = np.concatenate([g.data[0], g.data[-1], g.data[:, 0], g.data[:, -1]])
    assert not np.any(border == 0)
    for p in world.people:
        assert xmin <= p.at[0] <= xmax and ymin <= p.at[1] <= ymax
    assert crop_grid(full, None).data.shape == full.data.shape


def test_hard_kinds_occur_on_turtlebot3_world(tmp_path):
    """turtlebot3_world's nine pillars: faces (people or posters) on pillars over a few seeds, and
    the other kinds; each face on a pillar really sits on a small occupied blob."""
    counts = Counter()
    face_on_pillar = 0
    for seed in range(6):
        r = generate_map_world(MAPS / "turtlebot3_world.yaml", seed, tmp_path / f"s{seed}")
        counts.update(r.kinds.values())
        world = load_world(r.path)
        blobs, _ = ndimage.label(world.grid.occupied, structure=np.ones((3, 3)))
        sizes = np.bincount(blobs.ravel())
        for key, kind in r.kinds.items():
            if kind != "pillar" or key.startswith(("rings", "cylinders")):
                continue
            items = world.people if key.startswith("people") else world.posters
            m = world.wall_mount(items[int(key.split("[")[1][:-1])].at)
            rr, cc = world.grid.world_to_cell(m.x - 0.04 * m.nx, m.y - 0.04 * m.ny)
            win = blobs[rr - 1:rr + 2, cc - 1:cc + 2]
            assert win.max() > 0 and sizes[win.max()] < 60, f"{key} is not on a pillar"
            face_on_pillar += 1
    assert face_on_pillar >= 1
    assert counts["pillar"] >= 3 and counts["narrow"] >= 3
    assert counts["corner"] + counts["wall_end"] + counts["door"] >= 3
    assert set(counts) <= set(WALL_KINDS) | {"narrow"}


def test_hard_arena_has_posts_and_hard_kinds(tmp_path):
    counts = Counter()
    for seed in range(4):
        path = generate_world(seed, tmp_path / f"h{seed}", hard=HardParams())
        head = path.read_text().splitlines()
        assert "posts" in head[0] and "--hard" in head[0]
        world = load_world(path)
        assert world.time_budget == 900
        assert check_story(world).solvable
        counts.update(hard_kinds(path).values())
    assert counts["pillar"] >= 1 and counts["narrow"] >= 1 and counts["corner"] + counts["wall_end"] >= 1


def test_plain_arena_has_no_hard_header(tmp_path):
    path = generate_world(3, tmp_path / "p")
    assert hard_kinds(path) == {}
    assert "reachable free area" not in path.read_text()


def test_budget_rule():
    rule = BudgetRule()
    assert rule.budget(0) == 900 and rule.budget(35) == 900 and rule.budget(77.5) == 900
    assert rule.budget(155) == 1800
    assert rule.budget(100) == 1160
    values = [rule.budget(a) for a in np.linspace(0, 500, 200)]
    assert values == sorted(values) and all(v % 10 == 0 for v in values)


def test_budget_from_area_on_depot(map_worlds):
    r, world = map_worlds["depot", 0]
    assert 380 <= r.area_m2 <= 450  # 449 m^2 free, most of it reachable
    assert world.time_budget == max(900, math.ceil(11.6 * r.area_m2 / 10) * 10)


@pytest.mark.parametrize("argv, expect", [
    (["--map", "MISSING"], "--map "),
    (["--map", "DEPOT", "--region", "1,2,3"], "--region 1,2,3: expected x0,y0,x1,y1"),
    (["--map", "DEPOT", "--region", "5,5,2,9"], "--region 5,5,2,9: expected x0,y0,x1,y1"),
    (["--map", "DEPOT", "--region", "100,100,120,120"], "outside the map"),
    (["--map", "DEPOT", "--region", "1,1,1.5,9"], "at least 1 m"),
    (["--region", "1,1,4,4"], "--region 1,1,4,4: only with --map"),
    (["--map", "SOLID"], "no free space the robot"),
    (["--map", "WORLD"], "--map "),
])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, argv, expect):
    solid = tmp_path / "solid.yaml"
    OccupancyGrid(np.full((40, 40), 100, dtype=np.int8), 0.05).to_pgm(tmp_path / "solid.pgm")
    solid.write_text("image: solid.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    subs = {"MISSING": str(tmp_path / "nope.yaml"), "DEPOT": str(MAPS / "depot.yaml"), "SOLID": str(solid),
            "WORLD": str(ROOT / "sim" / "data" / "default" / "world.yaml")}
    out = tmp_path / "out"
    code = main(["world", "generate", "--seed", "1", "-o", str(out)] + [subs.get(a, a) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("mission: error: ") and err.count("\n") == 1 and expect in err
    assert not out.exists()


def test_eval_passes_the_generator_through(tmp_path, capsys):
    from mission.commands.eval import eval_jobs

    plain = eval_jobs([1], None, "default", "none", str(tmp_path), None)
    assert "generator" not in plain[0][0] and len(plain[0][1]) == 7  # plain jobs as before (resume keys)
    gen = {"hard": True, "map": None, "region": None}
    job, args = eval_jobs([1], None, "default", "none", str(tmp_path), None, None, gen)[0]
    assert job["generator"] == gen and dict(args[-1]) == gen
    assert hash(args)  # run_streamed keys the jobs by their arguments
    assert main(["eval", "--seeds", "1-2", "--map", str(tmp_path / "nope.yaml")]) == 2
    assert main(["eval", "--worlds", "default", "--hard"]) == 2
    err = capsys.readouterr().err
    assert "--map " in err and "--hard: only for generated worlds" in err


@pytest.mark.skipif(not (SHARED / "willow_garage.yaml").exists(), reason="../shared/maps is not present")
def test_a_large_part_of_willow_garage(tmp_path):
    r = generate_map_world(SHARED / "willow_garage.yaml", 0, tmp_path / "w", region="0,0,35,47.25")
    world = load_world(r.path)
    assert check_story(world).solvable
    assert r.area_m2 > 400
    xmin, xmax, _, _ = world.grid.extent()
    assert xmax <= 35.05
    comp = _start_space(world)
    for p in world.people:
        assert _usable(world, comp, "face", p.at)
    for g in world.rings:
        assert _usable(world, comp, "ring", g.at)


def test_eval_job_generates_the_world_it_names(tmp_path, monkeypatch):
    """_one (an eval worker) generates the world its generator names; the mission itself is stubbed."""
    import mission.run
    from mission.commands.eval import _one

    seen = []
    monkeypatch.setattr(mission.run, "run_mission", lambda world, **kw: seen.append(world) or
                        {"world": world.name, "seed": kw["seed"], "success": True, "reason": "stub"})
    _one(2, "none", str(tmp_path), generator={"hard": True, "map": None, "region": None})
    assert seen[0].name == "generated-2"
    assert "--hard" in (tmp_path / "world-2" / "world.yaml").read_text().splitlines()[0]
    _one(3, "none", str(tmp_path / "m"), generator={"hard": False, "map": str(MAPS / "depot.yaml"), "region": "1,1,12,14"})
    assert seen[1].name == "depot-3" and seen[1].grid.cols < 604
