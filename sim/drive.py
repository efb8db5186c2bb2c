"""Open-loop driving: ``mission drive``. Steps the simulator under a list of velocity commands."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from robot_api.messages import DepthImage, RgbImage
from sim.world import World


def drive(world: World, commands, *, seed: int = 0, noise: str = "default", frames_dir: Path | None = None,
          camera_rate: float = 5.0, gui: bool = False, control_dt: float = 0.1, faults="none",
          config=None) -> dict:
    """Drive the robot open loop.

    Args:
        world: the world.
        commands: (v m/s, omega rad/s, seconds) segments, applied in order.
        seed, noise: sensor noise seed and profile.
        frames_dir: when given, the camera streams at ``camera_rate`` and every RGB frame is saved
            as ``rgb_NNNN.png`` and every depth frame as ``depth_NNNN.png`` (16-bit, millimetres,
            0 = no return).
        control_dt: how often sensors are drained (s).
        faults: a fault spec for the simulator (``sim/faults/spec.py``); ``none`` changes nothing.
        config: the simulator's ``SimConfig`` (None: the defaults).

    Returns:
        A JSON-ready dict: final true pose, final odometry pose, contact count, number of frames,
        sim time, and a SHA-256 digest of every sensor message (odometry, scans, images).
    """
    import cv2

    from sim.faults import parse_faults
    from sim.simulator import Simulation

    faults = parse_faults(faults) if isinstance(faults, (str, type(None))) else faults  # a bad spec: before any file
    if frames_dir is not None:
        frames_dir.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256()
    counts = {"rgb": 0, "depth": 0, "scans": 0, "odometry": 0}
    last_odo = None
    with Simulation(world, seed=seed, noise=noise, gui=gui, faults=faults, config=config) as sim:
        robot = sim.robot
        if frames_dir is not None:
            robot.set_camera_rate(camera_rate)

        def drain():
            nonlocal last_odo
            for o in robot.read_odometry():
                digest.update(np.array([o.stamp, o.x, o.y, o.yaw, o.v, o.omega]).tobytes())
                counts["odometry"] += 1
                last_odo = o
            for s in robot.read_scans():
                digest.update(np.float64(s.stamp).tobytes() + s.ranges.tobytes())
                counts["scans"] += 1
            for im in robot.read_images():
                digest.update(np.float64(im.stamp).tobytes() + im.data.tobytes())
                if isinstance(im, RgbImage):
                    counts["rgb"] += 1
                    if frames_dir is not None:
                        cv2.imwrite(str(frames_dir / f"rgb_{im.seq:04d}.png"), cv2.cvtColor(im.data, cv2.COLOR_RGB2BGR))
                elif isinstance(im, DepthImage):
                    counts["depth"] += 1
                    if frames_dir is not None:
                        mm = np.nan_to_num(im.data * 1000.0, nan=0.0)
                        cv2.imwrite(str(frames_dir / f"depth_{im.seq:04d}.png"), np.clip(mm, 0, 65535).astype(np.uint16))

        drain()
        for v, w, secs in commands:
            robot.cmd_vel(v, w)
            remaining = secs
            while remaining > 1e-9:
                step = min(control_dt, remaining)
                sim.step(step)
                remaining -= step
                drain()
        robot.cmd_vel(0.0, 0.0)
        tx, ty, tyaw = sim.truth.robot_pose()
        result = {
            "world": world.name,
            "seed": seed,
            "noise": noise,
            "sim_time_s": round(sim.time, 6),
            "true_pose": {"x": tx, "y": ty, "yaw": tyaw},
            "odometry_pose": {"x": last_odo.x, "y": last_odo.y, "yaw": last_odo.yaw} if last_odo else None,
            "odometry_frame_origin": {"x": world.start[0], "y": world.start[1], "yaw": world.start[2]},
            "contacts": sim.truth.contacts,
            "contact_steps": sim.truth.contact_steps,
            "distance_m": round(sim.truth.distance, 6),
            "frames": counts["rgb"],
            "depth_frames": counts["depth"],
            "scans": counts["scans"],
            "odometry_messages": counts["odometry"],
            "renders": robot.renders,
            "sensor_sha256": digest.hexdigest(),
        }
        if sim.faults is not None:
            result["faults"] = sim.truth.fault_report()
    return result
