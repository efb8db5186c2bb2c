"""JSON schemas of the recording's channels.

Where Foxglove has a well-known schema for what a channel carries, the channel uses it under its
Foxglove name (``foxglove.PoseInFrame``, ``foxglove.Grid``, ``foxglove.Log``,
``foxglove.SceneUpdate``, ``foxglove.FrameTransform``), written here from the field lists of
Foxglove's schema reference, so that Foxglove's 3D panel (the grid, poses, frames, objects) and Log
panel show the recording without any set-up. The laser's ``/scan`` is a ROS 2
``sensor_msgs/msg/LaserScan`` in CDR (``ROS2MSG``): Foxglove draws a ROS scan's ranges within its
range_min and range_max only, so a beam with no return (+inf) or too close (-inf) is no point,
whereas a ``foxglove.LaserScan`` (JSON: no infinities) has every finite range drawn. The other
channels carry our own records (the tree, blackboard writes, commands, ``/scan/exact``).
"""

from __future__ import annotations

import json


def _obj(props: dict, *, title: str | None = None, required: tuple[str, ...] = ()) -> dict:
    out = {"type": "object", "properties": props}
    if title:
        out["title"] = title
    if required:
        out["required"] = list(required)
    return out


NUMBER = {"type": "number"}
INTEGER = {"type": "integer"}
STRING = {"type": "string"}
BOOLEAN = {"type": "boolean"}
TIME = _obj({"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
            title="time")
DURATION = _obj({"sec": INTEGER, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}, title="duration")
VECTOR2 = _obj({"x": NUMBER, "y": NUMBER}, title="foxglove.Vector2")
VECTOR3 = _obj({"x": NUMBER, "y": NUMBER, "z": NUMBER}, title="foxglove.Vector3")
QUATERNION = _obj({"x": NUMBER, "y": NUMBER, "z": NUMBER, "w": NUMBER}, title="foxglove.Quaternion")
POSE = _obj({"position": VECTOR3, "orientation": QUATERNION}, title="foxglove.Pose")
COLOR = _obj({"r": NUMBER, "g": NUMBER, "b": NUMBER, "a": NUMBER}, title="foxglove.Color")


def _enum(title: str, names: tuple[str, ...]) -> dict:
    return {"title": title, "oneOf": [{"title": n, "const": i} for i, n in enumerate(names)]}


LOG_LEVEL = _enum("foxglove.LogLevel", ("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"))
NUMERIC_TYPE = _enum("foxglove.NumericType", ("UNKNOWN", "UINT8", "INT8", "UINT16", "INT16", "UINT32", "INT32",
                                              "FLOAT32", "FLOAT64"))

FOXGLOVE: dict[str, dict] = {
    "foxglove.FrameTransform": _obj({"timestamp": TIME, "parent_frame_id": STRING, "child_frame_id": STRING,
                                     "translation": VECTOR3, "rotation": QUATERNION}, title="foxglove.FrameTransform"),
    "foxglove.PoseInFrame": _obj({"timestamp": TIME, "frame_id": STRING, "pose": POSE}, title="foxglove.PoseInFrame"),
    "foxglove.Log": _obj({"timestamp": TIME, "level": LOG_LEVEL, "message": STRING, "name": STRING, "file": STRING,
                          "line": {"type": "integer", "minimum": 0}}, title="foxglove.Log"),
    "foxglove.Grid": _obj({"timestamp": TIME, "frame_id": STRING, "pose": POSE,
                           "column_count": {"type": "integer", "minimum": 0}, "cell_size": VECTOR2,
                           "row_stride": {"type": "integer", "minimum": 0},
                           "cell_stride": {"type": "integer", "minimum": 0},
                           "fields": {"type": "array", "items": _obj({"name": STRING,
                                                                      "offset": {"type": "integer", "minimum": 0},
                                                                      "type": NUMERIC_TYPE})},
                           "data": {"type": "string", "contentEncoding": "base64"}}, title="foxglove.Grid"),
}
POINT3 = _obj({"x": NUMBER, "y": NUMBER, "z": NUMBER}, title="foxglove.Point3")


def _array(items: dict) -> dict:
    return {"type": "array", "items": items}


_PRIMITIVE = {"pose": POSE, "size": VECTOR3, "color": COLOR}
_TEXT = {"pose": POSE, "billboard": BOOLEAN, "font_size": NUMBER, "scale_invariant": BOOLEAN, "color": COLOR,
         "text": STRING}
# every primitive of foxglove.SceneEntity (arrows, cubes, spheres, cylinders, lines, triangles,
# texts, models), as Foxglove's schema reference lists their fields
_ENTITY = _obj({"timestamp": TIME, "frame_id": STRING, "id": STRING, "lifetime": DURATION, "frame_locked": BOOLEAN,
                "metadata": _array(_obj({"key": STRING, "value": STRING}, title="foxglove.KeyValuePair")),
                "arrows": _array(_obj({"pose": POSE, "shaft_length": NUMBER, "shaft_diameter": NUMBER,
                                       "head_length": NUMBER, "head_diameter": NUMBER, "color": COLOR},
                                      title="foxglove.ArrowPrimitive")),
                "cubes": _array(_obj(_PRIMITIVE, title="foxglove.CubePrimitive")),
                "spheres": _array(_obj(_PRIMITIVE, title="foxglove.SpherePrimitive")),
                "cylinders": _array(_obj({**_PRIMITIVE, "bottom_scale": NUMBER, "top_scale": NUMBER},
                                         title="foxglove.CylinderPrimitive")),
                "lines": _array(_obj({"type": _enum("foxglove.LineType", ("LINE_STRIP", "LINE_LOOP", "LINE_LIST")),
                                      "pose": POSE, "thickness": NUMBER, "scale_invariant": BOOLEAN,
                                      "points": _array(POINT3), "color": COLOR, "colors": _array(COLOR),
                                      "indices": _array({"type": "integer", "minimum": 0})},
                                     title="foxglove.LinePrimitive")),
                "triangles": _array(_obj({"pose": POSE, "points": _array(POINT3), "color": COLOR,
                                          "colors": _array(COLOR), "indices": _array({"type": "integer", "minimum": 0})},
                                         title="foxglove.TriangleListPrimitive")),
                "texts": _array(_obj(_TEXT, title="foxglove.TextPrimitive")),
                "models": _array(_obj({"pose": POSE, "scale": VECTOR3, "color": COLOR, "override_color": BOOLEAN,
                                       "url": STRING, "media_type": STRING,
                                       "data": {"type": "string", "contentEncoding": "base64"}},
                                      title="foxglove.ModelPrimitive"))},
               title="foxglove.SceneEntity")
FOXGLOVE["foxglove.SceneUpdate"] = _obj({
    "deletions": {"type": "array", "items": _obj({"timestamp": TIME, "type": _enum("foxglove.SceneEntityDeletionType",
                                                                                    ("MATCHING_ID", "ALL")),
                                                   "id": STRING})},
    "entities": {"type": "array", "items": _ENTITY}}, title="foxglove.SceneUpdate")

_ANY = {}
OURS: dict[str, dict] = {
    "gargamel.TreeStructure": _obj({"nodes": {"type": "array", "items": _obj(
        {"id": INTEGER, "name": STRING, "type": STRING, "parent": {"type": ["integer", "null"]},
         "children": {"type": "array", "items": INTEGER}}, required=("id", "name", "type", "parent", "children"))}},
        title="gargamel.TreeStructure", required=("nodes",)),
    "gargamel.TreeTick": _obj({"tick": INTEGER, "time": NUMBER,
                               "ticked": {"type": "array", "items": {"type": "array"}},
                               "changed": {"type": "array", "items": INTEGER}},
                              title="gargamel.TreeTick", required=("tick", "time", "ticked", "changed")),
    "gargamel.BlackboardWrites": _obj({"tick": INTEGER, "writes": {"type": "array", "items": _obj(
        {"key": STRING, "writer": STRING, "value": _ANY, "same": BOOLEAN}, required=("key", "writer"))}},
        title="gargamel.BlackboardWrites", required=("tick", "writes")),
    "gargamel.Record": _obj({"tick": INTEGER, "time": NUMBER}, title="gargamel.Record", required=("tick", "time")),
}
OURS["gargamel.Scan"] = _obj({"timestamp": TIME, "frame_id": STRING, "pose": POSE, "start_angle": NUMBER,
                              "end_angle": NUMBER, "ranges": {"type": "array", "items": NUMBER},
                              "intensities": {"type": "array", "items": NUMBER}, "tick": INTEGER, "exact": _ANY},
                             title="gargamel.Scan", required=("timestamp", "ranges", "tick", "exact"))
SCHEMAS: dict[str, dict] = {**FOXGLOVE, **OURS}

#: ROS 2 message definitions (``ros2msg``: the type, then each dependency after a line of 80 ``=``),
#: for channels in CDR: ``sensor_msgs/msg/LaserScan`` as ROS 2 Jazzy defines it (comments left out)
ROS2MSG: dict[str, str] = {
    "sensor_msgs/msg/LaserScan": "\n".join([
        "std_msgs/Header header",
        "float32 angle_min", "float32 angle_max", "float32 angle_increment", "float32 time_increment",
        "float32 scan_time", "float32 range_min", "float32 range_max", "float32[] ranges", "float32[] intensities",
        "=" * 80, "MSG: std_msgs/Header",
        "builtin_interfaces/Time stamp", "string frame_id",
        "=" * 80, "MSG: builtin_interfaces/Time",
        "int32 sec", "uint32 nanosec", ""]),
}


def schema_encoding(name: str) -> tuple[str, str]:
    """(schema encoding, message encoding) of a channel whose schema is ``name``."""
    return ("ros2msg", "cdr") if name in ROS2MSG else ("jsonschema", "json")


def schema_bytes(name: str) -> bytes:
    if name in ROS2MSG:
        return ROS2MSG[name].encode()
    return json.dumps(SCHEMAS[name], separators=(",", ":")).encode()


def laser_scan_cdr(*, sec: int, nanosec: int, frame_id: str, angle_min: float, angle_max: float,
                   angle_increment: float, range_min: float, range_max: float, ranges,
                   time_increment: float = 0.0, scan_time: float = 0.0) -> bytes:
    """A ``sensor_msgs/msg/LaserScan`` in CDR (little endian, with its encapsulation header): the
    ranges as float32, +inf and -inf kept (REP 117), no intensities."""
    import struct

    import numpy as np

    name = frame_id.encode() + b"\0"
    out = bytearray(b"\x00\x01\x00\x00")  # CDR_LE
    out += struct.pack("<iII", int(sec), int(nanosec), len(name)) + name
    out += b"\0" * (-(len(out) - 4) % 4)  # (alignment counts from after the header)
    out += struct.pack("<7f", angle_min, angle_max, angle_increment, time_increment, scan_time, range_min, range_max)
    r = np.ascontiguousarray(ranges, dtype="<f4")
    out += struct.pack("<I", r.size) + r.tobytes() + struct.pack("<I", 0)
    return bytes(out)
