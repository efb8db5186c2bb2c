"""The world schema against the validator, fuzzed: on mutated and random world documents (the
strategies of ``test_world_files``), every world the validator accepts passes the schema (an editor
never flags a valid world), and every world the schema passes but the validator refuses is refused
for a rule the schema cannot say (the list in ``sim/world_spec.py``'s docstring)."""

from __future__ import annotations

import copy
import re
import tempfile
from pathlib import Path

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

jsonschema = pytest.importorskip("jsonschema")

from sim.world import WorldError  # noqa: E402
from sim.world_file import parse_world, validate_world  # noqa: E402
from sim.world_spec import Ctx, world_schema  # noqa: E402

from fuzz.harness import FUZZ, SMALL_DOC  # noqa: E402
from fuzz.test_world_files import junk, mutated_doc  # noqa: E402

VALIDATOR = jsonschema.Draft7Validator(world_schema())
BASE = Path(tempfile.mkdtemp(prefix="mission-schema-fuzz-"))

#: what the validator alone refuses: the map (free space, walls, passages, overlaps, equal rows),
#: rules across items, NaN and infinity, a float face index (12.0 is an integer to JSON Schema), a
#: trailing newline after a pattern-checked value (the Python package's ``$`` lets it through)
VALIDATOR_ONLY = re.compile("|".join([
    r"expected a point in free space", r"overlaps \w+\[\d+\]", r"m of passage", r"expected a wall within",
    r"expected room for the robot", r"clear of the robot's start", r"row \d+ has \d+ cells",
    r"duplicate name", r"expected exactly one person with role gargamel, found [2-9]",
    r"expected the name of a woman", r"expected a finite number", r"expected an integer face index .* a number",
    r"got '.*\\n'$", r"poster image not found", r"not a readable PNG", r"cannot read poster image",
]))


def _validator_error(doc) -> str | None:
    ctx = Ctx("w.yaml", BASE)
    try:
        validate_world(parse_world(copy.deepcopy(doc), ctx, base_dir=BASE), ctx)
    except WorldError as exc:
        return str(exc)
    return None


@settings(max_examples=400, **FUZZ)
@given(doc=st.one_of(mutated_doc(SMALL_DOC), mutated_doc(SMALL_DOC), junk))
def test_schema_agrees_with_the_validator(doc):
    error = _validator_error(doc)
    schema_errors = [e.message for e in VALIDATOR.iter_errors(doc)]
    if error is None:
        event("valid")
        assert schema_errors == [], f"a valid world fails the schema: {schema_errors[:3]}"
    elif not schema_errors:
        event("validator only")
        key, _, what = error.partition(": ")[2].partition(": ")
        map_file = key.startswith("map") and isinstance(doc.get("map"), str)  # the map file's own problems
        assert map_file or VALIDATOR_ONLY.search(what), f"the schema passes a world refused with: {error}"
    else:
        event("both refuse")
