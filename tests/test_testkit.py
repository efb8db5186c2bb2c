"""The test kit itself (``mission.testing``): its fakes against the protocols they stand in for,
attribute for attribute and signature for signature; no simulator behind it; its pytest plugin;
``tick_until``, the status assertions and the blackboard's writes by writer."""

from __future__ import annotations

import inspect
import subprocess
import sys
import textwrap
from pathlib import Path

import py_trees
import pytest

from behaviours import keys
from mission.testing import (BlackboardWrites, FakeArm, FakeLocalizer, FakeRobot, FakeTracker, SimClock, TickTimeout,
                             assert_statuses, fresh_blackboard, tick_until)
from robot_api import protocol

ROOT = Path(__file__).resolve().parents[1]
S = py_trees.common.Status
SIM_MODULES = "sorted(m for m in sys.modules if m == 'pybullet' or m == 'sim' or m.startswith(('sim.', 'pybullet')))"


def protocol_members(proto) -> dict[str, object]:
    """The protocol's methods and attributes (``typing.Protocol`` bookkeeping left out)."""
    out = {n: getattr(proto, n) for n, v in vars(proto).items() if inspect.isfunction(v) and not n.startswith("_")}
    out.update({n: "attribute" for n in getattr(proto, "__annotations__", {})})
    return out


def _params(fn) -> list[tuple]:
    """A method's parameters as (name, kind, default) without self: what a caller relies on."""
    return [(p.name, p.kind, p.default) for p in inspect.signature(fn).parameters.values()][1:]


def _returns(fn) -> str:
    r = inspect.signature(fn).return_annotation
    return "" if r is inspect.Signature.empty else str(r)


def _sim_classes():
    pytest.importorskip("pybullet")
    from sim.robot.arm import SimArm
    from sim.robot.robot import SimRobot

    return SimRobot, SimArm


@pytest.mark.parametrize("proto, fake, sim_index", [(protocol.Robot, FakeRobot, 0), (protocol.Arm, FakeArm, 1)],
                         ids=["Robot", "Arm"])
def test_each_fake_has_the_protocol_as_the_simulator_has_it(proto, fake, sim_index):
    sim_cls = _sim_classes()[sim_index]
    members = protocol_members(proto)
    assert members, proto
    for name, spec in members.items():
        if spec == "attribute":  # Robot.arm: an instance attribute, set in __init__
            robot = FakeRobot()
            assert isinstance(getattr(robot, name), protocol.Arm), f"FakeRobot.{name} is not an Arm"
            continue
        for cls in (fake, sim_cls):
            assert callable(getattr(cls, name, None)), f"{cls.__name__} has no method {name}"
            assert _params(getattr(cls, name)) == _params(spec), \
                f"{cls.__name__}.{name}{inspect.signature(getattr(cls, name))} is not {proto.__name__}.{name}{inspect.signature(spec)}"
        assert _returns(getattr(fake, name)) in ("", _returns(spec)) or name in ("static_map", "gallery"), \
            f"{fake.__name__}.{name} returns {_returns(getattr(fake, name))}, the protocol {_returns(spec)}"
    assert isinstance(FakeRobot(), protocol.Robot) and isinstance(FakeRobot().arm, protocol.Arm)


def test_the_protocol_check_catches_a_wrong_signature():
    class Wrong(FakeRobot):
        def cmd_vel(self, v, w):  # the second argument misnamed
            pass

    assert _params(Wrong.cmd_vel) != _params(protocol.Robot.cmd_vel)
    assert _params(FakeRobot.cmd_vel) == _params(protocol.Robot.cmd_vel)


def test_the_localizer_and_tracker_fakes_take_the_real_arguments():
    from navigation.localization import ParticleFilter
    from perception.robustifier import Robustifier

    for fake, real in ((FakeLocalizer, ParticleFilter), (FakeTracker, Robustifier)):
        shared = [n for n, v in vars(fake).items() if inspect.isfunction(v) and not n.startswith("_")]
        for name in shared:
            assert hasattr(real, name), f"{fake.__name__}.{name}: {real.__name__} has no such method"
            assert _params(getattr(fake, name)) == _params(getattr(real, name)), \
                f"{fake.__name__}.{name}{inspect.signature(getattr(fake, name))} != {real.__name__}.{name}"
    # what the robot side calls on them
    for name in ("initialise", "predict", "update_scan", "estimate", "spread", "start_recovery"):
        assert hasattr(FakeLocalizer, name)
    for name in ("add", "tracks", "confirmed"):
        assert hasattr(FakeTracker, name)


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_the_kit_imports_neither_pybullet_nor_the_simulator():
    res = _python(f"import sys, mission.testing, mission.testing.plugin, mission.substitute\nprint({SIM_MODULES})")
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == "[]", res.stdout


def run_tests_without_the_simulator(*files: str) -> subprocess.CompletedProcess:
    """pytest on ``files`` in a fresh interpreter; then the simulator modules it had imported."""
    code = textwrap.dedent(f"""
        import sys, pytest
        rc = pytest.main([{", ".join(repr(f) for f in files)}, "-p", "no:cacheprovider"])
        print("SIMULATOR MODULES:", {SIM_MODULES})
        sys.exit(int(rc))
    """)
    return _python(code)


def test_the_behaviour_unit_tests_run_without_the_simulator():
    res = run_tests_without_the_simulator("tests/behaviours/test_behaviour_units.py")
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    assert "SIMULATOR MODULES: []" in res.stdout, res.stdout[-2000:]
    assert " passed" in res.stdout


KIT_CONFTEST = """
import mission.testing.plugin as kit_plugin


def pytest_configure(config):  # installed, the entry point registers it; from a checkout, this does
    if not config.pluginmanager.is_registered(kit_plugin):
        config.pluginmanager.register(kit_plugin, "mission_testing")
"""


def run_pytest_in(directory: Path, *args: str) -> subprocess.CompletedProcess:
    """pytest in ``directory`` (a fresh interpreter, the repository on its path)."""
    import os

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *args], cwd=directory,
                          capture_output=True, text=True, env=env, timeout=600)


def test_the_plugin_gives_its_fixtures(tmp_path):
    (tmp_path / "conftest.py").write_text(KIT_CONFTEST)
    (tmp_path / "test_it.py").write_text(textwrap.dedent("""
        from behaviours import keys

        def test_fixtures(kit, blackboard, bb_writes, fake_robot):
            blackboard.set(keys.WOMAN, "anna")
            assert bb_writes.assert_wrote("test", keys.WOMAN, "anna")
            assert fake_robot.now() == 0.0 and kit.robot.now() == 0.0
    """))
    res = run_pytest_in(tmp_path, "-q")
    assert res.returncode == 0 and "1 passed" in res.stdout, res.stdout[-3000:] + res.stderr[-2000:]


def test_the_plugin_is_registered_as_a_pytest11_entry_point():
    import tomllib

    doc = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert doc["project"]["entry-points"]["pytest11"] == {"mission_testing": "mission.testing.plugin"}


# ------------------------------------------------------------------ tick_until, statuses, writes


class Counter(py_trees.behaviour.Behaviour):
    """RUNNING for ``n`` ticks, then SUCCESS, writing its count each tick."""

    def __init__(self, n: int):
        super().__init__("Counter")
        self.n, self.i = n, 0
        self.bb = self.attach_blackboard_client(name="Counter")
        self.bb.register_key(key="/count", access=py_trees.common.Access.WRITE)

    def initialise(self):
        self.i = 0

    def update(self):
        self.i += 1
        self.bb.set("/count", self.i)
        return S.SUCCESS if self.i > self.n else S.RUNNING


def test_tick_until_a_status_on_a_simulated_clock():
    fresh_blackboard()
    clock = SimClock()
    t = tick_until(Counter(3), S.SUCCESS, max_ticks=10, dt=0.5, clock=clock)
    assert_statuses(t, "RRRS")
    assert t.times == [0.0, 0.5, 1.0, 1.5] and clock.now() == 1.5  # no step after the last tick


def test_tick_until_a_predicate_and_out_of_ticks():
    fresh_blackboard()
    node = Counter(100)
    t = tick_until(node, lambda n: n.i == 5, max_ticks=10)
    assert t.ticks == 5 and t.status == S.RUNNING
    with pytest.raises(TickTimeout, match="within 3 ticks"):
        tick_until(Counter(100), S.SUCCESS, max_ticks=3)
    assert tick_until(Counter(100), S.SUCCESS, max_ticks=3, check=False).letters == "RRR"


def test_assert_statuses_says_where_they_differ():
    with pytest.raises(AssertionError, match="first difference at tick 2"):
        assert_statuses([S.RUNNING, S.RUNNING, S.FAILURE], "RRS")


def test_writes_are_told_apart_by_writer_and_tick():
    bb = fresh_blackboard()
    writes = BlackboardWrites()
    try:
        node = Counter(2)
        tick_until(node, max_ticks=5, writes=writes)
        bb.set(keys.WOMAN, "anna")
        assert [(w.tick, w.value) for w in writes.by("Counter")] == [(0, 1), (1, 2), (2, 3)]
        writes.assert_wrote("test", keys.WOMAN, "anna")
        writes.assert_only_writers("/count", {"Counter"})
        with pytest.raises(AssertionError, match="also written by"):
            writes.assert_only_writers(keys.WOMAN, {"Pick the nearest match"})
        with pytest.raises(AssertionError, match="was written by 'Counter'"):
            writes.assert_not_written("/count")
    finally:
        writes.close()


def test_fake_robot_scans_its_map():
    robot = FakeRobot(pose=(1.0, 1.0, 0.0), scan_beams=4)  # beams at -180, -90, 0, 90 degrees
    robot.step(0.1)
    (scan,) = robot.read_scans()
    # the room's inner walls: x = 0.1 and 5.9, y = 0.1 and 3.9 (2 cells of 5 cm from 0 and 6 m)
    assert list(scan.ranges) == pytest.approx([0.9, 0.9, 4.9, 2.9], abs=0.05)


def test_people_may_hear_from_anywhere_and_the_one_with_an_answer_answers():
    from mission.testing import Person, anywhere

    robot = FakeRobot(people=[Person("g", (0, 0), (1, 0), {"like her": "Yes."}, hears=anywhere),
                              Person("a", (5, 3), (1, 0), {"marry": "Yes!"}, hears=anywhere)])
    robot.say("Will you marry Gargamel?")
    robot.step(0.1, n=10)
    assert robot.listen().text == "Yes!"
