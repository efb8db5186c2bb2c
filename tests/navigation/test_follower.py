"""Path following: regulated pure pursuit, the precise final-pose controller, progress checking and
recovery primitives, on a kinematic unicycle with acceleration limits (and in the simulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.follower import (BackUp, FinalPose, PathExecutor, ProgressChecker, ProgressParams, PurePursuit,
                                 PurePursuitParams, Spin, Status, Wait)
from robot_api.geometry import wrap_angle


def simulate(ctrl, pose, *, dt=0.05, t_max=60.0, a_max=1.0, alpha_max=4.0):
    """Unicycle with acceleration limits; returns the final pose, the trace and the last status."""
    x, y, th = pose
    v = w = 0.0
    t = 0.0
    trace = [(x, y, th)]
    status = Status.RUNNING
    while t < t_max:
        cmd = ctrl.step((x, y, th), t)
        status = cmd.status
        if status is not Status.RUNNING:
            break
        v += float(np.clip(cmd.v - v, -a_max * dt, a_max * dt))
        w += float(np.clip(cmd.omega - w, -alpha_max * dt, alpha_max * dt))
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th = wrap_angle(th + w * dt)
        t += dt
        trace.append((x, y, th))
    return (x, y, th), np.array(trace), status, t


def test_pure_pursuit_follows_an_s_curve_and_ends_at_the_goal_heading():
    s = np.linspace(0, 1, 200)
    path = np.column_stack([4 * s, 0.8 * np.sin(2 * np.pi * s), np.zeros_like(s)])
    path[-1, 2] = math.pi / 2
    end, trace, status, _ = simulate(PurePursuit(path), (0.0, 0.0, 0.0))
    assert status is Status.SUCCEEDED
    assert math.hypot(end[0] - 4, end[1]) <= 0.06
    assert abs(wrap_angle(end[2] - math.pi / 2)) <= math.radians(4)
    # never far from the path
    d = np.min(np.hypot(trace[:, None, 0] - path[None, :, 0], trace[:, None, 1] - path[None, :, 1]), axis=1)
    assert d.max() < 0.12


def test_pure_pursuit_rotates_in_place_when_the_path_is_behind():
    path = np.array([[0.0, 0.0], [-1.0, 0.0], [-2.0, 0.0]])
    ctrl = PurePursuit(path)
    cmd = ctrl.step((0.0, 0.0, 0.0), 0.0)
    assert cmd.v == 0.0 and abs(cmd.omega) > 0
    end, trace, status, _ = simulate(ctrl, (0.0, 0.0, 0.0))
    assert status is Status.SUCCEEDED and math.hypot(end[0] + 2, end[1]) <= 0.06


def test_pure_pursuit_slows_near_obstacles():
    path = np.column_stack([np.linspace(0, 3, 50), np.zeros(50)])
    free = PurePursuit(path).step((0.0, 0.0, 0.0), 0.0)
    tight = PurePursuit(path, clearance=lambda x, y: 0.1).step((0.0, 0.0, 0.0), 0.0)
    assert tight.v < free.v


@pytest.mark.parametrize("goal", [(0.5, 0.3, math.pi / 2), (-0.4, 0.2, 0.0), (0.3, -0.3, -2.5), (0.05, 0.0, 1.0)])
def test_final_pose_reaches_two_centimetres_and_two_degrees(goal):
    end, _, status, t = simulate(FinalPose(goal), (0.0, 0.0, 0.0), dt=0.02)
    assert status is Status.SUCCEEDED
    assert math.hypot(end[0] - goal[0], end[1] - goal[1]) <= 0.02
    assert abs(wrap_angle(end[2] - goal[2])) <= math.radians(2)


def test_progress_checker_fails_after_the_allowance_only():
    pc = ProgressChecker(ProgressParams(time_allowance=5.0))
    assert pc.check((0, 0, 0), 0.0)
    assert pc.check((0.01, 0, 0), 4.0)
    assert not pc.check((0.02, 0, 0), 5.5)
    pc.reset()
    assert pc.check((0.02, 0, 0), 6.0)
    assert pc.check((0.2, 0, 0), 10.0)  # moved 0.18 m: progress resets the clock
    assert pc.check((0.2, 0, 0.5), 16.0)  # turned 0.5 rad: progress too


def test_recovery_primitives_finish_or_fail_in_budget():
    end, _, status, _ = simulate(BackUp(0.2, 0.1), (0.0, 0.0, 0.0))
    assert status is Status.SUCCEEDED and end[0] == pytest.approx(-0.2, abs=0.02)
    end, _, status, _ = simulate(Spin(math.pi), (0.0, 0.0, 0.0))
    assert status is Status.SUCCEEDED and abs(wrap_angle(end[2] - math.pi)) < math.radians(6)
    b = BackUp(0.2, 0.1, budget=3.0)
    assert b.step((0, 0, 0), 0.0).status is Status.RUNNING
    assert b.step((0, 0, 0), 3.5).status is Status.FAILED  # blocked behind: fails in budget
    wt = Wait(2.0)
    assert wt.step((0, 0, 0), 1.0).status is Status.RUNNING and wt.step((0, 0, 0), 3.0).status is Status.SUCCEEDED


def test_final_pose_in_the_simulator_beside_a_wall(tmp_path):
    """Physics, acceleration limits and the real base: true final pose within 2 cm / 2 degrees of a
    goal 0.4 m from a wall (the ring-pick distance), controlled on the true pose (a harness)."""
    from sim.simulator import Simulation
    from simworlds import box_world

    world = box_world(tmp_path)
    goal = (1.6, 0.1 + 0.41, 0.0)  # right side to the south wall
    ok = 0
    for k, start in enumerate([(1.0, 1.2, 0.5), (2.2, 1.0, 2.5), (1.3, 0.9, -1.0)]):
        with Simulation(world, seed=k, noise="none") as sim:
            from sim._bullet import pb

            r = sim.robot
            pb.resetBasePositionAndOrientation(r._body, (start[0], start[1], r._z0),
                                               pb.getQuaternionFromEuler((0, 0, start[2])), physicsClientId=sim.client)
            ctrl = FinalPose(goal)
            while sim.time < 30:
                cmd = ctrl.step(sim.truth.robot_pose(), sim.time)
                r.cmd_vel(cmd.v, cmd.omega)
                if cmd.status is not Status.RUNNING:
                    break
                sim.step(0.05)
            r.cmd_vel(0, 0)
            sim.step(0.5)
            x, y, yaw = sim.truth.robot_pose()
            if math.hypot(x - goal[0], y - goal[1]) <= 0.02 and abs(wrap_angle(yaw - goal[2])) <= math.radians(2):
                ok += 1
            assert sim.truth.contacts == 0
    assert ok == 3


def test_final_pose_succeeds_only_within_its_position_tolerance():
    """Success needs the position within xy_tolerance when the heading is reached: an estimate
    that moved while turning (a filter update) resumes the approach instead."""
    goal = (1.0, 0.0, 0.0)
    fp = FinalPose(goal)
    tol = fp.p.xy_tolerance
    cmd = fp.step((1.0 - 0.5 * fp.p.arrive_xy, 0.0, 0.5))  # arrived, heading off: turn in place
    assert cmd.status is Status.RUNNING and cmd.v == 0.0 and cmd.omega < 0.0
    cmd = fp.step((1.0, 0.8 * tol, 0.3))  # within the tolerance: still turning
    assert cmd.status is Status.RUNNING and cmd.v == 0.0
    cmd = fp.step((1.0, 1.7 * tol, 0.0))  # heading right, but 2 cm off now: no success, approach again
    assert cmd.status is Status.RUNNING
    # from beside the goal: the polar law with its least speed would orbit it at 2 cm for ever
    end, _, status, _ = simulate(fp, (1.0, 1.7 * tol, 0.0), dt=0.05, t_max=20.0)
    assert status is Status.SUCCEEDED
    assert math.hypot(end[0] - goal[0], end[1] - goal[1]) <= tol
    assert abs(wrap_angle(end[2] - goal[2])) <= fp.p.yaw_tolerance


def test_lattice_goals_beside_walls_on_the_filter_estimate():
    """Two trials of `mission bench lattice-goals`: goals 0.40-0.42 m from a wall with the wall on
    the right (checked by a ray cast to the right), reached within 2 cm and 2 degrees of the TRUE
    pose while steering on the particle filter's estimate, without touching a wall."""
    from mission.bench.lattice_goals import lattice_goal_tasks, run_lattice_goal
    from sim.assets import default_world_path
    from sim.world_file import load_world

    world = load_world(default_world_path())
    tasks, _, cm = lattice_goal_tasks(world, 2, np.random.default_rng(7))
    assert len(tasks) == 2
    g = world.grid
    for i, task in enumerate(tasks):
        gx, gy, gyaw = task["goal"]
        d = np.arange(0.0, 1.0, 0.002)
        r, c = g.world_to_cell(gx + d * math.sin(gyaw), gy - d * math.cos(gyaw))  # the robot's right
        inside = g.in_bounds(r, c)
        blocked = ~inside
        blocked[inside] = g.occupied[r[inside], c[inside]]
        hit = d[np.argmax(blocked)]
        assert 0.39 <= hit <= 0.45
        assert 1.0 <= math.hypot(task["start"][0] - gx, task["start"][1] - gy) <= 3.0
        res = run_lattice_goal(world, cm, task, seed=100 + i)
        assert res["succeeded"] and res["contacts"] == 0
        assert res["err_cm"] <= 2.0 and res["err_deg"] <= 2.0


def drive_executor(ex, pose, *, dt=0.05, t_max=60.0):
    """The unicycle of ``simulate`` driven by a PathExecutor (None: the last command goes on)."""
    x, y, th = pose
    v = w = 0.0
    t, handovers, stages = 0.0, 0, []
    while t < t_max:
        cmd = ex.step((x, y, th), t)
        stages.append(ex.stage)
        if cmd is None:
            handovers += 1
        elif cmd.status is not Status.RUNNING:
            return (x, y, th), cmd.status, handovers, stages
        else:
            v += float(np.clip(cmd.v - v, -0.05, 0.05))
            w += float(np.clip(cmd.omega - w, -0.2, 0.2))
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th = wrap_angle(th + w * dt)
        t += dt
    return (x, y, th), Status.RUNNING, handovers, stages


@pytest.mark.parametrize("fine_switch", [0.25, 0.0])
def test_path_executor_hands_over_to_the_final_pose_controller(fine_switch):
    """Fine: pure pursuit to within fine_switch of the goal (or to its end: fine_switch 0), then
    the final-pose controller to 2 cm and 2 degrees; coarse: pure pursuit's own tolerance."""
    path = np.column_stack([np.linspace(0.0, 3.0, 61), np.linspace(0.0, 0.6, 61), np.zeros(61)])
    goal = (3.0, 0.6, math.radians(30))
    params = PurePursuitParams(goal_xy_tolerance=0.10, goal_yaw_tolerance=math.radians(8), use_goal_heading=True)
    ex = PathExecutor(path, goal, params=params, final=True, fine_switch=fine_switch)
    (x, y, th), status, handovers, stages = drive_executor(ex, (0.0, 0.0, 0.0))
    assert status is Status.SUCCEEDED and stages[0] == "follow" and stages[-1] == "final"
    assert math.hypot(x - goal[0], y - goal[1]) <= 0.02 and abs(wrap_angle(th - goal[2])) <= math.radians(2)
    assert handovers == (1 if fine_switch == 0.0 else 0)  # the tick the pursuit ended, without a command
    assert len(ex.ahead()) == 1  # the final controller drives: only the goal is ahead
    coarse = PathExecutor(path, goal, params=params, final=False)
    (x, y, th), status, handovers, stages = drive_executor(coarse, (0.0, 0.0, 0.0))
    assert status is Status.SUCCEEDED and set(stages) == {"follow"} and handovers == 0
    assert math.hypot(x - goal[0], y - goal[1]) <= 0.10 and abs(wrap_angle(th - goal[2])) <= math.radians(8)


def test_limit_outward_push_keeps_the_curvature_and_bounds_the_push():
    from navigation.follower import limit_outward_push

    r, a = 0.14, 0.05
    for v, w in ((0.0, 1.5), (0.0, -1.0), (0.5, 0.8), (0.3, 1.5), (-0.1, 1.2)):
        lv, lw = limit_outward_push(v, w, r, a)
        assert lw * (lv + lw * r) <= a + 1e-12
        assert lv * w == pytest.approx(v * lw)  # the same curve, slower
        assert abs(lw) < abs(w)
    assert limit_outward_push(0.5, -0.8, r, a) == (0.5, -0.8)  # a right turn pushes it inward
    assert limit_outward_push(0.5, 0.0, r, a) == (0.5, 0.0)  # straight on
