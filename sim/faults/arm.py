"""Arm faults (``GROUPS['arm']``): grasp_slip, coin_bounce."""

from __future__ import annotations

import math

#: grasp_slip's hazard while the base moves, in units of i / 10 per second: SLIP_JOLT (bumps and
#: jolts, whatever the motion) plus (push / SLIP_PUSH)^2, push being how hard the ring is pushed
#: outward along the tine (m/s^2; turning in place, driving round to the left). SLIP_PUSH is the
#: RMS push at the tip over the default mission's motion, so a robot that drives as it does
#: unladen meets about i / 10 per second of motion.
SLIP_JOLT = 0.05
SLIP_PUSH = 0.2


class ArmFaults:
    """The arm faults: a held ring slides off the hook, a coin bounces out of its well.

    A part of ``FaultInjector`` (``sim/faults/injector.py``): the per-fault state (``self.s``, the
    episodes, queues and the rest, set up in its ``__init__``), ``inject``, ``_i`` and the free
    places are there.
    """

    def _grasp_slip(self, robot, t: float) -> None:
        from sim._bullet import pb

        c, dt = self.sim.client, robot._step_dt  # (a ring on the hook: fine steps)
        st = self.s["grasp_slip"]
        i = self._i("grasp_slip", t)
        if i <= 0:
            return
        (lx, ly, _), (_, _, az) = pb.getBaseVelocity(robot._body, physicsClientId=c)
        if math.hypot(lx, ly) < 0.02 and abs(az) < 0.1:
            return
        (bx, by, _), orn = pb.getBasePositionAndOrientation(robot._body, physicsClientId=c)
        yaw = pb.getEulerFromQuaternion(orn)[2]
        v = lx * math.cos(yaw) + ly * math.sin(yaw)  # forward speed
        right = (math.sin(yaw), -math.cos(yaw))
        for ring in list(robot.arm._held):
            if ring.body not in self._grasp:
                # the slip threshold, drawn when the ring is first seen on the hook
                self._grasp[ring.body] = [0.0, float(st.rng.exponential(1.0))]
            acc = self._grasp[ring.body]
            (rx, ry, _), _ = pb.getBasePositionAndOrientation(ring.body, physicsClientId=c)
            r = (rx - bx) * right[0] + (ry - by) * right[1]  # m out along the tine
            push = max(0.0, az * (v + az * r))  # m/s^2 outward along the tine (its centripetal need)
            acc[0] += dt * i / 10.0 * (SLIP_JOLT + (push / SLIP_PUSH) ** 2)
            if acc[0] < acc[1]:
                continue
            pos = robot._slip_ring_off(ring)
            self.inject(t, "grasp_slip", f"ring {ring.colour} slid off the hook at ({pos[0]:.2f}, {pos[1]:.2f}) "
                                         f"(pushed out {push:.2f} m/s^2)")

    def _coin_bounce(self, robot, t: float) -> None:
        from sim._bullet import pb

        c = self.sim.client
        st = self.s["coin_bounce"]
        for body in self.sim.scene.coins:
            if body in self._coins_done:
                continue
            (x, y, z), _ = pb.getBasePositionAndOrientation(body, physicsClientId=c)
            well = next((w for w in self.sim.scene.wells
                         if math.hypot(x - w.x, y - w.y) < w.radius and z < w.height), None)
            if well is None:
                if z < 0.02:  # on the floor: it never landed in a well
                    self._coins_done.add(body)
                continue
            lin, _ = pb.getBaseVelocity(body, physicsClientId=c)
            if math.sqrt(sum(v * v for v in lin)) > 0.05:
                continue
            self._coins_done.add(body)
            u = float(st.rng.random())
            a = float(st.rng.uniform(-math.pi / 3, math.pi / 3))
            if u >= self._i("coin_bounce", t):
                continue
            rx, ry, _ = robot._true_pose()
            away = math.atan2(well.y - ry, well.x - rx) + a  # away from the robot
            pb.resetBasePositionAndOrientation(body, (well.x, well.y, well.height + 0.05), (0, 0, 0, 1),
                                               physicsClientId=c)
            pb.resetBaseVelocity(body, (1.2 * math.cos(away), 1.2 * math.sin(away), 1.0), (0, 0, 0),
                                 physicsClientId=c)
            self.inject(t, "coin_bounce", f"coin bounced out of the {well.colour} well")
