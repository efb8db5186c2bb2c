"""The robot's side arm (``SimArm``, the ``Arm`` protocol): lift and extension joints, a hook
tine that takes a ring off its peg and hangs it back, a coin dispenser.

The arm's joints are links of the robot's body (``SimRobot`` builds it); ``SimRobot._after_physics``
calls :meth:`SimArm._check_hook` and :meth:`SimArm._check_peg` after every physics step.
"""

from __future__ import annotations

import math

import numpy as np
from sim._bullet import pb

from robot_api.messages import ArmState

from sim.world import RING_MASS, RING_RADIUS, RING_TUBE

ARM_JOINTS = ("arm_lift", "arm_extend")
PEG_CATCH = 0.025  # m: a held ring whose centre comes down this close to an empty peg hangs on it
G = 9.81


class SimArm:
    """The side arm (see ``ArmConfig``): lift and extension joints, a hook tine, coins.

    ``robot`` is the ``SimRobot`` it is mounted on (its body, client, context and event log).
    """

    def __init__(self, robot):
        self._robot = robot
        cfg = robot._cfg.arm
        self._cfg = cfg
        self._coins = cfg.coins
        self._targets = {"arm_lift": cfg.stow_lift, "arm_extend": 0.0}
        self._held: list = []

    # -- protocol
    def limits(self) -> dict[str, tuple[float, float]]:
        return {"arm_lift": tuple(self._cfg.lift_range), "arm_extend": (0.0, self._cfg.extend_max)}

    def command(self, *, lift: float | None = None, extend: float | None = None) -> None:
        lim = self.limits()
        if lift is not None:
            self._targets["arm_lift"] = float(np.clip(lift, *lim["arm_lift"]))
        if extend is not None:
            self._targets["arm_extend"] = float(np.clip(extend, *lim["arm_extend"]))
        self._apply()

    def state(self) -> ArmState:
        r = self._robot
        pos, vel = {}, {}
        for name, j in zip(ARM_JOINTS, (r._j_lift, r._j_ext)):
            q, qd, *_ = pb.getJointState(r._body, j, physicsClientId=r._client)
            pos[name] = q + (r._z0 if name == "arm_lift" else 0.0)
            vel[name] = qd
        load = sum(ring_mass for ring_mass in (self._ring_mass(h) for h in self._held)) * G
        if load > 0:
            load *= 1.0 + 0.02 * float(r._ctx.streams.arm.standard_normal())
        return ArmState(stamp=r.now(), positions=pos, velocities=vel, hook_load=float(load), coins_left=self._coins)

    def release_coin(self) -> bool:
        if self._coins <= 0:
            return False
        r = self._robot
        tip, vel = self._tine_tip()
        self._coins -= 1
        r._ctx.spawn_coin((tip[0], tip[1], tip[2] - 0.025), vel)
        r._event(f"coin released at ({tip[0]:.2f}, {tip[1]:.2f}, {tip[2]:.2f})")
        return True

    def drop_ring(self) -> bool:
        r = self._robot
        if not self._held:
            return False
        for ring in self._held:
            pb.removeConstraint(ring.hook_constraint, physicsClientId=r._client)
            ring.hook_constraint = None
            ring.held_by_hook = False
            r._event(f"ring {ring.colour} dropped from the hook")
        self._held = []
        return True

    # -- internals
    def _apply(self) -> None:
        r = self._robot
        c = r._client
        pb.setJointMotorControl2(r._body, r._j_lift, pb.POSITION_CONTROL, targetPosition=self._targets["arm_lift"] - r._z0,
                                 force=300.0, positionGain=0.5, maxVelocity=self._cfg.lift_speed, physicsClientId=c)
        pb.setJointMotorControl2(r._body, r._j_ext, pb.POSITION_CONTROL, targetPosition=self._targets["arm_extend"],
                                 force=300.0, maxVelocity=self._cfg.extend_speed, physicsClientId=c)

    def _held_colour(self) -> str | None:
        return self._held[0].colour if self._held else None

    def _ring_mass(self, ring) -> float:
        return RING_MASS

    def _tine_tip(self):
        """The tine's tip in the world, and the tine link's linear velocity."""
        r = self._robot
        a = self._cfg
        ls = pb.getLinkState(r._body, r._j_ext, computeLinkVelocity=1, computeForwardKinematics=1,
                             physicsClientId=r._client)
        pos, orn = ls[4], ls[5]  # link frame (the joint frame), world
        rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        tip = np.array(pos) + rot @ np.array([0.0, -a.tip_reach, 0.0])
        vel = tuple(ls[6])
        return tuple(tip), vel

    # -- physics hooks (``SimRobot._after_physics``, every step)
    def _check_hook(self) -> None:
        """Take a ring when the tine, through its hole, lifts against it."""
        r = self._robot
        q_lift, *_ = pb.getJointState(r._body, r._j_lift, physicsClientId=r._client)
        if self._targets["arm_lift"] - (q_lift + r._z0) <= 0.002:  # the lift is not pushing up
            return
        a = self._cfg
        c = r._client
        tip, _ = self._tine_tip()
        tip = np.array(tip)
        _, orn = pb.getBasePositionAndOrientation(r._body, physicsClientId=c)
        yaw = pb.getEulerFromQuaternion(orn)[2]
        out_dir = np.array([math.sin(yaw), -math.cos(yaw), 0.0])  # the robot's right
        root = tip - out_dir * a.tine_length
        for ring in r._ctx.scene.rings:
            if ring.peg is None:
                continue
            rpos, rorn = pb.getBasePositionAndOrientation(ring.body, physicsClientId=c)
            rot = np.array(pb.getMatrixFromQuaternion(rorn)).reshape(3, 3)
            a_l = rot.T @ (root - np.array(rpos))
            b_l = rot.T @ (tip - np.array(rpos))
            if a_l[0] * b_l[0] > 0:  # the tine does not cross the ring's plane
                continue
            s = a_l[0] / (a_l[0] - b_l[0]) if a_l[0] != b_l[0] else 0.0
            p = a_l + s * (b_l - a_l)
            radial = math.hypot(p[1], p[2])
            if radial > RING_RADIUS - RING_TUBE - a.tine_thickness / 2 + 0.002:
                continue
            if not pb.getContactPoints(ring.body, r._body, -1, r._j_ext, physicsClientId=c):
                continue
            # through the hole and lifting against the ring: it comes off its peg onto the tine
            pb.removeConstraint(ring.peg, physicsClientId=c)
            ring.peg = None
            ls = pb.getLinkState(r._body, r._j_ext, computeForwardKinematics=1, physicsClientId=c)
            inv_p, inv_o = pb.invertTransform(ls[0], ls[1])  # the constraint frame is the link's centre of mass
            rel_p, rel_o = pb.multiplyTransforms(inv_p, inv_o, rpos, rorn)
            ring.hook_constraint = pb.createConstraint(r._body, r._j_ext, ring.body, -1, pb.JOINT_FIXED,
                                                       (0, 0, 0), rel_p, (0, 0, 0), parentFrameOrientation=rel_o,
                                                       physicsClientId=c)
            ring.held_by_hook = True
            self._held.append(ring)
            r._event(f"ring {ring.colour} taken by the hook")

    def _check_peg(self) -> None:
        """Hang a held ring back on an empty peg: the tine, lowering, brings the ring's centre down
        to the peg within ``PEG_CATCH`` (the peg catches the top of its hole, as the hook took it)."""
        if not self._held:
            return
        r = self._robot
        q_lift, *_ = pb.getJointState(r._body, r._j_lift, physicsClientId=r._client)
        if self._targets["arm_lift"] - (q_lift + r._z0) >= -0.002:  # the lift is not going down
            return
        c = r._client
        sc = r._ctx.scene
        taken = [ring.centre for ring in sc.rings if ring.peg is not None]
        for ring in list(self._held):
            rpos, _ = pb.getBasePositionAndOrientation(ring.body, physicsClientId=c)
            for centre, orn, normal in sc.pegs:
                if any(math.dist(centre, t) < 1e-6 for t in taken):
                    continue
                if math.hypot(rpos[0] - centre[0], rpos[1] - centre[1]) > PEG_CATCH or \
                        not (-0.03 <= rpos[2] - centre[2] <= 0.003):
                    continue
                pb.removeConstraint(ring.hook_constraint, physicsClientId=c)
                ring.hook_constraint, ring.held_by_hook = None, False
                self._held.remove(ring)
                pb.resetBasePositionAndOrientation(ring.body, centre, orn, physicsClientId=c)
                pb.resetBaseVelocity(ring.body, (0, 0, 0), (0, 0, 0), physicsClientId=c)
                ring.peg = pb.createConstraint(ring.body, -1, -1, -1, pb.JOINT_FIXED, (0, 0, 0), (0, 0, 0), centre,
                                               childFrameOrientation=orn, physicsClientId=c)
                pb.changeConstraint(ring.peg, maxForce=500, physicsClientId=c)
                ring.centre, ring.orn, ring.normal = centre, orn, normal
                taken.append(centre)
                r._event(f"ring {ring.colour} hung on a peg")
                break
