"""``mission perceive``: a run on a tiny world (exit 0, the JSON fields, every object confirmed
where it is), the viewing poses, and one-line errors with exit 2 on bad input."""

from __future__ import annotations

import json
import math

import pytest

from mission.cli import main
from mission.commands.perceive import PerceiveParams, route, viewing_poses
from simworlds import box_world, write_world
from robot_api.geometry import wrap_angle

SCORE_FIELDS = {"true", "confirmed", "matched", "false", "missed", "position_error_median_m",
                "position_error_p90_m", "approach_valid"}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    path = write_world(tmp_path_factory.mktemp("perceive"))
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["perceive", "--world", str(path), "--seed", "3", "--json"])
    return code, out.getvalue()


def test_a_run_on_a_tiny_world_exits_0_with_the_json_fields(tiny_run):
    code, text = tiny_run
    assert code == 0
    r = json.loads(text)
    assert set(r["perception"]) == {"faces", "rings", "cylinders"}
    for kind, e in r["perception"].items():
        assert SCORE_FIELDS <= set(e)
        assert ("identity_accuracy" if kind == "faces" else "colour_accuracy") in e
    for k in ("face", "ring", "cylinder", "coin", "all"):  # every detector of a mission runs (coins too)
        assert r["cost_ms"][k]["frames"] == r["frames"] > 0
        assert r["cost_ms"][k]["median_ms"] > 0
    assert r["false_coins"] == 0  # no coin lies in the world before a toss
    assert r["views"] == 2 * 5  # 2 faces, 1 ring, 1 poster, 1 well; two views each
    assert not r["unviewed"]
    assert r["localization"]["error_median_m"] < 0.03
    assert {"confirmed_share", "false_confirmations", "approach_valid"} <= set(r["targets"])


def test_the_tiny_world_is_perceived_correctly(tiny_run):
    r = json.loads(tiny_run[1])
    p = r["perception"]
    assert (p["faces"]["matched"], p["rings"]["matched"], p["cylinders"]["matched"]) == (2, 1, 1)
    assert sum(e["false"] for e in p.values()) == 0  # the ring picture is no ring
    assert p["faces"]["identity_accuracy"] == 1.0 and p["rings"]["colour_accuracy"] == 1.0
    assert p["faces"]["position_error_median_m"] < 0.05 and p["cylinders"]["position_error_median_m"] < 0.03


def test_viewing_poses_are_clear_and_look_at_their_object(tmp_path):
    world = box_world(tmp_path)
    targets = [{"kind": "face", "position": (3.85, 1.5, 0.35), "normal": (-1.0, 0.0), "well": None},
               {"kind": "cylinder", "position": (2.5, 1.2, 0.2), "normal": None, "well": 0}]
    views = viewing_poses(world, targets, PerceiveParams(), mount_x=0.1)
    assert [v["target"] for v in views] == [0, 0, 1, 1]
    for v in views:
        x, y, yaw = v["pose"]
        assert world.wall_clearance(x, y) >= 0.25
        assert math.hypot(x - 2.5, y - 1.2) >= 0.12 + 0.25
        tx, ty = v["position"][:2]
        assert abs(wrap_angle(math.atan2(ty - y, tx - x) - yaw)) < 0.05
        assert 0.7 <= math.hypot(tx - x, ty - y) <= 1.7
    order = route(views, (0.5, 0.5, 0.0))
    assert sorted(id(v) for v in order) == sorted(id(v) for v in views)


@pytest.mark.parametrize("args, needle", [
    (["--world", "/nonexistent/world.yaml"], "/nonexistent/world.yaml"),
    (["--seed", "-1"], "--seed"),
    (["--noise", "loud"], "--noise"),
    (["--bogus"], "unrecognized arguments"),
])
def test_bad_input_exits_2_with_one_line(args, needle, capsys):
    try:
        code = main(["perceive", *args])
    except SystemExit as e:  # argparse's own errors
        code = e.code
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err and err.count("\n") == 1
