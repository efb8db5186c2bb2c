"""Mission files on the command line: ``--mission`` (a bad file: one line, exit 2, before anything
runs), ``mission tree --format btcpp`` opened by a BT.CPP tool nobody here wrote (PyPI's
``btview``: its parser and ``btview show``), ``mission nodes``."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from mission.btcpp_export import kind_of
from mission.cli import main
from mission.tree import mission_file
from story.nodes import library

ROOT = Path(__file__).resolve().parents[2]
BAD = ('<root BTCPP_format="4" main_tree_to_execute="M">\n<BehaviorTree ID="M">\n<ReactiveSequence>\n'
       '<MissionOver/>\n<ChooseWoman colour="red"/>\n</ReactiveSequence></BehaviorTree></root>\n')


@pytest.mark.parametrize("command", [["tree"], ["tree", "--format", "btcpp"]])
def test_a_bad_mission_file_is_one_line_and_exit_2(tmp_path, capsys, command):
    f = tmp_path / "bad.xml"
    f.write_text(BAD)
    assert main([*command, "--mission", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err == f"mission: error: {f}:5: <ChooseWoman> colour='red': unknown port (the ports of ChooseWoman: " \
                  "faces, pose, prefs, rejected, woman)\n"


def test_mission_run_with_a_bad_file_stops_before_the_simulator(tmp_path):
    f = tmp_path / "bad.xml"
    f.write_text(BAD.replace("<MissionOver/>", "<SubTree ID='Nowhere'/>"))
    code = ("import sys\nfrom mission.cli import main\nrc = main(['run', '--mission', sys.argv[1], '--no-record'])\n"
            "assert 'pybullet' not in sys.modules, 'the simulator was started'\nsys.exit(rc)\n")
    r = subprocess.run([sys.executable, "-c", code, str(f)], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr == f"mission: error: {f}:4: <SubTree ID='Nowhere'>: no BehaviorTree of that ID (expected one of: M)\n"


def test_a_missing_mission_name(capsys):
    assert main(["tree", "--mission", "no-such-mission"]) == 2
    assert "no-such-mission.xml: cannot read it" in capsys.readouterr().err


def test_the_mission_by_name_and_by_file_give_the_same_tree(capsys):
    assert main(["tree", "--mission", "matchmaker"]) == 0
    by_name = capsys.readouterr().out
    assert main(["tree", "--mission", str(mission_file())]) == 0
    assert capsys.readouterr().out == by_name
    assert main(["tree"]) == 0
    assert capsys.readouterr().out == by_name


def export(tmp_path, capsys) -> Path:
    out = tmp_path / "matchmaker.btcpp.xml"
    assert main(["tree", "--format", "btcpp", "-o", str(out)]) == 0
    capsys.readouterr()
    return out


def test_the_export_has_a_model_of_every_node_type_it_uses_with_its_ports(tmp_path, capsys):
    root = ET.parse(export(tmp_path, capsys)).getroot()
    assert root.attrib == {"BTCPP_format": "4", "main_tree_to_execute": "Matchmaker"}
    lib = library()
    used = {el.tag for t in root.findall("BehaviorTree") for el in t.iter()} - {"BehaviorTree", "SubTree"}
    model = {m.attrib["ID"]: m for m in root.find("TreeNodesModel")}
    assert set(model) == used
    for tag, m in model.items():
        cls = lib[tag]
        assert m.tag == kind_of(cls)
        ports = {p.attrib["name"]: p for p in m if p.tag.endswith("_port")}
        assert set(ports) == set(cls.input_ports()) | set(cls.output_ports()), tag
        for name, p in ports.items():
            assert p.tag == ("input_port" if name in cls.input_ports() else "output_port")
            assert p.attrib["type"] and (p.text or "").strip(), (tag, name)
        assert m.find("MetadataFields/Metadata").attrib["description"] == cls.DESCRIPTION
    assert model["TimeBudget"].find("input_port[@name='budget']").attrib == {"name": "budget", "type": "double",
                                                                            "default": "900.0"}
    assert model["ChooseWoman"].find("output_port[@name='woman']").attrib["default"] == "{/story/woman}"


def test_btview_parses_the_export_with_every_node_and_its_kind(tmp_path, capsys):
    btview = pytest.importorskip("btview.parser")
    out = export(tmp_path, capsys)
    tree = btview.parse_bt_xml(out.read_text(), source=str(out))
    seen = []

    def walk(n):
        seen.append(n)
        for c in n.children:
            walk(c)
    for r in tree.roots:
        walk(r)
    elems = [el for el in ET.parse(out).getroot().find("BehaviorTree").iter()][1:]
    assert [(n.registration, n.name) for n in seen] == [(el.tag, el.attrib.get("name", "")) for el in elems]
    lib = library()
    for n in seen:
        assert n.kind.name.lower() == kind_of(lib[n.registration]).lower(), n.registration


def test_btview_show_opens_the_export(tmp_path, capsys):
    exe = shutil.which("btview") or str(Path(sys.executable).parent / "btview")
    if not Path(exe).exists():
        pytest.skip("btview is not installed (pip install btview)")
    out = export(tmp_path, capsys)
    r = subprocess.run([exe, "show", "--ascii", "--no-color", str(out)], capture_output=True, text=True, timeout=60,
                       env={"COLUMNS": "200", "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    names = [el.attrib["name"] for el in ET.parse(out).getroot().find("BehaviorTree").iter() if "name" in el.attrib]
    assert f"Matchmaker | {len(names)} nodes" in r.stdout.splitlines()[0]
    for name in names:
        assert name in r.stdout, name


def test_mission_nodes_lists_the_library(capsys):
    assert main(["nodes", "--json"]) == 0
    listed = {n["id"]: n for n in json.loads(capsys.readouterr().out)}
    assert set(listed) == set(library())
    assert listed["Parallel"]["kind"] == "Control" and listed["RingInHand"]["kind"] == "Condition"
    assert {p["name"] for p in listed["ChooseWoman"]["ports"]} == {"woman", "prefs", "pose", "faces", "rejected"}
    assert main(["nodes"]) == 0
    text = capsys.readouterr().out
    assert "Condition (" in text and "  RingInHand " in text


def test_the_export_inlines_included_files(tmp_path, capsys):
    (tmp_path / "lib.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="Check">'
                                      '<MissionOver name="Over?"/></BehaviorTree></root>')
    main_file = tmp_path / "m.xml"
    main_file.write_text('<root BTCPP_format="4" main_tree_to_execute="M"><Include path="lib.xml"/>'
                         '<BehaviorTree ID="M"><ReactiveFallback name="top"><SubTree ID="Check" name="c"/>'
                         '<AlwaysSuccess name="ok"/></ReactiveFallback></BehaviorTree></root>')
    out = tmp_path / "x.xml"
    assert main(["tree", "--format", "btcpp", "--mission", str(main_file), "-o", str(out)]) == 0
    capsys.readouterr()
    root = ET.parse(out).getroot()
    assert [t.attrib["ID"] for t in root.findall("BehaviorTree")] == ["Check", "M"]
    assert root.find("Include") is None
    assert {m.attrib["ID"] for m in root.find("TreeNodesModel")} == {"MissionOver", "ReactiveFallback", "AlwaysSuccess"}
    btview = pytest.importorskip("btview.parser")
    tree = btview.parse_bt_xml(out.read_text())
    (top,) = tree.roots
    assert [c.registration for c in top.children] == ["SubTree", "AlwaysSuccess"]
    assert [c.name for c in top.children[0].children] == ["Over?"]


def test_the_mission_files_are_package_data_installed_with_the_package():
    """``mission run`` finds its mission files however the project was installed: they are the
    data of the ``missions`` package (they lay beside the source tree only, so a plain
    ``pip install .`` looked for them in site-packages, where nothing had put them)."""
    import tomllib
    from pathlib import Path

    import missions
    from mission.tree import MISSIONS, mission_file

    assert MISSIONS == Path(missions.__file__).resolve().parent
    assert mission_file() == MISSIONS / "matchmaker.xml" and mission_file().is_file()
    cfg = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "missions" in cfg["packages"]["find"]["include"]
    assert "*.xml" in cfg["package-data"]["missions"]
