"""The simulated robot: a differential-drive base with odometry, an RGB-D camera, a laser scanner,
a side arm with a hook and a coin dispenser, and speech.

``SimRobot`` satisfies ``robot_api.protocol.Robot`` (structurally; it does not import behaviours).
Everything it hands out is sensor data; the true pose stays behind the underscore and in
``SimTruth``.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from sim._bullet import pb

from robot_api.messages import ArmState, CameraInfo, DepthImage, GalleryEntry, LaserScan, Odometry, RgbImage, Utterance

from robot_api.geometry import wrap_angle
from sim.people import Dialogue, speaking_time
from sim.world import RING_MASS, RING_RADIUS, RING_TUBE, gallery_faces

ARM_JOINTS = ("arm_lift", "arm_extend")
PEG_CATCH = 0.025  # m: a held ring whose centre comes down this close to an empty peg hangs on it
G = 9.81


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


class SimArm:
    """The side arm (see ``ArmConfig``): lift and extension joints, a hook tine, coins."""

    def __init__(self, robot: "SimRobot"):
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
        load = sum(ring_mass for ring_mass in (r._ring_mass(h) for h in self._held)) * G
        if load > 0:
            load *= 1.0 + 0.02 * float(r._sim.rngs["arm"].standard_normal())
        return ArmState(stamp=r.now(), positions=pos, velocities=vel, hook_load=float(load), coins_left=self._coins)

    def release_coin(self) -> bool:
        if self._coins <= 0:
            return False
        r = self._robot
        tip, vel = r._tine_tip()
        self._coins -= 1
        r._sim.spawn_coin((tip[0], tip[1], tip[2] - 0.025), vel)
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


class SimRobot:
    """The robot as the robot side sees it (the ``Robot`` protocol)."""

    def __init__(self, sim):
        self._sim = sim
        self._client = sim.client
        self._cfg = sim.config.robot
        self._noise = sim.config.noise
        world = sim.world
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
        self._obstacles = set(sim.scene.walls) | {w.body for w in sim.scene.wells}
        self._faults = sim.faults  # the simulator's fault injector (sim/faults/), or None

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

        # --- odometry (odom frame starts at (0, 0, 0))
        rng = sim.rngs["odometry"]
        nz = self._noise
        self._odo_rng = rng
        self._odo_scale = (1.0 + nz.linear_scale_sigma * float(rng.standard_normal()),
                           1.0 + nz.angular_scale_sigma * float(rng.standard_normal()))
        self._odo = [0.0, 0.0, 0.0]
        self._odo_vel = (0.0, 0.0)
        self._odo_q: deque[Odometry] = deque()
        self._next_odo = 0.0

        # --- scan
        sc = cfg.scan
        self._scan_q: deque[LaserScan] = deque()
        self._next_scan = 0.0
        n = sc.beams
        self._scan_angles = -math.pi + 2 * math.pi * np.arange(n) / n
        self._scan_start_r = cfg.radius + 0.01
        if sc.model not in ("plane", "bullet"):
            raise ValueError(f"scan model: expected plane or bullet, got {sc.model!r}")
        self._laser = None
        if sc.model == "plane":
            from sim.laser import PlaneLaser

            self._laser = PlaneLaser(c, height=sc.height, grid=world.grid, wall_height=world.wall_height,
                                     wall_bodies=sim.scene.walls)

        # --- camera
        cc = cfg.camera
        self._cam_info = CameraInfo(cc.width, cc.height, cc.fov_v, cc.near, cc.far, cc.max_range,
                                    tuple(cc.mount_xyz), cc.mount_pitch)
        self._proj = pb.computeProjectionMatrixFOV(math.degrees(cc.fov_v), cc.width / cc.height, cc.near, cc.far,
                                                   physicsClientId=c)
        self._cam_rate = 0.0
        self._next_rgb = math.inf
        self._next_depth = math.inf
        self._img_q: deque = deque()
        self._seq = {"rgb": 0, "depth": 0}
        self._render_cache: tuple | None = None
        self.renders = 0  # how many times the renderer actually ran

        # --- speech
        self._dialogue = Dialogue(world, sim.rngs["speech"], sim.config.speech_reply_delay)
        self._speaking_until = 0.0
        self._pending: list[tuple[float, str, str]] = []
        self._heard: deque[Utterance] = deque()
        self._transcript: list[tuple[float, str, str]] = []
        self._shown: list[tuple[float, np.ndarray]] = []
        self._events: list[tuple[float, str]] = []

        faces = gallery_faces()
        self._gallery = tuple(GalleryEntry(p.name, faces[p.face].copy(), p.role,
                                           p.hair[0] if p.hair else None, p.hair[1] if p.hair else None)
                              for p in world.people)
        self._after_physics_sensors()  # the first odometry and scan at t = 0

    # =============================================================== protocol
    def now(self) -> float:
        return self._sim.time

    def cmd_vel(self, v: float, omega: float) -> None:
        cfg = self._cfg
        v = float(v) if math.isfinite(v) else 0.0
        omega = float(omega) if math.isfinite(omega) else 0.0
        self._cmd = (max(-cfg.v_max, min(cfg.v_max, v)), max(-cfg.omega_max, min(cfg.omega_max, omega)))
        if self._faults is not None:
            self._faults.command(self.now(), self._cmd)

    def read_odometry(self) -> list[Odometry]:
        out = list(self._odo_q)
        self._odo_q.clear()
        return out

    def read_scans(self) -> list[LaserScan]:
        out = list(self._scan_q)
        self._scan_q.clear()
        return out

    def camera_info(self) -> CameraInfo:
        return self._cam_info

    def set_camera_rate(self, hz: float) -> None:
        hz = max(0.0, float(hz))
        if hz == self._cam_rate:
            return
        self._cam_rate = hz
        if hz == 0.0:
            self._next_rgb = self._next_depth = math.inf
            return
        lag = self._cfg.camera.depth_lag
        t = self.now() + self._sim.dt
        self._next_rgb = t + max(0.0, -lag)
        self._next_depth = t + max(0.0, lag)

    def read_images(self) -> list[RgbImage | DepthImage]:
        out = list(self._img_q)
        self._img_q.clear()
        return out

    def say(self, text: str) -> None:
        text = str(text)
        now = self.now()
        self._transcript.append((now, "robot", text))
        start = max(now, self._speaking_until)
        self._speaking_until = start + speaking_time(text)
        person = self._dialogue.listener(self._true_pose())
        if person is None:
            return
        shown = any(now - t <= 60.0 for t, _ in self._shown)
        reply, meaning = self._dialogue.answer(person, text, shown_recently=shown, ring_colour=self.arm._held_colour())
        due = self._speaking_until + self._dialogue.delay()
        if self._faults is not None:
            reply = self._faults.reply(now, person.name, reply, meaning)
            if reply is None:
                return
        self._pending.append((due, person.name, reply))
        self._pending.sort(key=lambda p: p[0])

    def show(self, image: np.ndarray) -> None:
        self._shown.append((self.now(), np.array(image, copy=True)))
        self._transcript.append((self.now(), "robot", "[shows a picture]"))

    def listen(self) -> Utterance | None:
        self._deliver_speech()
        return self._heard.popleft() if self._heard else None

    def static_map(self):
        return self._sim.world.grid

    def gallery(self):
        return self._gallery

    def initial_pose_guess(self) -> tuple[float, float, float]:
        return tuple(self._sim.world.initial_guess)

    # =============================================================== physics hooks
    def _true_pose(self) -> tuple[float, float, float]:
        pos, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=self._client)
        yaw = pb.getEulerFromQuaternion(orn)[2]
        return (pos[0], pos[1], yaw)

    def _before_physics(self) -> None:
        cfg, c, dt = self._cfg, self._client, self._sim.dt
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
        c, dt = self._client, self._sim.dt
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
        v = math.cos(yaw) * lx + math.sin(yaw) * ly
        ds, dth = v * dt, az * dt
        nz, rng = self._noise, self._odo_rng
        ds_m = ds * self._odo_scale[0]
        dth_m = dth * self._odo_scale[1]
        if nz.linear_noise > 0:
            ds_m += nz.linear_noise * math.sqrt(abs(ds)) * float(rng.standard_normal())
        if nz.angular_noise > 0 or nz.angular_per_metre > 0:
            sd = math.sqrt(nz.angular_noise ** 2 * abs(dth) + nz.angular_per_metre ** 2 * abs(ds))
            dth_m += sd * float(rng.standard_normal())
        if self._faults is not None:
            ds_m, dth_m = self._faults.odometry(self.now(), ds_m, dth_m)
        ox, oy, oth = self._odo
        mid = oth + dth_m / 2
        self._odo = [ox + ds_m * math.cos(mid), oy + ds_m * math.sin(mid), wrap_angle(oth + dth_m)]
        self._odo_vel = (ds_m / dt, dth_m / dt)

        self._check_hook()
        self._check_peg()
        self._after_physics_sensors()

    def _after_physics_sensors(self) -> None:
        t = self.now()
        eps = 1e-9
        if t + eps >= self._next_odo:
            self._odo_q.append(Odometry(t, self._odo[0], self._odo[1], self._odo[2], *self._odo_vel))
            self._next_odo += 1.0 / self._cfg.odom_rate
        if t + eps >= self._next_scan:
            self._scan_q.append(self._scan(t))
            self._next_scan += 1.0 / self._cfg.scan.rate
        if t + eps >= self._next_rgb:
            self._emit(self._capture("rgb", t))
            self._next_rgb += 1.0 / self._cam_rate
        if t + eps >= self._next_depth:
            self._emit(self._capture("depth", t))
            self._next_depth += 1.0 / self._cam_rate
        self._deliver_speech()

    # =============================================================== sensors
    def _scan(self, t: float) -> LaserScan:
        sc = self._cfg.scan
        x, y, yaw = self._true_pose()
        mx, my = sc.mount_xy
        lx = x + math.cos(yaw) * mx - math.sin(yaw) * my
        ly = y + math.sin(yaw) * mx + math.cos(yaw) * my
        ang = self._scan_angles + yaw
        d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        r0 = self._scan_start_r
        frac = None
        if self._laser is not None:
            sim = self._sim
            self._laser.refresh((len(sim.scene.coins), tuple(sim.scene.boxes)))
            frac = self._laser.fractions(np.column_stack([lx + r0 * d[:, 0], ly + r0 * d[:, 1]]), d, sc.range_max - r0)
        if frac is None:  # pybullet's rays (the reference, and the fallback of the plane model)
            starts = np.column_stack([lx + r0 * d[:, 0], ly + r0 * d[:, 1], np.full(len(ang), sc.height)])
            ends = np.column_stack([lx + sc.range_max * d[:, 0], ly + sc.range_max * d[:, 1],
                                    np.full(len(ang), sc.height)])
            hits = pb.rayTestBatch(starts.tolist(), ends.tolist(), numThreads=0, physicsClientId=self._client)
            frac = np.array([h[2] if h[0] >= 0 else 1.0 for h in hits])
        ranges = r0 + frac * (sc.range_max - r0)
        if self._noise.scan_sigma > 0:
            ranges = ranges + self._noise.scan_sigma * self._sim.rngs["scan"].standard_normal(len(ranges))
        ranges = np.where(frac >= 1.0, np.inf, np.maximum(ranges, sc.range_min))
        if self._faults is not None:
            ranges = self._faults.scan(self, t, ranges)
        return LaserScan(t, float(-math.pi), float(2 * math.pi / sc.beams), ranges.astype(np.float32),
                         sc.range_min, sc.range_max, tuple(sc.mount_xy))

    def _camera_pose(self):
        cc = self._cfg.camera
        pos, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=self._client)
        yaw = pb.getEulerFromQuaternion(orn)[2]
        cy, sy = math.cos(yaw), math.sin(yaw)
        mx, my, mz = cc.mount_xyz
        eye = (pos[0] + cy * mx - sy * my, pos[1] + sy * mx + cy * my, mz)
        cp, sp = math.cos(cc.mount_pitch), math.sin(cc.mount_pitch)
        fwd = (cy * cp, sy * cp, -sp)
        up = (cy * sp, sy * sp, cp)
        return eye, fwd, up, yaw

    def _dynamic_state(self) -> tuple:
        c = self._client
        out = []
        for r in self._sim.scene.rings:
            if r.peg is None:
                out.extend(pb.getBasePositionAndOrientation(r.body, physicsClientId=c)[0])
        for b in self._sim.scene.coins:
            out.extend(pb.getBasePositionAndOrientation(b, physicsClientId=c)[0])
        for b in self._sim.scene.boxes:  # boxes of the blocked_path fault (none without faults)
            out.extend(pb.getBasePositionAndOrientation(b, physicsClientId=c)[0])
        return tuple(out)

    def _emit(self, img) -> None:
        """Deliver a captured frame (through the fault injector when there is one)."""
        if self._faults is None:
            self._img_q.append(img)
        else:
            self._faults.image(self, img)

    def _render(self):
        eye, fwd, up, yaw = self._camera_pose()
        key = (eye, yaw, self._dynamic_state())
        if self._render_cache is not None:
            k0, buffers = self._render_cache
            same = (len(k0[2]) == len(key[2]) and max(abs(a - b) for a, b in zip(k0[0], key[0])) < 1e-5
                    and abs(wrap_angle(k0[1] - key[1])) < 1e-5
                    and all(abs(a - b) < 1e-5 for a, b in zip(k0[2], key[2])))
            if same:
                return buffers
        cc = self._cfg.camera
        target = (eye[0] + fwd[0], eye[1] + fwd[1], eye[2] + fwd[2])
        view = pb.computeViewMatrix(eye, target, up, physicsClientId=self._client)
        _, _, rgba, depth, _ = pb.getCameraImage(
            cc.width, cc.height, view, self._proj, renderer=pb.ER_TINY_RENDERER,
            flags=pb.ER_NO_SEGMENTATION_MASK, shadow=0, lightDirection=self._sim.config.light_direction,
            physicsClientId=self._client)
        self.renders += 1
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(cc.height, cc.width, 4)[:, :, :3].copy()
        d = np.asarray(depth, dtype=np.float64).reshape(cc.height, cc.width)
        z = cc.far * cc.near / (cc.far - (cc.far - cc.near) * d)
        z[d >= 1.0 - 1e-7] = np.nan
        buffers = (rgb, z)
        self._render_cache = (key, buffers)
        return buffers

    def _capture(self, kind: str, t: float):
        rgb, z = self._render()
        self._seq[kind] += 1
        cc = self._cfg.camera
        if kind == "rgb":
            img = rgb
            if self._noise.rgb_sigma > 0:
                # N(0, sigma) per channel, rounded and clipped; drawn and added in float32 in place
                # (exact to 3e-5 grey levels, the same distribution; numpy's float32 normals)
                n = self._sim.rngs["rgb"].standard_normal(img.shape, dtype=np.float32)
                n *= np.float32(self._noise.rgb_sigma)
                n += img
                np.rint(n, out=n)
                np.clip(n, 0, 255, out=n)
                img = n.astype(np.uint8)
            else:
                img = img.copy()
            return RgbImage(t, img, self._seq[kind])
        if self._noise.depth_scale > 0:
            # Kinect axial noise in float32 (the depth image's own type), in place
            z = z.astype(np.float32)
            sigma = z - np.float32(0.4)
            np.square(sigma, out=sigma)
            sigma *= np.float32(0.0019)
            sigma += np.float32(0.0012)
            if self._noise.depth_scale != 1.0:
                sigma *= np.float32(self._noise.depth_scale)
            n = self._sim.rngs["depth"].standard_normal(z.shape, dtype=np.float32)
            n *= sigma
            z += n
            z[(z < cc.min_range) | (z > cc.max_range)] = np.nan
            return DepthImage(t, z, self._seq[kind])
        z = z.copy()
        z[(z < cc.min_range) | (z > cc.max_range)] = np.nan
        return DepthImage(t, z.astype(np.float32), self._seq[kind])

    # =============================================================== arm internals
    def _ring_mass(self, ring) -> float:
        return RING_MASS

    def _tine_tip(self):
        a = self._cfg.arm
        ls = pb.getLinkState(self._body, self._j_ext, computeLinkVelocity=1, computeForwardKinematics=1,
                             physicsClientId=self._client)
        pos, orn = ls[4], ls[5]  # link frame (the joint frame), world
        rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        tip = np.array(pos) + rot @ np.array([0.0, -a.tip_reach, 0.0])
        vel = tuple(ls[6])
        return tuple(tip), vel

    def _check_hook(self) -> None:
        """Take a ring when the tine, through its hole, lifts against it."""
        arm = self.arm
        q_lift, *_ = pb.getJointState(self._body, self._j_lift, physicsClientId=self._client)
        if arm._targets["arm_lift"] - (q_lift + self._z0) <= 0.002:  # the lift is not pushing up
            return
        a = self._cfg.arm
        c = self._client
        tip, _ = self._tine_tip()
        tip = np.array(tip)
        _, orn = pb.getBasePositionAndOrientation(self._body, physicsClientId=c)
        yaw = pb.getEulerFromQuaternion(orn)[2]
        out_dir = np.array([math.sin(yaw), -math.cos(yaw), 0.0])  # the robot's right
        root = tip - out_dir * a.tine_length
        for ring in self._sim.scene.rings:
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
            if not pb.getContactPoints(ring.body, self._body, -1, self._j_ext, physicsClientId=c):
                continue
            # through the hole and lifting against the ring: it comes off its peg onto the tine
            pb.removeConstraint(ring.peg, physicsClientId=c)
            ring.peg = None
            ls = pb.getLinkState(self._body, self._j_ext, computeForwardKinematics=1, physicsClientId=c)
            inv_p, inv_o = pb.invertTransform(ls[0], ls[1])  # the constraint frame is the link's centre of mass
            rel_p, rel_o = pb.multiplyTransforms(inv_p, inv_o, rpos, rorn)
            ring.hook_constraint = pb.createConstraint(self._body, self._j_ext, ring.body, -1, pb.JOINT_FIXED,
                                                       (0, 0, 0), rel_p, (0, 0, 0), parentFrameOrientation=rel_o,
                                                       physicsClientId=c)
            ring.held_by_hook = True
            arm._held.append(ring)
            self._event(f"ring {ring.colour} taken by the hook")

    def _check_peg(self) -> None:
        """Hang a held ring back on an empty peg: the tine, lowering, brings the ring's centre down
        to the peg within ``PEG_CATCH`` (the peg catches the top of its hole, as the hook took it)."""
        arm = self.arm
        if not arm._held:
            return
        q_lift, *_ = pb.getJointState(self._body, self._j_lift, physicsClientId=self._client)
        if arm._targets["arm_lift"] - (q_lift + self._z0) >= -0.002:  # the lift is not going down
            return
        c = self._client
        sc = self._sim.scene
        taken = [r.centre for r in sc.rings if r.peg is not None]
        for ring in list(arm._held):
            rpos, _ = pb.getBasePositionAndOrientation(ring.body, physicsClientId=c)
            for centre, orn, normal in sc.pegs:
                if any(math.dist(centre, t) < 1e-6 for t in taken):
                    continue
                if math.hypot(rpos[0] - centre[0], rpos[1] - centre[1]) > PEG_CATCH or \
                        not (-0.03 <= rpos[2] - centre[2] <= 0.003):
                    continue
                pb.removeConstraint(ring.hook_constraint, physicsClientId=c)
                ring.hook_constraint, ring.held_by_hook = None, False
                arm._held.remove(ring)
                pb.resetBasePositionAndOrientation(ring.body, centre, orn, physicsClientId=c)
                pb.resetBaseVelocity(ring.body, (0, 0, 0), (0, 0, 0), physicsClientId=c)
                ring.peg = pb.createConstraint(ring.body, -1, -1, -1, pb.JOINT_FIXED, (0, 0, 0), (0, 0, 0), centre,
                                               childFrameOrientation=orn, physicsClientId=c)
                pb.changeConstraint(ring.peg, maxForce=500, physicsClientId=c)
                ring.centre, ring.orn, ring.normal = centre, orn, normal
                taken.append(centre)
                self._event(f"ring {ring.colour} hung on a peg")
                break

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
        tip, vel = self._tine_tip()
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

    # =============================================================== speech internals
    def _deliver_speech(self) -> None:
        now = self.now()
        while self._pending and self._pending[0][0] <= now + 1e-9:
            t, who, text = self._pending.pop(0)
            self._heard.append(Utterance(t, text))
            self._transcript.append((t, who, text))

    def _event(self, what: str) -> None:
        self._events.append((self.now(), what))
