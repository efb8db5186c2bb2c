"""Unit tests of the story's step nodes (``story.arm``, ``story.looks``), one per node type,
through the test kit (``mission.testing``): each node built with ``Cls.create(name)`` (its ports
bound to their keys), the blackboard state it reads set, one tick, then its status and its writes
by writer. No simulator."""

from __future__ import annotations

import math

import py_trees
import pytest

from behaviours import keys
from behaviours.arm import TIP_REACH
from behaviours.events import JOURNAL
from mission.testing import FakeRobot, Kit, Obj, assert_statuses
from story.arm import CoinDone, HookFree, RememberTheToss, RingDone, RingHungBack
from story.looks import LOOK_JOB, ASetAsideTarget, Looked, NearestSighting


@pytest.fixture
def make():
    """``make(pose)``: a ``Kit`` with a fake robot at ``pose``; closed and cleared afterwards."""
    kits = []

    def _make(pose=(1.0, 1.0, 0.0)) -> Kit:
        kits.append(Kit(FakeRobot(pose=pose)))
        return kits[-1]

    yield _make
    for k in kits:
        k.close()
    py_trees.blackboard.Blackboard.clear()


def tick_once(kit: Kit, cls, name: str, expected: str = "S"):
    """``cls.create(name)`` set up on the kit and ticked once; its status must be ``expected``."""
    node = kit.setup(cls.create(name))
    t = kit.tick_until(node, max_ticks=1)
    assert_statuses(t, expected, name=name)
    return node


def recoveries(kit: Kit) -> list[tuple]:
    """The recoveries the journal recorded during the test: (kind, trigger) of each new one."""
    ws = [w for w in kit.writes.of(keys.RECOVERIES) if w.writer == JOURNAL]
    return [(kind, trigger) for _, kind, trigger in ws[-1].value] if ws else []


def woman_likes(kit: Kit, colour: str = "green") -> None:
    kit.bb.set(keys.WOMAN, "anna")
    kit.bb.set(keys.FAVOURITE, {"anna": colour, "bella": "red"})


# ------------------------------------------------------------------ story.arm


def test_remember_the_toss_records_time_her_nearest_well_and_the_coins_already_there(make):
    kit = make((1.0, 1.0, 0.0))
    woman_likes(kit)
    kit.robot.t = 12.5
    kit.bb.set(keys.CYLINDERS, [Obj(5, "cylinder", (4.0, 3.0, 0.2), colour="green"),  # green, far
                                Obj(6, "cylinder", (2.0, 2.0, 0.2), colour="green"),  # green, nearest
                                Obj(7, "cylinder", (1.2, 1.0, 0.2), colour="red")])  # nearer, not hers
    kit.bb.set(keys.COINS, [Obj(1, "coin", (3.0, 3.0, 0.0)), Obj(2, "coin", (0.5, 0.5, 0.0))])
    tick_once(kit, RememberTheToss, "Remember the toss")
    kit.writes.assert_wrote("Remember the toss", keys.TOSS, (12.5, "green", (2.0, 2.0), frozenset({1, 2})))
    kit.writes.assert_only_writers(keys.TOSS, {"Remember the toss"})

    # no well of her colour known: FAILURE, and no toss remembered
    kit.bb.set(keys.FAVOURITE, {"anna": "blue"})
    tick_once(kit, RememberTheToss, "Remember no toss", "F")
    kit.writes.assert_not_written(keys.TOSS, by="Remember no toss")


TOSS = (10.0, "green", (2.0, 2.0), frozenset({1}))  # coin 1 lay on the floor before the toss


def test_coin_done_with_no_coin_beside_the_well_puts_the_coin_in(make):
    kit = make()
    woman_likes(kit)
    kit.bb.set(keys.TOSS, TOSS)
    kit.bb.set(keys.COINED, ["red"])
    kit.bb.set(keys.COINS, [Obj(1, "coin", (2.6, 2.0, 0.0)),  # beside the well, but seen before the toss
                            Obj(2, "coin", (2.1, 2.0, 0.0)),  # at the well's foot (inside its rim + 3 cm)
                            Obj(3, "coin", (3.5, 2.0, 0.0))])  # 1.5 m away: not this toss
    tick_once(kit, CoinDone, "Coin done")
    kit.writes.assert_wrote("Coin done", keys.TOSSED, ["green"])
    kit.writes.assert_wrote("Coin done", keys.COIN, "green")
    kit.writes.assert_wrote("Coin done", keys.COINED, ["red", "green"])
    kit.writes.assert_not_written(keys.TOSS, by="Coin done")
    assert recoveries(kit) == []


def test_coin_done_with_a_coin_seen_beside_the_well_is_a_miss_to_toss_again(make):
    kit = make()
    woman_likes(kit)
    kit.bb.set(keys.TOSS, TOSS)
    kit.bb.set(keys.TOSSED, ["green"])  # a coin went over it once before
    kit.bb.set(keys.COINS, [Obj(1, "coin", (2.6, 2.0, 0.0)), Obj(4, "coin", (2.0, 2.5, 0.0))])  # 4: new, 0.5 m out
    tick_once(kit, CoinDone, "Coin done")
    kit.writes.assert_wrote("Coin done", keys.TOSSED, ["green", "green"])
    kit.writes.assert_wrote("Coin done", keys.TOSS, None)  # the toss forgotten: to be done again
    kit.writes.assert_not_written(keys.COIN, by="Coin done")
    kit.writes.assert_not_written(keys.COINED, by="Coin done")
    assert recoveries(kit) == [("re_toss", "a coin seen on the floor 0.50 m from the green well's centre after the toss")]


def test_ring_done_puts_her_ring_on_the_hook_and_remembers_where_it_hung(make):
    kit = make((2.0, 1.0, 0.0))
    woman_likes(kit)
    kit.bb.set(keys.RINGS, [Obj(8, "ring", (4.5, 0.18, 0.4), (4.5, 0.52, 0.0), colour="green"),  # hers, far
                            Obj(9, "ring", (2.0, 0.18, 0.4), (2.0, 0.52, 0.0), colour="green"),  # hers, nearest
                            Obj(10, "ring", (1.0, 0.18, 0.4), (1.0, 0.52, 0.0), colour="red")])
    kit.bb.set(keys.DROPPED, [(5.0, 3.0)])
    tick_once(kit, RingDone, "Ring done")
    kit.writes.assert_wrote("Ring done", keys.RING, "green")
    kit.writes.assert_wrote("Ring done", keys.DROPPED, [(5.0, 3.0), (2.0, 0.18)])
    kit.writes.assert_wrote("Ring done", keys.RING_HOME, ("green", (2.0, 0.18, 0.4), (2.0, 0.52, 0.0)))

    # a ring with no approach pose known: its home has None for it
    kit.bb.set(keys.RINGS, [Obj(11, "ring", (3.0, 0.18, 0.45), None, colour="blue")])
    kit.bb.set(keys.FAVOURITE, {"anna": "blue"})
    tick_once(kit, RingDone, "Ring done again")
    kit.writes.assert_wrote("Ring done again", keys.RING_HOME, ("blue", (3.0, 0.18, 0.45), None))


def test_ring_done_with_her_ring_unknown_only_marks_the_hook(make):
    kit = make()
    woman_likes(kit)
    # the only green ring lies where a ring was put down: not one on a wall
    kit.bb.set(keys.RINGS, [Obj(9, "ring", (2.0, 0.18, 0.4), colour="green")])
    kit.bb.set(keys.DROPPED, [(2.1, 0.2)])
    tick_once(kit, RingDone, "Ring done")
    kit.writes.assert_wrote("Ring done", keys.RING, "green")
    kit.writes.assert_not_written(keys.DROPPED, by="Ring done")
    kit.writes.assert_not_written(keys.RING_HOME, by="Ring done")


def test_ring_hung_back_frees_the_hook_and_its_peg_is_a_place_to_pick_from_again(make):
    kit = make()
    kit.robot.t = 30.0
    kit.bb.set(keys.RING, "green")
    kit.bb.set(keys.RING_HOME, ("green", (2.0, 0.18, 0.4), (2.0, 0.52, 0.0)))
    kit.bb.set(keys.DROPPED, [(2.0, 0.18), (2.04, 0.19), (2.06, 0.18), (4.0, 1.0)])  # 2 within 5 cm of the peg
    tick_once(kit, RingHungBack, "Ring hung back")
    kit.writes.assert_wrote("Ring hung back", keys.RING, None)
    kit.writes.assert_wrote("Ring hung back", keys.RING_HOME, None)
    kit.writes.assert_wrote("Ring hung back", keys.DROPPED, [(2.06, 0.18), (4.0, 1.0)])
    assert recoveries(kit) == [("rehang", "the green ring back on its peg at (2.00, 0.18) for a later woman, "
                                          "not dropped on the floor")]
    assert kit.bb.get(keys.RECOVERIES)[-1][0] == 30.0


def test_ring_hung_back_with_nothing_known_of_its_peg_fails_and_writes_nothing(make):
    kit = make()
    kit.bb.set(keys.RING, "green")
    kit.bb.set(keys.RING_HOME, ("red", (2.0, 0.18, 0.4), None))  # another ring's home
    tick_once(kit, RingHungBack, "Ring hung back", "F")
    kit.bb.set(keys.RING_HOME, None)
    tick_once(kit, RingHungBack, "Hung back again", "F")
    for writer in ("Ring hung back", "Hung back again"):
        for key in (keys.RING, keys.RING_HOME, keys.DROPPED):
            kit.writes.assert_not_written(key, by=writer)
    assert recoveries(kit) == []


@pytest.mark.parametrize("yaw, drop", [(0.0, (2.0, 2.0 - TIP_REACH - 0.25)),
                                       (math.pi / 2, (2.0 + TIP_REACH + 0.25, 2.0))])
def test_hook_free_clears_the_hook_and_marks_the_place_under_the_tine(make, yaw, drop):
    kit = make((2.0, 2.0, yaw))  # the arm at full extension (0.25 m) reaches right of the base
    kit.bb.set(keys.RING, "red")
    kit.bb.set(keys.DROPPED, [(5.0, 3.0)])
    tick_once(kit, HookFree, "Hook free")
    kit.writes.assert_wrote("Hook free", keys.RING, None)
    got = kit.writes.assert_wrote("Hook free", keys.DROPPED).value
    assert len(got) == 2 and got[0] == (5.0, 3.0)
    assert got[1] == pytest.approx(drop, abs=1e-9)
    kit.writes.assert_only_writers(keys.RING, {"test", "Hook free"})


# ------------------------------------------------------------------ story.looks


def sighting(i, xy):
    return Obj(i, "ring", (*xy, 0.4), confirmed=False)


def test_nearest_sighting_picks_the_nearest_open_one_not_set_aside(make):
    kit = make((1.0, 1.0, 0.0))
    far, near, nearest = sighting(1, (4.0, 3.0)), sighting(2, (2.0, 1.0)), sighting(3, (1.3, 1.0))
    kit.bb.set(keys.SIGHTINGS, [far, near, nearest])
    tick_once(kit, NearestSighting, "Nearest")
    assert kit.writes.assert_wrote("Nearest", keys.LOOK_TARGET).value.id == 3

    kit.bb.set(keys.CHECKED, {3})  # looked at already: the next nearest
    tick_once(kit, NearestSighting, "Nearest unchecked")
    assert kit.writes.assert_wrote("Nearest unchecked", keys.LOOK_TARGET).value.id == 2

    kit.bb.set(keys.ATTEMPTS, {f"{LOOK_JOB}|2": {"aside": True, "rounds": 1, "where": ((2.0, 1.0, 0.4), None)}})
    tick_once(kit, NearestSighting, "Nearest not aside")
    assert kit.writes.assert_wrote("Nearest not aside", keys.LOOK_TARGET).value.id == 1

    # a confirmed face with no name is worth a look too, and is nearer than the rest
    kit.bb.set(keys.FACES, [Obj(20, "face", (1.0, 1.5, 0.3), identity="unknown"),
                            Obj(21, "face", (1.0, 1.2, 0.3), identity="anna")])
    tick_once(kit, NearestSighting, "Nearest face")
    assert kit.writes.assert_wrote("Nearest face", keys.LOOK_TARGET).value.id == 20


def test_nearest_sighting_with_none_open_fails_and_writes_nothing(make):
    kit = make()
    tick_once(kit, NearestSighting, "Nearest", "F")  # nothing seen at all
    kit.bb.set(keys.SIGHTINGS, [sighting(1, (2.0, 1.0))])
    kit.bb.set(keys.CHECKED, {1})  # the only one looked at already
    kit.bb.set(keys.FACES, [Obj(21, "face", (1.0, 1.2, 0.3), identity="anna")])
    tick_once(kit, NearestSighting, "Nearest checked", "F")
    kit.writes.assert_not_written(keys.LOOK_TARGET)


def test_looked_checks_the_target_and_clears_it(make):
    kit = make()
    kit.bb.set(keys.LOOK_TARGET, sighting(5, (2.0, 1.0)))
    kit.bb.set(keys.CHECKED, {1})
    tick_once(kit, Looked, "Looked")
    kit.writes.assert_wrote("Looked", keys.CHECKED, {1, 5})
    kit.writes.assert_wrote("Looked", keys.LOOK_TARGET, None)

    # with no target it succeeds and changes nothing
    tick_once(kit, Looked, "Looked at nothing")
    kit.writes.assert_not_written(keys.CHECKED, by="Looked at nothing")
    kit.writes.assert_not_written(keys.LOOK_TARGET, by="Looked at nothing")
    assert kit.bb.get(keys.CHECKED) == {1, 5}


def _aside(where, rounds=1, **more):
    return {"failures": 3, "total": 3, "reasons": ["no path"], "rounds": rounds, "aside": True, "aside_since": 0.0,
            "not_before": 0.0, "where": where, **more}


def test_a_set_aside_target_takes_the_nearest_once_a_round_then_fails(make):
    kit = make((1.0, 1.0, 0.0))
    kit.robot.t = 40.0
    attempts = {
        "Pick the ring|green": _aside(((4.0, 0.18, 0.4), (4.0, 0.52, 0.0))),  # far
        "Meet|anna": _aside(((1.5, 1.2, 0.3), None), relooked=0),  # near; looked at again last round only
        "Toss the coin|red": _aside(((1.1, 1.0, 0.2), None), relooked=1),  # nearest, looked at this round
        "Meet|bella": {**_aside(((1.0, 1.1, 0.3), None)), "aside": False},  # not set aside
        "Look closer|7": _aside(None),  # nowhere known
    }
    kit.bb.set(keys.ATTEMPTS, attempts)

    tick_once(kit, ASetAsideTarget, "Set-aside 1")
    kit.writes.assert_wrote("Set-aside 1", keys.RELOOK_TARGET, "Meet|anna")
    got = kit.writes.assert_wrote("Set-aside 1", keys.ATTEMPTS).value
    assert got == {**attempts, "Meet|anna": {**attempts["Meet|anna"], "relooked": 1}}
    assert recoveries(kit) == [("re_look", "Meet for anna: set aside, looking at it again")]
    assert kit.bb.get(keys.RECOVERIES)[-1][0] == 40.0

    tick_once(kit, ASetAsideTarget, "Set-aside 2")  # the other one left this round
    kit.writes.assert_wrote("Set-aside 2", keys.RELOOK_TARGET, "Pick the ring|green")
    assert kit.writes.assert_wrote("Set-aside 2", keys.ATTEMPTS).value["Pick the ring|green"]["relooked"] == 1

    tick_once(kit, ASetAsideTarget, "Set-aside 3", "F")  # each looked at again once this round
    kit.writes.assert_not_written(keys.RELOOK_TARGET, by="Set-aside 3")
    kit.writes.assert_not_written(keys.ATTEMPTS, by="Set-aside 3")
    assert len(kit.bb.get(keys.RECOVERIES)) == 2


def test_a_set_aside_target_with_none_set_aside_fails_and_writes_nothing(make):
    kit = make()
    tick_once(kit, ASetAsideTarget, "Set-aside", "F")  # no attempt records at all
    kit.bb.set(keys.ATTEMPTS, {"Meet|bella": {**_aside(((1.0, 1.1, 0.3), None)), "aside": False}})
    tick_once(kit, ASetAsideTarget, "Set-aside none", "F")
    kit.writes.assert_not_written(keys.RELOOK_TARGET)
    assert kit.writes.by("Set-aside") == [] and kit.writes.by("Set-aside none") == []
    assert kit.bb.get(keys.RECOVERIES) == ()
