"""Render colour training samples for perception.colour: rings and wells of the six colours seen
from varied distances, angles and light directions in the simulator.

Offline training data, so it may use ground truth: each object's pixels come from pybullet's
segmentation mask (eroded by one pixel), and a sample is the mean RGB of those pixels in one
rendered frame. Writes ``perception/data/colour_samples.npz`` with arrays

- ``rgb``   (N, 3) float32, mean RGB 0..255 of the object's pixels,
- ``label`` (N,) int8, index into ``robot_api.messages.COLOURS``,
- ``kind``  (N,) int8, 0 ring, 1 well,
- ``light`` (N,) int8, index of the light direction (``lights`` holds them, (L, 3)),
- ``distance`` (N,) float32, camera-to-object distance (m), ``pixels`` (N,) int32 mask size.

Usage: ``python tools/colour_samples.py [--out PATH] [--seed N] [--poses N]``
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robot_api.messages import COLOURS  # noqa: E402
from sim._bullet import pb  # noqa: E402
from sim.config import SimConfig  # noqa: E402
from sim.simulator import Simulation  # noqa: E402
from sim.world_file import load_world  # noqa: E402

RES = 0.05
W, H = 6.0, 4.0  # room (m); inner wall surfaces at 0.1 and W - 0.1, H - 0.1


def room_rows() -> str:
    cols, rows = int(W / RES), int(H / RES)
    return "\n".join("".join("#" if (r < 2 or r >= rows - 2 or c < 2 or c >= cols - 2) else "." for c in range(cols))
                     for r in range(rows)) + "\n"


def world_doc() -> dict:
    rings = []
    for i, colour in enumerate(COLOURS):  # north and south walls, alternating
        x = 0.9 + 0.85 * i
        y = H - 0.3 if i % 2 == 0 else 0.3
        rings.append({"colour": colour, "at": {"x": round(x, 2), "y": y}, "height": 0.3 + 0.04 * i})
    cylinders = [{"colour": c, "at": {"x": 1.5 + 1.5 * (i % 3), "y": 1.4 + 1.2 * (i // 3)}} for i, c in enumerate(COLOURS)]
    return {
        "format": 1, "name": "colour-samples",
        "grid": {"resolution": RES, "origin": [0.0, 0.0, 0.0], "rows": room_rows()},
        "robot": {"start": {"x": 0.6, "y": 2.0, "yaw": 0.0}},
        "people": [
            {"name": "gargamel", "face": 3, "at": {"x": W - 0.3, "y": 2.0}, "role": "gargamel",
             "prefers": {"hair_length": "long", "hair_colour": "dark"}},
            {"name": "anna", "face": 40, "at": {"x": 0.3, "y": 1.0}, "hair": {"length": "long", "colour": "dark"},
             "favourite_colour": "green", "will_marry": True},
        ],
        "rings": rings, "cylinders": cylinders, "posters": [],
    }


def light_directions(rng: np.random.Generator, n: int) -> np.ndarray:
    """The simulator's default light first, then random directions from low to steep elevation."""
    out = [(0.4, 0.3, 1.0)]
    while len(out) < n:
        az = rng.uniform(-math.pi, math.pi)
        el = rng.uniform(math.radians(15), math.radians(85))
        out.append((math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)))
    return np.array(out)


def render_with_mask(sim: Simulation):
    r = sim.robot
    eye, fwd, up, _ = r._camera_pose()
    cc = sim.config.robot.camera
    view = pb.computeViewMatrix(eye, [eye[i] + fwd[i] for i in range(3)], up, physicsClientId=sim.client)
    _, _, rgba, _, seg = pb.getCameraImage(cc.width, cc.height, view, r._proj, renderer=pb.ER_TINY_RENDERER,
                                           shadow=0, lightDirection=sim.config.light_direction,
                                           physicsClientId=sim.client)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(cc.height, cc.width, 4)[:, :, :3]
    seg = np.asarray(seg, dtype=np.int64).reshape(cc.height, cc.width)
    return rgb, seg & ((1 << 24) - 1), eye


def main(argv=None) -> int:
    import cv2

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "perception" / "data" / "colour_samples.npz"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--lights", type=int, default=8)
    ap.add_argument("--poses", type=int, default=60, help="robot poses per light")
    ap.add_argument("--min-pixels", type=int, default=25)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    lights = light_directions(rng, args.lights)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "world.yaml"
        path.write_text(yaml.safe_dump(world_doc(), sort_keys=False))
        world = load_world(path)
        rows = []
        for li, light in enumerate(lights):
            with Simulation(world, seed=args.seed, noise="none", config=SimConfig(light_direction=tuple(light))) as sim:
                objects = ([(0, COLOURS.index(rb.colour), rb.body, rb.centre) for rb in sim.scene.rings]
                           + [(1, COLOURS.index(wb.colour), wb.body, (wb.x, wb.y, wb.height / 2)) for wb in sim.scene.wells])
                done = 0
                while done < args.poses:
                    kind, label, body, centre = objects[int(rng.integers(len(objects)))]
                    d = rng.uniform(0.5, 2.8)
                    a = rng.uniform(-math.pi, math.pi) if kind == 1 else None
                    if kind == 0:  # a ring: from its front half-space, up to 60 degrees off its normal
                        rb = next(o for o in sim.scene.rings if o.body == body)
                        base = math.atan2(rb.normal[1], rb.normal[0])
                        a = base + rng.uniform(-math.radians(60), math.radians(60))
                    x, y = centre[0] + d * math.cos(a), centre[1] + d * math.sin(a)
                    if not (0.35 < x < W - 0.35 and 0.35 < y < H - 0.35) or world.wall_clearance(x, y) < 0.25:
                        continue
                    if any(math.hypot(x - wb.x, y - wb.y) < wb.radius + 0.25 for wb in sim.scene.wells):
                        continue
                    yaw = math.atan2(centre[1] - y, centre[0] - x) + rng.uniform(-0.35, 0.35)
                    pb.resetBasePositionAndOrientation(sim.robot._body, (x, y, sim.robot._z0),
                                                       pb.getQuaternionFromEuler((0, 0, yaw)), physicsClientId=sim.client)
                    rgb, seg, eye = render_with_mask(sim)
                    done += 1
                    for k2, l2, b2, c2 in objects:
                        mask = cv2.erode((seg == b2).astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
                        n = int(mask.sum())
                        if n < args.min_pixels:
                            continue
                        mean = rgb[mask].astype(np.float64).mean(axis=0)
                        dist = math.dist(eye, c2)
                        rows.append((*mean, l2, k2, li, dist, n))
    arr = np.array(rows, dtype=np.float64)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, rgb=arr[:, :3].astype(np.float32), label=arr[:, 3].astype(np.int8),
                        kind=arr[:, 4].astype(np.int8), light=arr[:, 5].astype(np.int8),
                        distance=arr[:, 6].astype(np.float32), pixels=arr[:, 7].astype(np.int32),
                        lights=lights.astype(np.float32), colours=np.array(COLOURS))
    counts = {c: int((arr[:, 3] == i).sum()) for i, c in enumerate(COLOURS)}
    print(f"{len(arr)} samples -> {out}: {counts}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
