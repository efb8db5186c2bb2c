"""Small worlds for simulator tests, written to a temporary directory."""

from __future__ import annotations

from pathlib import Path

import yaml

from sim.world_file import load_world

RES = 0.05


def box_rows(width_m: float = 4.0, height_m: float = 3.0, wall_cells: int = 2) -> str:
    """An empty rectangular room: walls `wall_cells` thick, interior free, origin (0, 0)."""
    w, h = int(round(width_m / RES)), int(round(height_m / RES))
    rows = []
    for r in range(h):
        rows.append("".join("#" if (r < wall_cells or r >= h - wall_cells or c < wall_cells or c >= w - wall_cells)
                            else "." for c in range(w)))
    return "\n".join(rows) + "\n"


def box_world_doc(**overrides) -> dict:
    """A 4 m x 3 m room (inner walls at x = 0.1, 3.9 and y = 0.1, 2.9) with a small story."""
    doc = {
        "format": 1,
        "name": "test-box",
        "grid": {"resolution": RES, "origin": [0.0, 0.0, 0.0], "rows": box_rows()},
        "robot": {"start": {"x": 1.0, "y": 1.5, "yaw": 0.0}},
        "people": [
            {"name": "gargamel", "face": 3, "at": {"x": 3.7, "y": 1.5}, "role": "gargamel",
             "prefers": {"hair_length": "long", "hair_colour": "dark"}},
            {"name": "anna", "face": 40, "at": {"x": 2.0, "y": 2.7}, "hair": {"length": "long", "colour": "dark"},
             "favourite_colour": "green", "will_marry": True},
        ],
        "rings": [{"colour": "green", "at": {"x": 1.0, "y": 0.3}}],
        "cylinders": [{"colour": "green", "at": {"x": 2.5, "y": 1.2}}],
        "posters": [{"image": "ring:red", "at": {"x": 3.0, "y": 2.7}}],
    }
    doc.update(overrides)
    return doc


def write_world(tmp_path: Path, doc: dict | None = None, name: str = "world.yaml") -> Path:
    Path(tmp_path).mkdir(parents=True, exist_ok=True)
    path = Path(tmp_path) / name
    path.write_text(yaml.safe_dump(doc or box_world_doc(), sort_keys=False))
    return path


def box_world(tmp_path: Path, **overrides):
    return load_world(write_world(tmp_path, box_world_doc(**overrides)))


def ask(sim, text: str, wait: float = 8.0):
    """Say ``text`` and step the simulation until a reply is heard, at most ``wait`` s of
    simulated time; the reply's text, or None."""
    sim.robot.say(text)
    t_end = sim.time + wait
    while sim.time < t_end:
        sim.step(0.1)
        u = sim.robot.listen()
        if u is not None:
            return u.text
    return None


def drive_collect(sim, commands, *, dt=0.1):
    """Drive ``commands`` ((v, omega, seconds), ...) open loop; every message, with the true pose
    (and the renders so far) after each control step of ``dt`` s."""
    from robot_api.messages import RgbImage

    r = sim.robot
    out = {"odometry": [], "scans": [], "rgb": [], "depth": [], "truth": [], "renders": []}
    for v, w, secs in commands:
        r.cmd_vel(v, w)
        for _ in range(int(round(secs / dt))):
            sim.step(dt)
            out["odometry"] += r.read_odometry()
            out["scans"] += r.read_scans()
            for im in r.read_images():
                out["rgb" if isinstance(im, RgbImage) else "depth"].append(im)
            out["truth"].append((sim.time, sim.truth.robot_pose()))
            out["renders"].append(r.renders)
    return out


def place_robot(sim, x, y, yaw):
    """The robot's base put at (x, y) facing ``yaw``, at rest (for rendered scenes)."""
    from sim._bullet import pb

    r = sim.robot
    pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                       physicsClientId=sim.client)
    pb.resetBaseVelocity(r._body, (0, 0, 0), (0, 0, 0), physicsClientId=sim.client)


def camera_frame(sim):
    """One RGB and one depth frame taken standing where the robot is: ``(rgb, depth)`` images."""
    r = sim.robot
    sim.step(0.05)
    r.read_images()
    r.set_camera_rate(5.0)
    sim.step(0.1)
    r.set_camera_rate(0.0)
    ims = r.read_images()
    return [i for i in ims if i.data.ndim == 3][0], [i for i in ims if i.data.ndim == 2][0]
