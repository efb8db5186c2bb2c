"""The robot's sensors, a part of ``SimRobot``: odometry, the laser scanner and the RGB-D camera.

``SensorsMixin`` holds their state (set up by ``_init_sensors``), their protocol methods
(``read_odometry``, ``read_scans``, ``camera_info``, ``set_camera_rate``, ``read_images``) and
their internals. It reads what ``SimRobot`` sets up before it: ``_ctx``, ``_client``, ``_cfg``,
``_noise``, ``_body``, ``_faults`` and ``_true_pose``. Every message is queued when its time comes
(``_after_physics_sensors``, after each physics step) and handed out by the ``read_*`` methods;
a fault injector (``sim/faults/``) sees scans, odometry increments and frames on their way.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from sim._bullet import pb

from robot_api.messages import CameraInfo, DepthImage, LaserScan, Odometry, RgbImage

from robot_api.geometry import wrap_angle

#: m and rad: a frame is rendered again only when the camera or a moving body has moved this much
#: since the last render (0.1 mm, 0.1 mrad: under 0.03 px at 320 x 240; a standing base rocks on
#: its contacts by about a tenth of that)
RENDER_TOLERANCE = 1e-4


class SensorsMixin:
    """Odometry, laser and camera of ``SimRobot`` (see the module docstring)."""

    def _init_sensors(self, world) -> None:
        ctx = self._ctx
        cfg = self._cfg
        c = self._client

        # --- odometry (odom frame starts at (0, 0, 0))
        rng = ctx.streams.odometry
        nz = self._noise
        self._odo_rng = rng
        self._odo_scale = (1.0 + nz.linear_scale_sigma * float(rng.standard_normal()),
                           1.0 + nz.angular_scale_sigma * float(rng.standard_normal()))
        self._odo = [0.0, 0.0, 0.0]
        self._odo_vel = (0.0, 0.0)
        self._odo_start = (0.0, 0.0, 0.0)  # the odometry at the current step's start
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
                                     wall_bodies=ctx.scene.walls)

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

    # =============================================================== protocol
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
        t = self.now() + self._ctx.dt
        self._next_rgb = t + max(0.0, -lag)
        self._next_depth = t + max(0.0, lag)

    def read_images(self) -> list[RgbImage | DepthImage]:
        out = list(self._img_q)
        self._img_q.clear()
        return out

    # =============================================================== after each physics step
    def _integrate_odometry(self, ds: float, dth: float, dl: float = 0.0) -> None:
        """Odometry: integrate this step's measured body motion (``ds`` m along the heading,
        ``dth`` rad of turn, ``dl`` m sideways), with the noise model of ``NoiseConfig`` (on the
        distance and the turn)."""
        dt = self._step_dt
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
        self._odo_start = (ox, oy, oth)  # where this step began (odometry inside a long step)
        mid = oth + dth_m / 2
        cm, sm = math.cos(mid), math.sin(mid)
        self._odo = [ox + ds_m * cm - dl * sm, oy + ds_m * sm + dl * cm, wrap_angle(oth + dth_m)]
        self._odo_vel = (ds_m / dt, dth_m / dt)

    def _after_physics_sensors(self) -> None:
        """Queue the odometry, scan and frames whose time has come."""
        t = self.now()
        eps = 1e-9
        if t + eps >= self._next_odo:
            # at the tick fine stepping would take it; inside a longer step the base moved at the
            # step's one velocity (semi-implicit integration), so its odometry there is the
            # straight interpolation between the step's ends
            hz = 1.0 / self._ctx.dt
            t0 = t - self._step_dt
            (x0, y0, a0), (x1, y1, a1) = self._odo_start, self._odo
            turn = wrap_angle(a1 - a0)
            while t + eps >= self._next_odo:
                stamp = math.ceil((self._next_odo - eps) * hz) / hz
                f = 1.0 if stamp >= t else max(0.0, (stamp - t0) / (t - t0))
                self._odo_q.append(Odometry(min(stamp, t), x0 + f * (x1 - x0), y0 + f * (y1 - y0),
                                            wrap_angle(a0 + f * turn), *self._odo_vel,
                                            frame_id="odom", child_frame_id="base_footprint"))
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

    # =============================================================== laser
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
            scene = self._ctx.scene
            self._laser.refresh((len(scene.coins), tuple(scene.boxes)))
            frac = self._laser.fractions(np.column_stack([lx + r0 * d[:, 0], ly + r0 * d[:, 1]]), d, sc.range_max - r0)
        if frac is None:  # pybullet's rays (the reference, and the fallback of the plane model)
            starts = np.column_stack([lx + r0 * d[:, 0], ly + r0 * d[:, 1], np.full(len(ang), sc.height)])
            ends = np.column_stack([lx + sc.range_max * d[:, 0], ly + sc.range_max * d[:, 1],
                                    np.full(len(ang), sc.height)])
            hits = pb.rayTestBatch(starts.tolist(), ends.tolist(), numThreads=0, physicsClientId=self._client)
            frac = np.array([h[2] if h[0] >= 0 else 1.0 for h in hits])
        self._clearance = float(np.min(frac)) * (sc.range_max - r0)
        ranges = r0 + frac * (sc.range_max - r0)
        if self._noise.scan_sigma > 0:
            ranges = ranges + self._noise.scan_sigma * self._ctx.streams.scan.standard_normal(len(ranges))
        # REP 117: nothing hit within range_max is +inf, a reading below range_min (too close to
        # measure) -inf
        ranges = np.where(frac >= 1.0, np.inf, np.where(ranges < sc.range_min, -np.inf, ranges))
        if self._faults is not None:
            ranges = self._faults.scan(self, t, ranges)
        return LaserScan(t, float(-math.pi), float(2 * math.pi / sc.beams), ranges.astype(np.float32),
                         sc.range_min, sc.range_max, tuple(sc.mount_xy))

    # =============================================================== camera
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
        for r in self._ctx.scene.rings:
            if r.peg is None:
                out.extend(pb.getBasePositionAndOrientation(r.body, physicsClientId=c)[0])
        for b in self._ctx.scene.coins:
            out.extend(pb.getBasePositionAndOrientation(b, physicsClientId=c)[0])
        for b in self._ctx.scene.boxes:  # boxes of the blocked_path fault (none without faults)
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
            tol = RENDER_TOLERANCE
            same = (len(k0[2]) == len(key[2]) and max(abs(a - b) for a, b in zip(k0[0], key[0])) < tol
                    and abs(wrap_angle(k0[1] - key[1])) < tol
                    and all(abs(a - b) < tol for a, b in zip(k0[2], key[2])))
            if same:
                return buffers
        cc = self._cfg.camera
        target = (eye[0] + fwd[0], eye[1] + fwd[1], eye[2] + fwd[2])
        view = pb.computeViewMatrix(eye, target, up, physicsClientId=self._client)
        _, _, rgba, depth, _ = pb.getCameraImage(
            cc.width, cc.height, view, self._proj, renderer=pb.ER_TINY_RENDERER,
            flags=pb.ER_NO_SEGMENTATION_MASK, shadow=0, lightDirection=self._ctx.config.light_direction,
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
                n = self._ctx.streams.rgb.standard_normal(img.shape, dtype=np.float32)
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
            n = self._ctx.streams.depth.standard_normal(z.shape, dtype=np.float32)
            n *= sigma
            z += n
            z[(z < cc.min_range) | (z > cc.max_range)] = np.nan
            return DepthImage(t, z, self._seq[kind])
        z = z.copy()
        z[(z < cc.min_range) | (z > cc.max_range)] = np.nan
        return DepthImage(t, z.astype(np.float32), self._seq[kind])
