"""Scene tests rendered in pybullet: faces against ground truth (still and moving, through the
frame pairing), colour labels of rendered rings and wells."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from perception.colour import ColourClassifier
from perception.faces import FaceDetector
from perception.sync import FrameSync
from sim._bullet import pb
from sim.simulator import Simulation
from simworlds import box_world
from robot_api.geometry import wrap_angle

ROOT = Path(__file__).resolve().parents[2]


def place(sim, x, y, yaw):
    r = sim.robot
    pb.resetBasePositionAndOrientation(r._body, (x, y, r._z0), pb.getQuaternionFromEuler((0, 0, yaw)),
                                       physicsClientId=sim.client)
    pb.resetBaseVelocity(r._body, (0, 0, 0), (0, 0, 0), physicsClientId=sim.client)


def frame(sim):
    r = sim.robot
    r.set_camera_rate(5.0)
    sim.step(0.1)
    r.set_camera_rate(0.0)
    ims = r.read_images()
    return next(i for i in ims if i.data.ndim == 3), next(i for i in ims if i.data.ndim == 2)


def angle_deg(a, b):
    return math.degrees(math.acos(np.clip(np.dot(a, b), -1.0, 1.0)))


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    return box_world(tmp_path_factory.mktemp("faces"))


def test_rendered_faces_land_on_their_true_positions(world):
    with Simulation(world, seed=0, noise="none") as sim:
        r = sim.robot
        det = FaceDetector(r.camera_info(), r.static_map(), r.gallery())
        truth = {f["name"]: f for f in sim.truth.faces()}
        views = [("gargamel", 2.7, 1.5, 0.0), ("gargamel", 2.4, 2.2, -0.45), ("gargamel", 3.0, 0.9, 0.7),
                 ("anna", 2.0, 1.3, math.pi / 2), ("anna", 1.2, 1.6, 0.9)]
        for name, x, y, yaw in views:
            place(sim, x, y, yaw)
            rgb, depth = frame(sim)
            dets = [d for d in det.detect(rgb.data, depth.data, sim.truth.robot_pose(), stamp=rgb.stamp)
                    if math.dist(d.position, truth[name]["position"]) < 0.3]
            assert len(dets) == 1, (name, x, y)
            d = dets[0]
            assert math.dist(d.position, truth[name]["position"]) < 0.05
            assert angle_deg(d.extra["normal"], truth[name]["normal"]) < 5.0
            assert d.identity == name
            ax, ay, ayaw = d.approach
            n = truth[name]["normal"]
            want = np.array(truth[name]["position"][:2]) + 0.5 * np.array(n)
            assert math.dist((ax, ay), want) < 0.06
            assert abs(wrap_angle(ayaw - math.atan2(-n[1], -n[0]))) < math.radians(5)


def test_faces_from_a_turning_robot_through_the_frame_pairing(world):
    """The robot turns at 0.8 rad/s past gargamel; RGB and depth are 30 ms apart. With the pose
    interpolated at each frame's stamp the positions stay within 5 cm."""
    with Simulation(world, seed=3, noise="default") as sim:
        r = sim.robot
        place(sim, 2.6, 1.5, -0.6)
        det = FaceDetector(r.camera_info(), r.static_map(), r.gallery())
        sync = FrameSync()
        true_pos = next(f["position"] for f in sim.truth.faces() if f["name"] == "gargamel")
        r.cmd_vel(0.0, 0.8)
        sim.step(0.5)
        r.set_camera_rate(5.0)
        errors = []
        for _ in range(40):  # 2 s at 20 Hz pose samples (true poses stand in for localization)
            sim.step(0.05)
            sync.add_pose(sim.time, sim.truth.robot_pose())
            for im in r.read_images():
                sync.add(im)
            for pair in sync.pop_pairs():
                for d in det.detect(pair.rgb.data, pair.depth.data, pair.pose, stamp=pair.stamp):
                    if d.identity == "gargamel":
                        errors.append(math.dist(d.position, true_pos))
        assert len(errors) >= 2
        assert max(errors) < 0.05


def _room_with_round_pillar(tmp_path, *, radius: float, face_angle: float):
    """A 5 x 4 m room with a round pillar of ``radius`` m at (2.5, 2.0) and anna's face on it,
    placed at ``face_angle`` (rad) around the pillar (the loader snaps the flat picture onto it)."""
    from simworlds import RES, box_world_doc, write_world
    from sim.world_file import load_world

    w, h = int(round(5.0 / RES)), int(round(4.0 / RES))
    rows = []
    for r in range(h):
        y = (h - r - 0.5) * RES
        rows.append("".join("#" if (r < 2 or r >= h - 2 or c < 2 or c >= w - 2
                                    or math.hypot((c + 0.5) * RES - 2.5, y - 2.0) < radius) else "."
                            for c in range(w)))
    doc = box_world_doc(grid={"resolution": RES, "origin": [0.0, 0.0, 0.0], "rows": "\n".join(rows) + "\n"},
                        robot={"start": {"x": 0.6, "y": 0.6, "yaw": 0.0}},
                        rings=[{"colour": "green", "at": {"x": 1.0, "y": 0.3}}],
                        cylinders=[{"colour": "green", "at": {"x": 1.0, "y": 3.0}}], posters=[])
    doc["people"][0]["at"] = {"x": 4.7, "y": 2.0}
    d = radius + 0.15
    doc["people"][1]["at"] = {"x": round(2.5 + d * math.cos(face_angle), 3), "y": round(2.0 + d * math.sin(face_angle), 3)}
    return load_world(write_world(tmp_path, doc))


def test_a_face_on_a_round_pillar_gets_its_own_normal_not_the_maps_chord(tmp_path):
    """A flat picture on a round pillar of 0.6 m: the static map's nearest wall line is a chord
    (here about 20 degrees off), so the picture's normal comes from its own plane in depth. From
    0.8 to 1.8 m and up to 40 degrees off its normal, with default noise: within 5 degrees, and
    the approach pose within 8 cm of 0.5 m out along the true normal."""
    from perception.walls import wall_normal

    world = _room_with_round_pillar(tmp_path, radius=0.3, face_angle=math.radians(30))
    with Simulation(world, seed=0, noise="default") as sim:
        r = sim.robot
        det = FaceDetector(r.camera_info(), r.static_map(), r.gallery())
        t = next(f for f in sim.truth.faces() if f["name"] == "anna")
        tn, tp = np.array(t["normal"][:2]), np.array(t["position"][:2])
        # the case this test is about: the map's line alone is well off
        est = wall_normal(r.static_map(), tp[0], tp[1], tuple(tp + tn))
        assert est is not None and angle_deg(est.normal, tn) > 10.0
        seen = 0
        for (dist, off), d in _pillar_face_views(sim, det, tp, tn, (0.8, 1.2, 1.8), (-40, -20, 0, 20, 40)):
            seen += 1
            assert angle_deg(d.extra["normal"], tn) < 5.0, (dist, off)
            assert math.dist(d.approach[:2], tp + 0.5 * tn) < 0.08, (dist, off)
        assert seen >= 12


def _pillar_face_views(sim, det, tp, tn, dists, offs):
    """The robot placed ``dist`` m from the face at ``tp`` and ``off`` degrees off its normal
    ``tn``, facing it: ((dist, off), detection) for each detection within 0.3 m of it."""
    for dist in dists:
        for off in offs:
            a = math.atan2(tn[1], tn[0]) + math.radians(off)
            x, y = tp[0] + dist * math.cos(a), tp[1] + dist * math.sin(a)
            place(sim, x, y, math.atan2(tp[1] - y, tp[0] - x))
            rgb, depth = frame(sim)
            for d in det.detect(rgb.data, depth.data, sim.truth.robot_pose(), stamp=rgb.stamp):
                if math.dist(d.position[:2], tp) < 0.3:
                    yield (dist, off), d



def test_a_face_on_a_round_pillar_is_named_the_squeeze_from_its_own_plane(tmp_path):
    """The picture's width is foreshortened by the angle between the view ray and its normal; on
    a round pillar that normal is the picture's own plane, not the map's chord (about 20 degrees
    off here). With the chord's squeeze lea's face on a depot pillar was "unknown" from in front
    (0.73 to 0.78, under the 0.8 threshold) and never courted; named with its own plane."""
    world = _room_with_round_pillar(tmp_path, radius=0.3, face_angle=math.radians(30))
    with Simulation(world, seed=0, noise="default") as sim:
        r = sim.robot
        det = FaceDetector(r.camera_info(), r.static_map(), r.gallery())
        t = next(f for f in sim.truth.faces() if f["name"] == "anna")
        tn, tp = np.array(t["normal"][:2]), np.array(t["position"][:2])
        names = [d.identity for _, d in _pillar_face_views(sim, det, tp, tn, (0.6, 0.9, 1.3), (-30, -15, 0, 15, 30))]
        assert len(names) >= 12
        assert names.count("anna") >= 0.9 * len(names), names


def _tool():
    spec = importlib.util.spec_from_file_location("colour_samples", ROOT / "tools" / "colour_samples.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def colour_world(tmp_path_factory):
    import yaml

    from sim.world_file import load_world

    tool = _tool()
    path = tmp_path_factory.mktemp("colours") / "world.yaml"
    path.write_text(yaml.safe_dump(tool.world_doc(), sort_keys=False))
    return tool, load_world(path)


def _rendered_means(tool, world, light):
    """Mean colours of each ring and well (ground-truth masks) from a few fresh poses."""
    from sim.config import SimConfig

    out = []
    with Simulation(world, seed=0, noise="none", config=SimConfig(light_direction=light)) as sim:
        targets = [(rb.colour, rb.body, rb.centre, rb.normal) for rb in sim.scene.rings]
        targets += [(wb.colour, wb.body, (wb.x, wb.y, 0.2), (-1.0, 0.0)) for wb in sim.scene.wells]
        for colour, body, c, n in targets:
            x, y = c[0] + 1.1 * n[0] + 0.3 * n[1], c[1] + 1.1 * n[1] - 0.3 * n[0]
            place(sim, x, y, math.atan2(c[1] - y, c[0] - x))
            rgb, seg, _ = tool.render_with_mask(sim)
            mask = seg == body
            assert mask.sum() > 50
            out.append((colour, rgb[mask].astype(float).mean(axis=0)))
    return out


def test_rendered_rings_and_wells_get_their_colours(colour_world):
    tool, world = colour_world
    clf = ColourClassifier.from_samples()
    # a light direction not among the training samples' (the tool's seed-0 draws)
    for colour, mean in _rendered_means(tool, world, (-0.5, -0.6, 0.6)):
        assert clf.classify(mean)[0] == colour
