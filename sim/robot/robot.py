"""``SimRobot``: the simulated robot's body (a cylinder base carrying the arm's lift and tine
links), its drive, its contacts, the physics hooks ``Simulation.step`` calls around every physics
step, and the hooks of the fault injector. Its sensors (``sim/robot/sensors.py``) and speech
(``sim/robot/speech.py``) are mixed in; its arm is a ``SimArm`` (``sim/robot/arm.py``).
"""

from __future__ import annotations

import math

from sim._bullet import pb

from robot_api.messages import GalleryEntry

from robot_api.geometry import wrap_angle
from sim.robot.arm import SimArm
from sim.robot.context import RobotContext
from sim.robot.sensors import SensorsMixin
from sim.robot.speech import SpeechMixin
from sim.world import RING_RADIUS, gallery_faces

#: m of free space round the base (beyond the laser's ray starts, 1 cm outside the body) below
#: which physics steps at the fine rate: contacts begin there
QUIET_CLEARANCE = 0.08
#: s: a standing base's motors pull it back to the pose it stopped at with this time constant
HOLD_TIME = 0.2


def _yaw(orn) -> float:
    """The yaw of a quaternion ``(x, y, z, w)``: bit for bit ``pb.getEulerFromQuaternion(orn)[2]``
    away from gimbal lock (checked on 100,000 random rotations), without the call."""
    x, y, z, w = orn
    if abs(2.0 * (w * y - x * z)) > 0.99:  # pitch near +-90 degrees: pybullet's own branch
        return pb.getEulerFromQuaternion(orn)[2]
    return math.atan2(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z)


def _approach(current: float, target: float, max_delta: float) -> float:
    if target > current + max_delta:
        return current + max_delta
    if target < current - max_delta:
        return current - max_delta
    return target


class SimRobot(SensorsMixin, SpeechMixin):
    """The robot as the robot side sees it (the ``Robot`` protocol)."""

    def __init__(self, ctx: RobotContext):
        self._ctx = ctx  # what the robot gets of the simulation (sim/robot/context.py)
        self._client = ctx.client
        self._cfg = ctx.config.robot
        self._noise = ctx.config.noise
        world = ctx.world
        cfg = self._cfg
        c = self._client

        # --- body: a cylinder base with a lift link and a tine link
        self._z0 = cfg.clearance + cfg.body_height / 2  # base origin height
        a = cfg.arm
        base_col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=cfg.radius, height=cfg.body_height, physicsClientId=c)
        base_vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=cfg.radius, length=cfg.body_height,
                                        rgbaColor=(0.15, 0.15, 0.17, 1), physicsClientId=c)
        half = (a.tine_thickness / 2, a.tine_length / 2, a.tine_thickness / 2)
        tine_centre = (0.0, -(a.tip_reach - a.tine_length / 2), 0.0)
        tine_col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, collisionFramePosition=tine_centre, physicsClientId=c)
        tine_vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, visualFramePosition=tine_centre,
                                        rgbaColor=(0.8, 0.5, 0.1, 1), physicsClientId=c)
        x0, y0, yaw0 = world.start
        self._body = pb.createMultiBody(
            baseMass=cfg.mass, baseCollisionShapeIndex=base_col, baseVisualShapeIndex=base_vis,
            basePosition=(x0, y0, self._z0), baseOrientation=pb.getQuaternionFromEuler((0, 0, yaw0)),
            linkMasses=[0.2, 0.2], linkCollisionShapeIndices=[-1, tine_col], linkVisualShapeIndices=[-1, tine_vis],
            linkPositions=[(a.forward_offset, 0.0, 0.0), (0.0, 0.0, 0.0)],
            linkOrientations=[(0, 0, 0, 1)] * 2, linkInertialFramePositions=[(0, 0, 0), tine_centre],
            linkInertialFrameOrientations=[(0, 0, 0, 1)] * 2, linkParentIndices=[0, 1],
            linkJointTypes=[pb.JOINT_PRISMATIC, pb.JOINT_PRISMATIC], linkJointAxis=[(0, 0, 1), (0, -1, 0)],
            physicsClientId=c)
        self._j_lift, self._j_ext = 0, 1
        izz = 0.5 * cfg.mass * cfg.radius ** 2
        self._izz = izz
        pb.changeDynamics(self._body, -1, lateralFriction=0.0, spinningFriction=0.0, rollingFriction=0.0,
                          localInertiaDiagonal=(100.0, 100.0, izz), linearDamping=0.0, angularDamping=0.0,
                          physicsClientId=c)
        for j in (self._j_lift, self._j_ext):
            pb.changeDynamics(self._body, j, lateralFriction=0.5, physicsClientId=c)
        self.arm = SimArm(self)
        pb.resetJointState(self._body, self._j_lift, a.stow_lift - self._z0, physicsClientId=c)
        self.arm._apply()
        self._obstacles = set(ctx.scene.walls) | {w.body for w in ctx.scene.wells}
        self._wells = {w.body for w in ctx.scene.wells}
        self._faults = ctx.faults  # the simulator's fault injector (sim/faults/), or None

        # --- drive state
        self._cmd = (0.0, 0.0)
        self._ref = (0.0, 0.0)
        self._last_v_ref = 0.0
        self._last_w_ref = 0.0
        self._prev_xy, self._prev_yaw = (x0, y0), yaw0  # the base at the last step (odometry, distance)
        self._contacts = 0
        self._contact_steps = 0
        self._in_contact = False
        self._distance = 0.0
        # the base's (pos, orn, yaw, linear, angular velocity) as _after_physics read it, for the next
        # _before_physics of the same Simulation.step (which clears it first: nothing outside may
        # have moved the robot in between)
        self._base_state = None
        self._events: list[tuple[float, str]] = []
        self._hold = None  # (x, y, yaw) a standing base holds (_before_physics)
        self._step_dt = ctx.dt  # the current physics step (Simulation.step: one or more ticks)
        self._clearance = 0.0  # m from the laser's ray starts to the nearest return of the last scan

        self._init_sensors(world)  # odometry, scan, camera (sim/robot/sensors.py)
        self._init_speech(world)  # sim/robot/speech.py

        faces = gallery_faces()
        self._gallery = tuple(GalleryEntry(p.name, faces[p.face].copy(), p.role,
                                           p.hair[0] if p.hair else None, p.hair[1] if p.hair else None)
                              for p in world.people)
        self._after_physics_sensors()  # the first odometry and scan at t = 0

    # =============================================================== protocol
    # (the sensors' methods are in SensorsMixin, say/show/listen in SpeechMixin, the arm is SimArm)
    def now(self) -> float:
        return self._ctx.clock()

    def cmd_vel(self, v: float, omega: float) -> None:
        cfg = self._cfg
        v = float(v) if math.isfinite(v) else 0.0
        omega = float(omega) if math.isfinite(omega) else 0.0
        self._cmd = (max(-cfg.v_max, min(cfg.v_max, v)), max(-cfg.omega_max, min(cfg.omega_max, omega)))
        if self._faults is not None:
            self._faults.command(self.now(), self._cmd)

    def static_map(self):
        return self._ctx.world.grid

    def gallery(self):
        return self._gallery

    def initial_pose_guess(self) -> tuple[float, float, float]:
        return tuple(self._ctx.world.initial_guess)

    # =============================================================== physics hooks
    def _true_pose(self) -> tuple[float, float, float]:
        pos, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=self._client)
        yaw = pb.getEulerFromQuaternion(orn)[2]
        return (pos[0], pos[1], yaw)

    def _quiet(self) -> bool:
        """Nothing going on that needs the fine physics rate (``Simulation.step``): the base touches
        nothing and, unless it stands, is ``QUIET_CLEARANCE`` clear of whatever the last scan saw;
        the arm's joints are still at their targets (a ring on the hook rides on its fixed
        constraint); every coin and loose ring lies still. What is left to step is a rigid base
        gliding under its velocity loop on a flat floor, or standing."""
        if self._in_contact:
            return False
        if self._clearance < QUIET_CLEARANCE and (self._ref != (0.0, 0.0) or self._cmd != (0.0, 0.0)):
            return False  # driving near something (a standing base starts no contact)
        c = self._client
        for name, j in zip(("arm_lift", "arm_extend"), (self._j_lift, self._j_ext)):
            q, qd, *_ = pb.getJointState(self._body, j, physicsClientId=c)
            if abs(qd) > 1e-3 or abs(q + (self._z0 if name == "arm_lift" else 0.0) - self.arm._targets[name]) > 1e-3:
                return False
        scene = self._ctx.scene
        loose = [r.body for r in scene.rings if r.peg is None and not r.held_by_hook]
        for b in (*scene.coins, *loose):
            lin, ang = pb.getBaseVelocity(b, physicsClientId=c)
            if lin[0] * lin[0] + lin[1] * lin[1] + lin[2] * lin[2] > 1e-4 or \
                    ang[0] * ang[0] + ang[1] * ang[1] + ang[2] * ang[2] > 1e-2:
                return False
        return True

    def _next_due(self, steps: int, hz: float) -> int:
        """The tick (in 1 / hz) at which fine stepping would take the next scan or camera frame
        (they need the world as it is then). Odometry is interpolated inside a step; replies and
        the fault injector's delayed frames carry their own stamps and reach the robot at its next
        tick either way: none of them cuts steps, so a fault changes no step of the nominal run."""
        due = min(self._next_scan, self._next_rgb, self._next_depth)
        if not math.isfinite(due):
            return steps + 1_000_000
        return max(steps + 1, math.ceil((due - 1e-9) * hz))

    def _moved_from_outside(self) -> None:
        """Between steps a harness may have reset the base's pose (pybullet directly): forget the
        state read after the last step, and take the base as it is now for odometry (which does
        not see the jump, as after a kidnap) and for the pose a standing base holds."""
        self._base_state = None
        pos, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=self._client)
        yaw = _yaw(orn)
        if (pos[0], pos[1]) != self._prev_xy or yaw != self._prev_yaw:
            self._prev_xy, self._prev_yaw = (pos[0], pos[1]), yaw
            self._hold = None

    def _before_physics(self) -> None:
        cfg, c, dt = self._cfg, self._client, self._step_dt
        cmd = self._cmd if self._faults is None else self._faults.motor_target(self.now(), self._cmd)
        v_ref = _approach(self._ref[0], cmd[0], cfg.a_max * dt)
        w_ref = _approach(self._ref[1], cmd[1], cfg.alpha_max * dt)
        # the velocity loop's targets: the reference ramp's mean over this step, so that the base
        # (integrated semi-implicitly: it moves at the step's end velocity) covers the ramp's own
        # distance and turn at any step length
        v_tgt, w_tgt = 0.5 * (self._ref[0] + v_ref), 0.5 * (self._ref[1] + w_ref)
        self._ref = (v_ref, w_ref)
        if self._base_state is not None:
            pos, _, yaw, (lx, ly, _), (_, _, az) = self._base_state
        else:
            (lx, ly, lz), (ax, ay, az) = pb.getBaseVelocity(self._body, physicsClientId=c)
            pos, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=c)
            yaw = _yaw(orn)
        self._base_state = None
        cy, sy = math.cos(yaw), math.sin(yaw)
        vx = cy * lx + sy * ly
        vy = -sy * lx + cy * ly
        vy_tgt = 0.0
        if v_ref == 0.0 and w_ref == 0.0 and cmd[0] == 0.0 and cmd[1] == 0.0:
            # standing: the motors hold the pose the base came to rest at (a braked base does not
            # creep; without it the floor contact's residue turns it by ~1e-4 rad/s)
            if self._hold is None:
                self._hold = (pos[0], pos[1], yaw)
            hx, hy, hyaw = self._hold
            ex, ey = hx - pos[0], hy - pos[1]
            v_tgt = (cy * ex + sy * ey) / HOLD_TIME
            vy_tgt = (-sy * ex + cy * ey) / HOLD_TIME
            w_tgt = wrap_angle(hyaw - yaw) / HOLD_TIME
        else:
            self._hold = None
        tau = max(4.0 * self._ctx.dt, 2.0 * dt)  # velocity loop time constant (4 ticks; 2 steps when longer)
        fmax = cfg.traction * cfg.mass * cfg.a_max
        # feedback on the error against the last step's target (where the base should be now) and
        # feedforward of the target's change (no lead builds up on a ramp)
        fx = cfg.mass * ((self._last_v_ref - vx) / tau + (v_tgt - self._last_v_ref) / dt)
        fy = cfg.mass * ((vy_tgt - vy) / tau + vx * az)  # no side slip: feedback + centripetal feedforward
        self._last_v_ref = v_tgt
        norm = math.hypot(fx, fy)
        if norm > fmax:
            fx, fy = fx * fmax / norm, fy * fmax / norm
        tz = self._izz * ((self._last_w_ref - az) / tau + (w_tgt - self._last_w_ref) / dt)
        self._last_w_ref = w_tgt
        tmax = cfg.traction * self._izz * cfg.alpha_max * 4.0
        tz = max(-tmax, min(tmax, tz))
        pb.applyExternalForce(self._body, -1, (cy * fx - sy * fy, sy * fx + cy * fy, 0.0), pos, pb.WORLD_FRAME,
                              physicsClientId=c)
        pb.applyExternalTorque(self._body, -1, (0.0, 0.0, tz), pb.WORLD_FRAME, physicsClientId=c)

    def _after_physics(self) -> None:
        c = self._client
        if self._faults is not None:
            self._faults.step(self)
        pos, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=c)
        roll, pitch, yaw = pb.getEulerFromQuaternion(orn)
        tipped = abs(roll) > 0.01 or abs(pitch) > 0.01
        if tipped:  # a base never tips; keep it upright
            pb.resetBasePositionAndOrientation(self._body, (pos[0], pos[1], self._z0),
                                               pb.getQuaternionFromEuler((0, 0, yaw)), physicsClientId=c)
            lin, ang = pb.getBaseVelocity(self._body, physicsClientId=c)
            pb.resetBaseVelocity(self._body, lin, (0.0, 0.0, ang[2]), physicsClientId=c)
        # the body's motion over this step: its displacement along the mean heading (and the
        # sub-millimetre sideways residue of integrating a curve) and its turn; exact at any step
        # length, unlike velocity times dt
        dx, dy = pos[0] - self._prev_xy[0], pos[1] - self._prev_xy[1]
        dyaw = wrap_angle(yaw - self._prev_yaw)
        mid = self._prev_yaw + dyaw / 2
        ds = dx * math.cos(mid) + dy * math.sin(mid)
        dl = -dx * math.sin(mid) + dy * math.cos(mid)  # sideways: the integrator's residue in curves
        self._distance += math.hypot(dx, dy)
        self._prev_xy, self._prev_yaw = (pos[0], pos[1]), yaw

        # contacts with walls and wells
        touching = None
        for cp in pb.getContactPoints(bodyA=self._body, physicsClientId=c):
            if cp[2] in self._obstacles and cp[8] < 0.001:
                touching = cp
                break
        if touching is not None:
            self._contact_steps += 1
            if not self._in_contact:
                self._contacts += 1
                what = "a well" if touching[2] in self._wells else "a wall"
                self._event(f"contact with {what} at ({touching[6][0]:.2f}, {touching[6][1]:.2f}), the base at "
                            f"({pos[0]:.2f}, {pos[1]:.2f})")
        self._in_contact = touching is not None

        # odometry: integrate the measured body motion of this step
        if not tipped:
            lin, ang = pb.getBaseVelocity(self._body, physicsClientId=c)
            if ang[0] != 0.0 or ang[1] != 0.0:
                # a planar base: the contact solver's roll and pitch residue is taken out each step
                # (left alone it rocks the standing base, more at longer steps, and the camera with it)
                ang = (0.0, 0.0, ang[2])
                pb.resetBaseVelocity(self._body, lin, ang, physicsClientId=c)
            self._base_state = (pos, orn, yaw, lin, ang)
        self._integrate_odometry(ds, dyaw, dl)

        self.arm._check_hook()
        self.arm._check_peg()
        self._after_physics_sensors()
        self._deliver_speech()

    # =============================================================== fault internals (sim/faults/)
    def _teleport(self, x: float, y: float, yaw: float) -> None:
        """Put the robot down at (x, y, yaw), at rest, with whatever hangs on its hook (the kidnap
        fault, ``Simulation.place_robot``). Odometry is not told; the distance travelled does not
        count the jump. Not on the robot's public view: the robot side cannot move itself so."""
        c = self._client
        pos, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=c)
        new_pos, new_orn = (x, y, self._z0), pb.getQuaternionFromEuler((0, 0, wrap_angle(yaw)))
        inv_p, inv_o = pb.invertTransform(pos, orn)
        carried = []
        for ring in self.arm._held:
            rp, ro = pb.getBasePositionAndOrientation(ring.body, physicsClientId=c)
            carried.append((ring.body, pb.multiplyTransforms(inv_p, inv_o, rp, ro)))
        pb.resetBasePositionAndOrientation(self._body, new_pos, new_orn, physicsClientId=c)
        pb.resetBaseVelocity(self._body, (0, 0, 0), (0, 0, 0), physicsClientId=c)
        self._hold = None
        for body, (rel_p, rel_o) in carried:
            wp, wo = pb.multiplyTransforms(new_pos, new_orn, rel_p, rel_o)
            pb.resetBasePositionAndOrientation(body, wp, wo, physicsClientId=c)
            pb.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=c)
        self._prev_xy, self._prev_yaw = (x, y), wrap_angle(yaw)

    def _slip_ring_off(self, ring) -> tuple[float, float, float]:
        """A held ring slides off the tine's tip and falls (the grasp_slip fault)."""
        c = self._client
        pb.removeConstraint(ring.hook_constraint, physicsClientId=c)
        ring.hook_constraint = None
        ring.held_by_hook = False
        self.arm._held.remove(ring)
        tip, vel = self.arm._tine_tip()
        _, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=c)
        yaw = pb.getEulerFromQuaternion(orn)[2]
        out = (math.sin(yaw), -math.cos(yaw))  # the robot's right, along the tine
        pos = (tip[0] + out[0] * (RING_RADIUS + 0.03), tip[1] + out[1] * (RING_RADIUS + 0.03), tip[2])
        _, rorn = pb.getBasePositionAndOrientation(ring.body, physicsClientId=c)
        pb.resetBasePositionAndOrientation(ring.body, pos, rorn, physicsClientId=c)
        pb.resetBaseVelocity(ring.body, (vel[0] + 0.2 * out[0], vel[1] + 0.2 * out[1], -0.2), (0, 0, 0),
                             physicsClientId=c)
        self._event(f"ring {ring.colour} slipped off the hook")
        return pos

    # =============================================================== events
    def _event(self, what: str) -> None:
        self._events.append((self.now(), what))
