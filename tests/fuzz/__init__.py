"""Bad input, fuzzed: malformed world files and argument lists are always answered cleanly.

The rule (README, "Command line"): bad input prints exactly one line on stderr,
``mission: error: <file or argument>: <key path>: <what was expected>``, exits with status 2, with
no traceback and nothing half-written. Hypothesis generates

* world files (``test_world_files.py``): the bundled default world, the small inline-grid room of
  conftest and generated worlds, mutated (keys deleted, types changed, NaN/inf, huge, negative and
  tiny numbers, wrong colours and names, duplicated entries, unknown keys, lists where mappings
  belong, deep junk), their text corrupted (truncated, spliced bytes, broken YAML syntax,
  non-UTF-8, empty), their map files broken (map YAML fields, PGM header and pixels), and fully
  random YAML documents; checked through ``mission world validate``, ``world check`` and
  ``world render`` in process;
* argument lists (``test_arguments.py``) for every subcommand, each with exactly one bad fragment
  (unknown option, missing value, non-number, out-of-range number, bad range or pose or command
  list, bad fault spec, bad choice, missing or wrong kind of path, missing required option, stray
  token).

Valid inputs hypothesis happens to produce must be answered correctly: ``world validate`` of a
valid world exits 0 with its summary line. No generated argument list may start real work: every
argv is invalid by construction and the heavy entry points (the simulator, missions, evals,
benches, planners, the world generator, rendering) are replaced by a guard (``conftest.py``) that
fails the test loudly if one is reached. Each bug the fuzz found is also a plain test, beside the
fuzz of its kind of input. ``harness.py``: running the CLI in process and the one-line error check.
"""
