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
        self._faults = ctx.faults  # the simulator's fault injector (sim/faults/), or None

        # --- drive state
        self._cmd = (0.0, 0.0)
        self._ref = (0.0, 0.0)
        self._last_v_ref = 0.0
        self._last_w_ref = 0.0
        self._prev_xy = (x0, y0)
        self._contacts = 0
        self._contact_steps = 0
        self._in_contact = False
        self._distance = 0.0
        # the base's (pos, orn, yaw, linear, angular velocity) as _after_physics read it, for the next
        # _before_physics of the same Simulation.step (which clears it first: nothing outside may
        # have moved the robot in between)
        self._base_state = None
        self._events: list[tuple[float, str]] = []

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

    def _before_physics(self) -> None:
        cfg, c, dt = self._cfg, self._client, self._ctx.dt
        cmd = self._cmd if self._faults is None else self._faults.motor_target(self.now(), self._cmd)
        v_ref = _approach(self._ref[0], cmd[0], cfg.a_max * dt)
        w_ref = _approach(self._ref[1], cmd[1], cfg.alpha_max * dt)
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
        tau = 4.0 * dt  # velocity loop time constant
        fmax = cfg.traction * cfg.mass * cfg.a_max
        fx = cfg.mass * ((v_ref - vx) / tau + (v_ref - self._last_v_ref) / dt)  # feedback + feedforward
        fy = cfg.mass * (-vy / tau + vx * az)  # no side slip: feedback + centripetal feedforward
        self._last_v_ref = v_ref
        norm = math.hypot(fx, fy)
        if norm > fmax:
            fx, fy = fx * fmax / norm, fy * fmax / norm
        tz = self._izz * ((w_ref - az) / tau + (w_ref - self._last_w_ref) / dt)
        self._last_w_ref = w_ref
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
        self._distance += math.hypot(pos[0] - self._prev_xy[0], pos[1] - self._prev_xy[1])
        self._prev_xy = (pos[0], pos[1])

        # contacts with walls and wells
        touching = False
        for cp in pb.getContactPoints(bodyA=self._body, physicsClientId=c):
            if cp[2] in self._obstacles and cp[8] < 0.001:
                touching = True
                break
        if touching:
            self._contact_steps += 1
            if not self._in_contact:
                self._contacts += 1
                self._event("contact with an obstacle")
        self._in_contact = touching

        # odometry: integrate the measured body motion of this step
        lin, ang = pb.getBaseVelocity(self._body, physicsClientId=c)
        (lx, ly, _), (_, _, az) = lin, ang
        if not tipped:
            self._base_state = (pos, orn, yaw, lin, ang)
        self._integrate_odometry(yaw, lx, ly, az)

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
        for body, (rel_p, rel_o) in carried:
            wp, wo = pb.multiplyTransforms(new_pos, new_orn, rel_p, rel_o)
            pb.resetBasePositionAndOrientation(body, wp, wo, physicsClientId=c)
            pb.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=c)
        self._prev_xy = (x, y)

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
