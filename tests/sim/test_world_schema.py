"""The JSON Schema of world files (``mission world schema``, ``sim.world_spec.world_schema``).

Every bundled world (the default world, the examples in worlds/) and generated worlds pass it; the
malformed cases of ``test_world_errors`` fail it where a schema can say the rule, and pass it where
only the validator can (the list below, with the reason for each group: the map, other files, rules
across items, non-finite numbers), so the list stays honest.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
import yaml

jsonschema = pytest.importorskip("jsonschema")

from mission.cli import main  # noqa: E402
from sim.assets import default_world_path  # noqa: E402
from sim.world_spec import SCHEMA_DIALECT, world_schema  # noqa: E402

from test_world_errors import CASES  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = [default_world_path(), *sorted((ROOT / "worlds").glob("*/world.yaml"))]

GEOMETRY = {"object-inside-wall", "object-outside-map", "cylinder-inside-wall", "start-outside-map",
            "start-against-wall", "guess-inside-wall", "face-far-from-wall", "ring-far-from-wall",
            "poster-far-from-wall", "poster-overlaps-face", "ring-overlaps-face", "cylinder-near-wall",
            "cylinders-too-close", "cylinder-on-start", "grid-ragged-rows"}
OTHER_FILES = {"poster-png-missing", "poster-png-corrupt", "map-file-missing", "map-image-missing",
               "map-missing-resolution", "map-resolution-string", "map-unknown-key", "map-bad-negate",
               "map-thresholds-swapped", "map-yaml-syntax", "map-yaml-binary", "pgm-truncated-pixels",
               "pgm-bad-header", "pgm-zero-maxval", "pgm-header-cut-short", "pgm-p2-too-few-values",
               "pgm-p2-non-integer", "map-image-empty", "map-image-garbage"}
ACROSS_ITEMS = {"duplicate-names", "two-gargamels", "approves-unknown-woman", "approves-gargamel"}
NON_FINITE = {"nan-height", "huge-integer"}  # JSON has no NaN or infinity; 10**400 is a fine JSON integer
#: the validator's alone: a JSON Schema cannot say them (the schema passes these worlds)
SCHEMA_CANNOT = GEOMETRY | OTHER_FILES | ACROSS_ITEMS | NON_FINITE
NOT_YAML = {"invalid-yaml", "yaml-tab-indent"}  # no document to check


@pytest.fixture(scope="module")
def validator():
    schema = world_schema()
    jsonschema.Draft7Validator.check_schema(schema)
    return jsonschema.Draft7Validator(schema)


def _errors(validator, doc) -> list[str]:
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message}" for e in validator.iter_errors(doc)]


def test_schema_is_draft_07_with_titles_and_descriptions():
    schema = world_schema()
    assert schema["$schema"] == SCHEMA_DIALECT == "http://json-schema.org/draft-07/schema#"
    assert schema["title"] and schema["description"]

    def walk(node, path):
        for name, sub in node.get("properties", {}).items():
            if sub is False:  # a key a variant may not have ({"prefers": false} for a woman)
                continue
            assert sub.get("title"), f"{path}{name} has no title"
            walk(sub, f"{path}{name}.")
            if "items" in sub:
                walk(sub["items"], f"{path}{name}[].")
        for cond in node.get("allOf", ()):
            for part in (cond.get("then", {}),):
                walk(part, path)

    walk(schema, "")
    props = schema["properties"]
    assert "free text" in props["name"]["description"]
    assert props["wall_height"]["default"] == 0.5 and props["time_budget"]["default"] == 900
    person = props["people"]["items"]["properties"]
    assert person["face"]["maximum"] == 99 and person["role"]["default"] == "woman"
    assert "lfw_subset" in person["face"]["description"]


@pytest.mark.parametrize("path", BUNDLED, ids=[p.parent.name for p in BUNDLED])
def test_bundled_worlds_pass_the_schema(path, validator):
    assert _errors(validator, yaml.safe_load(path.read_text())) == []


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    from sim.generator import generate_world

    base = tmp_path_factory.mktemp("generated")
    return [generate_world(seed, base / f"seed{seed}") for seed in (0, 1, 2, 7, 42, 401)]


def test_generated_worlds_pass_the_schema(generated, validator):
    for path in generated:
        assert _errors(validator, yaml.safe_load(path.read_text())) == [], path


def test_the_small_test_world_passes_and_so_do_its_optional_keys(world_doc, validator):
    assert _errors(validator, world_doc) == []
    doc = copy.deepcopy(world_doc)
    doc.update(wall_height=0.7, time_budget=300, rings=None)
    doc["robot"]["initial_guess"] = {"x": -0.7, "y": -0.65, "yaw": 0.05}
    doc["people"][0].update(height=0.5, approves=["anna"], hair={"length": "short", "colour": "dark"})
    doc["people"][1]["role"] = "woman"
    doc["posters"][0]["image"] = "art/poster.PNG"
    doc["posters"][1]["image"] = "nonface:07"
    assert _errors(validator, doc) == []


def test_every_case_is_classified():
    ids = {c[0] for c in CASES}
    assert SCHEMA_CANNOT | NOT_YAML <= ids, (SCHEMA_CANNOT | NOT_YAML) - ids


def _mutated(case, world_doc, tmp_path):
    _, mutate, _, _ = case
    doc = mutate(world_doc, tmp_path)
    return yaml.safe_load(doc) if isinstance(doc, str) else doc


SCHEMA_CASES = [c for c in CASES if c[0] not in SCHEMA_CANNOT | NOT_YAML]


@pytest.mark.parametrize("case", SCHEMA_CASES, ids=[c[0] for c in SCHEMA_CASES])
def test_malformed_world_fails_the_schema(case, world_doc, tmp_path, validator):
    assert _errors(validator, _mutated(case, world_doc, tmp_path)), f"{case[0]}: the schema passed it"


CANNOT_CASES = [c for c in CASES if c[0] in SCHEMA_CANNOT]


@pytest.mark.parametrize("case", CANNOT_CASES, ids=[c[0] for c in CANNOT_CASES])
def test_rules_only_the_validator_knows_pass_the_schema(case, world_doc, tmp_path, validator):
    """These need the map, another file, several items at once, or a NaN: the schema passes them
    (if it starts to refuse one, move it out of SCHEMA_CANNOT)."""
    assert _errors(validator, _mutated(case, world_doc, tmp_path)) == []


def test_schema_errors_name_the_key(world_doc, validator):
    world_doc["rings"][1]["colour"] = "purple"
    world_doc["people"][1]["prefers"] = {"hair_length": "long", "hair_colour": "dark"}
    errors = _errors(validator, world_doc)
    assert any(e.startswith("rings/1/colour: 'purple' is not one of") for e in errors), errors
    assert any(e.startswith("people/1") for e in errors), errors


def test_mission_world_schema_prints_it_and_it_validates_the_default_world(capsys, tmp_path):
    assert main(["world", "schema"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    schema = json.loads(out)
    assert schema == world_schema()
    jsonschema.validate(yaml.safe_load(default_world_path().read_text()), schema,
                        cls=jsonschema.Draft7Validator)
    target = tmp_path / "world.schema.json"
    assert main(["world", "schema", "-o", str(target)]) == 0
    assert json.loads(target.read_text()) == schema
    assert capsys.readouterr().out.strip() == f"wrote {target}"


def test_mission_world_schema_bad_output_is_one_line(tmp_path, capsys):
    assert main(["world", "schema", "-o", str(tmp_path / "no" / "such" / "s.json")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("mission: error: -o ")
    assert "does not exist" in err and "Traceback" not in err
