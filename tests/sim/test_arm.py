"""The arm: a hook through a ring's hole picks it, one 5 cm off does not; coins fall into wells."""

from __future__ import annotations

import math

import pytest

from sim._bullet import pb
from sim.simulator import Simulation
from simworlds import box_world


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    return box_world(tmp_path_factory.mktemp("arm"))


def place(sim, x, y, yaw):
    r = sim.robot
    pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                       physicsClientId=sim.client)


def lift_off(sim, rz):
    """The pick as PickRing does it, from where the robot stands: tine in 2 cm below the ring's
    centre, out 0.20 m, lift 10 cm, retract."""
    r = sim.robot
    r.arm.command(lift=rz - 0.02, extend=0.0)
    sim.step(1.0)
    r.arm.command(extend=0.20)
    sim.step(2.0)
    r.arm.command(lift=rz + 0.08)
    sim.step(1.0)
    r.arm.command(extend=0.0)
    sim.step(2.0)


def pick(world, along=0.0, out=0.0):
    """Stand with the right side to the ring's wall, tine 4 cm past the ring's plane; shift the
    base ``along`` the wall and ``out`` from it; lift-extend-lift-retract. Returns (load, held colour)."""
    with Simulation(world, seed=0, noise="none") as sim:
        r = sim.robot
        ring = sim.truth.rings()[0]
        rx, ry, rz = ring["position"]
        nx, ny = ring["normal"]  # (0, 1): the ring hangs on the south wall
        a = sim.config.robot.arm
        extend = 0.20
        reach = a.tip_reach + extend
        d = reach - 0.04 + out  # base centre from the ring's plane along the normal
        yaw = math.atan2(ny, nx) - math.pi / 2  # right side faces the wall
        place(sim, rx + nx * d + ny * along, ry + ny * d - nx * along, yaw)
        r.arm.command(lift=rz - 0.02, extend=0.0)
        sim.step(1.0)
        r.arm.command(extend=extend)
        sim.step(2.0)
        r.arm.command(lift=rz + 0.08)
        sim.step(1.0)
        r.arm.command(extend=0.0)
        sim.step(2.0)
        st = r.arm.state()
        return st.hook_load, sim.truth.held_ring_colour(), sim.truth.rings()[0]


def test_hook_through_the_hole_picks_the_ring(world):
    load, colour, ring = pick(world)
    assert colour == "green"
    assert load == pytest.approx(0.05 * 9.81, rel=0.1)  # the arm's own load sensing
    assert not ring["on_wall"] and ring["held"]
    assert ring["position"][1] > 0.25  # carried off the wall with the retracted tine


@pytest.mark.parametrize("along", [0.05, -0.05])
def test_hook_5cm_off_does_not_pick(world, along):
    load, colour, ring = pick(world, along=along)
    assert colour is None and load == 0.0
    assert ring["on_wall"]


def test_hook_short_of_the_ring_does_not_pick(world):
    load, colour, ring = pick(world, out=0.08)  # tine tip stops 4 cm before the ring's plane
    assert colour is None and ring["on_wall"]


def drop_coin(world, offset):
    with Simulation(world, seed=0, noise="none") as sim:
        r = sim.robot
        well = sim.truth.wells()[0]
        wx, wy, _ = well["position"]
        a = sim.config.robot.arm
        place(sim, wx + offset, wy + a.tip_reach + 0.20, 0.0)  # right side (-y) to the well
        r.arm.command(lift=0.52)
        sim.step(1.5)
        r.arm.command(extend=0.20)
        sim.step(2.0)
        tip = r.arm._tine_tip()[0]
        before = r.arm.state().coins_left
        assert r.arm.release_coin()
        sim.step(2.0)
        return tip, before, r.arm.state().coins_left, sim.truth.coins()[0], sim.truth.coin_wells()[0], well


def test_coin_over_the_well_lands_inside_and_off_lands_outside(world):
    tip, before, after, coin, inside, well = drop_coin(world, 0.0)
    assert after == before - 1
    assert math.hypot(tip[0] - well["position"][0], tip[1] - well["position"][1]) < 0.03
    assert inside == "green"
    assert math.hypot(coin[0] - well["position"][0], coin[1] - well["position"][1]) < well["radius"]
    assert 0.0 < coin[2] < well["height"]

    _, _, _, coin, inside, well = drop_coin(world, 0.30)
    assert inside is None
    assert coin[2] < 0.02  # on the floor
    assert math.hypot(coin[0] - well["position"][0], coin[1] - well["position"][1]) > well["radius"]


def test_no_coins_left(world):
    with Simulation(world, seed=0, noise="none") as sim:
        arm = sim.robot.arm
        n = arm.state().coins_left
        assert all(arm.release_coin() for _ in range(n))
        assert arm.release_coin() is False
        assert arm.state().coins_left == 0


def test_arm_joint_states_follow_commands_within_limits(world):
    with Simulation(world, seed=0, noise="none") as sim:
        arm = sim.robot.arm
        lim = arm.limits()
        arm.command(lift=10.0, extend=-1.0)  # clipped to the limits
        sim.step(4.0)
        st = arm.state()
        assert st.positions["arm_lift"] == pytest.approx(lim["arm_lift"][1], abs=0.01)
        assert st.positions["arm_extend"] == pytest.approx(0.0, abs=0.005)
        arm.command(lift=0.4, extend=0.1)
        sim.step(0.5)
        mid = arm.state()
        assert abs(mid.velocities["arm_lift"]) > 0.05  # still moving at its speed limit
        sim.step(3.0)
        st = arm.state()
        assert st.positions["arm_lift"] == pytest.approx(0.4, abs=0.01)
        assert st.positions["arm_extend"] == pytest.approx(0.1, abs=0.005)


def test_camera_renders_after_a_ring_is_taken(world):
    """A taken ring moves with the hook: the renderer's cache must see it (regression)."""
    _, colour, _ = pick(world)
    assert colour == "green"
    with Simulation(world, seed=0, noise="none") as sim:
        ring = sim.scene.rings[0]
        pb.removeConstraint(ring.peg, physicsClientId=sim.client)
        ring.peg = None  # as after a pick
        sim.robot.set_camera_rate(5)
        sim.step(0.5)
        assert any(i.data.ndim == 3 for i in sim.robot.read_images())


def test_drop_ring_lets_it_fall(world):
    with Simulation(world, seed=0, noise="none") as sim:
        r = sim.robot
        assert r.arm.drop_ring() is False  # nothing on the hook
        ring = sim.truth.rings()[0]
        rx, ry, rz = ring["position"]
        a = sim.config.robot.arm
        place(sim, rx, ry + a.tip_reach + 0.20 - 0.04, 0.0)
        lift_off(sim, rz)
        assert sim.truth.held_ring_colour() == "green" and r.arm.state().hook_load > 0.3
        # put it down as behaviours.arm.DropRing does: out, down, open, pull the tine out
        r.arm.command(lift=0.46)
        sim.step(1.5)
        r.arm.command(extend=0.25)
        sim.step(2.0)
        r.arm.command(lift=0.16)
        sim.step(2.5)
        assert r.arm.drop_ring() is True
        sim.step(0.5)
        r.arm.command(extend=0.0)
        sim.step(2.5)
        assert sim.truth.held_ring_colour() is None and r.arm.state().hook_load == 0.0
        assert sim.truth.rings()[0]["position"][2] < 0.1  # on the floor, off the tine


@pytest.mark.parametrize("along", [0.0, 0.015])
def test_a_ring_hung_back_on_its_peg_stays_there_and_can_be_picked_again(world, along):
    with Simulation(world, seed=0, noise="none") as sim:
        r = sim.robot
        ring = sim.truth.rings()[0]
        rx, ry, rz = ring["position"]
        a = sim.config.robot.arm
        place(sim, rx, ry + a.tip_reach + 0.20 - 0.04, 0.0)

        lift_off(sim, rz)
        assert sim.truth.held_ring_colour() == "green"
        r.arm.command(lift=0.46)  # carried at the travel height, then back (the base ``along`` off)
        sim.step(1.5)
        place(sim, rx + along, ry + a.tip_reach + 0.20 - 0.04, 0.0)
        # hang it back as behaviours.arm.HangRing does: the pick in reverse
        r.arm.command(lift=rz + 0.08)
        sim.step(1.5)
        r.arm.command(extend=0.20)
        sim.step(2.0)
        r.arm.command(lift=rz - 0.02)
        sim.step(1.5)
        r.arm.command(extend=0.0)
        sim.step(2.0)
        back = sim.truth.rings()[0]
        assert sim.truth.held_ring_colour() is None and r.arm.state().hook_load == 0.0
        assert back["on_wall"] and math.dist(back["position"], (rx, ry, rz)) < 1e-6  # on its peg
        sim.step(3.0)
        assert math.dist(sim.truth.rings()[0]["position"], (rx, ry, rz)) < 1e-3  # it stays there
        place(sim, rx, ry + a.tip_reach + 0.20 - 0.04, 0.0)
        lift_off(sim, rz)
        assert sim.truth.held_ring_colour() == "green"  # and the hook takes it again


def test_a_ring_lowered_away_from_any_peg_stays_on_the_hook(world):
    with Simulation(world, seed=0, noise="none") as sim:
        r = sim.robot
        ring = sim.truth.rings()[0]
        rx, ry, rz = ring["position"]
        a = sim.config.robot.arm
        place(sim, rx, ry + a.tip_reach + 0.20 - 0.04, 0.0)
        lift_off(sim, rz)
        place(sim, rx + 0.06, ry + a.tip_reach + 0.20 - 0.04, 0.0)  # 6 cm along the wall: no peg there
        r.arm.command(extend=0.20)
        sim.step(2.0)
        r.arm.command(lift=rz - 0.02)
        sim.step(1.5)
        assert sim.truth.held_ring_colour() == "green" and not sim.truth.rings()[0]["on_wall"]
