"""A mission file of one's own, end to end: written from the node library (localize, then explore
until the budget ends it), run by ``mission run --mission FILE``, recorded, rerun without the
simulator from the recording (which names the file), explained by ``mission why``."""

from __future__ import annotations

import json

from mission.cli import main
from simworlds import write_world
from test_flight import rerun_without_simulator
from test_mission_e2e import small_world_doc

EXPLORER = """<root BTCPP_format="4" main_tree_to_execute="Explorer">
  <BehaviorTree ID="Explorer" time_budget="900">
    <ReactiveParallel name="Explorer">
      <Sense/>
      <ReactiveFallback name="Jobs">
        <MissionOver name="Over?"/>
        <TimeBudget name="Budget" budget="{time_budget}"/>
        <SubTree ID="LocalizeFirst" name="localize"/>
        <Wander/>
        <GiveUp/>
      </ReactiveFallback>
    </ReactiveParallel>
  </BehaviorTree>
  <BehaviorTree ID="LocalizeFirst">
    <ReactiveSequence name="Localize first">
      <NotLocalized name="Not localized?"/>
      <ReactiveFallback name="Localize or give up">
        <Localize/>
        <GiveUpLocalizing/>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
</root>
"""


def test_a_mission_of_ones_own_runs_records_reruns_and_explains(tmp_path, capsys):
    doc = small_world_doc()
    doc["time_budget"] = 25
    world = write_world(tmp_path, doc)
    mission = tmp_path / "explorer.xml"
    mission.write_text(EXPLORER)
    rec = tmp_path / "explorer.mcap"
    rc = main(["run", "--world", str(world), "--mission", str(mission), "--record", str(rec), "--json", "-q"])
    report = json.loads(capsys.readouterr().out)
    assert rc == 1 and report["robot_outcome"][0] == "failure"
    assert report["robot_outcome"][1].startswith("time budget exceeded")
    assert report["events"][0][1].startswith("localized at")

    assert main(["replay", str(rec), "--format", "json"]) == 0
    names = [n["name"] for n in json.loads(capsys.readouterr().out)["nodes"]]
    assert names[:3] == ["Explorer", "Sense", "Pose from scans"] and "Localize first" in names and "Wander" in names

    rerun_without_simulator(rec, tmp_path)

    assert main(["why", str(rec)]) == 0
    why = capsys.readouterr().out
    assert why.startswith("failure: time budget exceeded") and "by 'Budget'" in why

    mission.write_text(EXPLORER.replace("<Wander/>", "<Wandr/>"))  # the file the recording names, changed
    assert main(["replay", str(rec), "--rerun"]) == 2
    err = capsys.readouterr().err
    assert err == f"mission: error: {rec}: its mission file: {mission.resolve()}:9: <Wandr>: unknown node type " \
                  "(expected a SubTree or a node type of the library: `mission nodes` lists them)\n"


def test_mission_eval_runs_each_mission_from_the_file(tmp_path, capsys):
    """``mission eval --mission FILE`` (a worker process): each job names the file, and its mission
    is the file's (whose budget, a literal there, ends it after 4 s of the world's 8)."""
    doc = small_world_doc()
    doc["time_budget"] = 8
    world = write_world(tmp_path, doc)
    mission = tmp_path / "explorer.xml"
    mission.write_text(EXPLORER.replace('budget="{time_budget}"', 'budget="4"'))
    out = tmp_path / "eval.json"
    rc = main(["eval", "--worlds", str(world), "--seeds", "1", "--jobs", "1", "--mission", str(mission),
               "-o", str(out), "--no-recordings", "-q"])
    capsys.readouterr()
    assert rc == 1  # the budget ends it
    (line,) = [json.loads(x) for x in out.with_suffix(".jsonl").read_text().splitlines()]
    assert line["job"]["mission"] == str(mission.resolve())
    assert line["report"]["reason"].startswith("time budget exceeded") and 4.0 < line["report"]["sim_time_s"] < 5.0


def test_mission_eval_with_a_bad_file_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text(EXPLORER.replace("<Wander/>", "<Wander speed='2'/>"))
    assert main(["eval", "--seeds", "1", "--mission", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}:9: <Wander> speed='2': unknown port" in err
