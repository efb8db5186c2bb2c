"""The fuzz's fixtures: one parser for all calls, a scratch working directory, the guard against
real work, and the base worlds the world-file fuzz mutates."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
import yaml

from sim.assets import default_world_path
from sim.generator import generate_world as _real_generate_world  # before any guard replaces it

from fuzz.harness import BAD_PARAMS, BAD_RULES, SMALL_DOC, HeavyWorkStarted, call


@pytest.fixture(scope="module", autouse=True)
def one_parser():
    """main() builds its parser on every call (argparse's gettext look-ups: ~10 ms); the fuzz calls
    it thousands of times, so it gets one parser, built once (argparse parsers are reusable)."""
    import mission.cli

    parser = mission.cli.build_parser()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mission.cli, "build_parser", lambda: parser)
        yield


@pytest.fixture(scope="module")
def fuzz_dir():
    """A scratch directory, the working directory during the fuzz (relative junk paths land here)."""
    d = Path(tempfile.mkdtemp(prefix="mission-fuzz-"))
    (d / "dir.png").mkdir()  # a directory where a picture is expected
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(d)
        yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def guard():
    """Replace every heavy entry point by a loud failure (for the whole test function: all of its
    hypothesis examples)."""

    def stop(name):
        def heavy(*a, **k):
            raise HeavyWorkStarted(f"a generated argument list started real work: {name}")
        return heavy

    import mission.bench.exploration
    import mission.bench.lattice_goals
    import mission.bench.localization
    import mission.bench.perception
    import mission.bench.planners
    import mission.commands.eval
    import mission.engines
    import mission.fault_matrix
    import mission.commands.perceive
    import mission.render
    import mission.run
    import navigation.lattice
    import navigation.planner2d
    import sim.drive
    import sim.generator
    import sim.simulator

    targets = [(mission.run, "run_mission"), (mission.commands.eval, "_one"), (mission.engines, "run_jobs"),
               (mission.fault_matrix, "run_matrix"),
               (sim.drive, "drive"), (mission.commands.perceive, "perceive"), (sim.generator, "generate_world"),
               (mission.render, "render_world"), (sim.simulator.Simulation, "__init__"),
               (navigation.lattice.LatticePlanner, "plan"), (navigation.planner2d.GridPlanner, "plan")]
    targets += [(mission.bench.planners, "bench_task"),
                (mission.bench.localization, "loc_timing"), (mission.bench.localization, "loc_spins"),
                (mission.bench.localization, "loc_drive"), (mission.bench.exploration, "exploration_world"),
                (mission.bench.lattice_goals, "lattice_goal_tasks"), (mission.bench.lattice_goals, "run_lattice_goal"),
                (mission.bench.perception, "perception_frames"),
                (mission.bench.perception, "bench_perception_resolution")]
    with pytest.MonkeyPatch.context() as mp:
        for obj, name in targets:
            mp.setattr(obj, name, stop(f"{getattr(obj, '__name__', obj)}.{name}"))
        yield


# ------------------------------------------------------------------------------------------ base worlds


@pytest.fixture(scope="module")
def bases(fuzz_dir):
    """name -> (directory with the world's files, world document, map document or None)."""
    root = fuzz_dir / "_bases"
    out = {}
    d = root / "default"
    shutil.copytree(default_world_path().parent, d)
    out["default"] = d
    for seed in (3, 7):
        out[f"gen{seed}"] = _real_generate_world(seed, root / f"gen{seed}").parent
    small = root / "small"
    small.mkdir(parents=True)
    (small / "world.yaml").write_text(yaml.safe_dump(SMALL_DOC, sort_keys=False))
    out["small"] = small
    png = root / "png"  # generated world 3 with its map image as an 8-bit PNG
    shutil.copytree(out["gen3"], png)
    import cv2

    cv2.imwrite(str(png / "map.png"), cv2.imread(str(png / "map.pgm"), cv2.IMREAD_UNCHANGED))
    (png / "map.pgm").unlink()
    (png / "map.yaml").write_text((png / "map.yaml").read_text().replace("map.pgm", "map.png"))
    out["png"] = png
    params = root / "params"  # parameter files (not worlds: not among the bases)
    params.mkdir()
    (params / "good.yaml").write_text("behaviours:\n  approach:\n    no_progress: 7\n")
    (params / "empty.yaml").write_text("")
    for i, text in enumerate(BAD_PARAMS):
        (params / f"bad-{i}.yaml").write_bytes(text.encode("latin-1"))
    rules = root / "rules"  # --substitute files (not worlds either)
    rules.mkdir()
    (rules / "good.yaml").write_text("rules: {'type:Approach': AlwaysSuccess}\n")
    (rules / "good.json").write_text('{"SubstitutionRules": {"Go to *": "AlwaysFailure"}}')
    for i, text in enumerate(BAD_RULES):
        (rules / f"bad-{i}.yaml").write_bytes(text.encode("latin-1"))
    docs = {}
    for name, folder in out.items():
        doc = yaml.safe_load((folder / "world.yaml").read_text())
        mdoc = yaml.safe_load((folder / doc["map"]).read_text()) if "map" in doc else None
        docs[name] = (folder, doc, mdoc)
    return _Quiet(docs)


@pytest.fixture(scope="module")
def base_lines(bases):
    """The ``world validate`` line of every unmutated base world (they must be valid)."""
    lines = {}
    for name, (folder, _doc, _m) in bases.items():
        rc, out, err = call(["world", "validate", str(folder / "world.yaml")])
        assert rc == 0 and err == "", (name, err)
        lines[name] = out.split(": ", 1)[1]
    return _Quiet(lines)


class _Quiet(dict):
    """A fixture value hypothesis does not print in full when an example fails."""

    def __repr__(self):
        return f"<{len(self)} entries>"
