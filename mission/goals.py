"""Where the robot should stand: candidate poses for each kind of goal, best first.

A goal that cannot be computed or reached must not end a target: every function here returns a
list of candidates (possibly empty), ordered by preference, each checked against the current
costmap (static walls, detected wells and laser marks). ``behaviours.motion.Approach`` plans to
the first candidate it can reach and says which one it took.

- faces: ``face_candidates``: in front of the face along its wall normal (the tracked approach
  pose first), at other distances and angles within hearing (1 m, 50 degrees off the normal);
- wells: ``well_candidates``: beside the well, right side to it, all around;
- rings: ``ring_candidates``: the pick pose (right side to the wall, level with the ring along the
  wall) at the distances within the arm's reach, nearest the nominal first, and with a smaller
  clearance margin last;
- viewing: ``view_candidates``: in front of an object, facing it, at viewing distances and angles.

The wall normal of an object comes from its tracked approach pose where it has one, else from
the static map (``perception.walls.wall_normal``, toward the robot).
"""

from __future__ import annotations

import math

import numpy as np

from behaviours.arm import TIP_REACH, ArmParams
from perception.rings import RingParams, right_side_heading
from perception.walls import wall_normal
from robot_api.geometry import wrap_angle
from robot_api.platform import ROBOT_RADIUS

FACE_MARGIN = 0.03  # m of clearance beyond the robot radius in front of a face
VIEW_MARGIN = 0.08
WELL_RADIUS = 0.12  # m, the wells' radius (MISSION.md: about 0.12 m)
WELL_STANDOFFS = (0.36, 0.34, 0.38)  # m, well centre to base centre (the tine reaches 0.14 to 0.39 m right)
WELL_MARGIN_STATIC = 0.05  # m beyond the robot radius to the static walls beside a well
#: (distance m, angle off the normal rad) in front of a face, within hearing (1 m, 50 degrees)
FACE_OFFSETS = ((0.5, 0.0), (0.6, 0.0), (0.45, 0.0), (0.7, 0.0), (0.55, math.radians(15)), (0.55, -math.radians(15)),
                (0.55, math.radians(30)), (0.55, -math.radians(30)), (0.8, 0.0), (0.7, math.radians(25)),
                (0.7, -math.radians(25)), (0.6, math.radians(40)), (0.6, -math.radians(40)), (0.4, 0.0))
VIEW_DISTANCES = (1.0, 0.8, 1.3)  # m in front of a sighting to look at it from
VIEW_ANGLES = (0.0, math.radians(20), -math.radians(20), math.radians(40), -math.radians(40))


def object_normal(obj, grid, toward) -> tuple[float, float] | None:
    """Unit normal (map frame) of the wall an object hangs on, pointing into the room on the
    side of ``toward`` (x, y): from its tracked approach pose, else from the static map."""
    ox, oy = float(obj.position[0]), float(obj.position[1])
    ap = getattr(obj, "approach", None)
    if ap is not None:
        v = (ap[0] - ox, ap[1] - oy)
        n = math.hypot(*v)
        if n > 1e-6:
            return (v[0] / n, v[1] / n)
    est = wall_normal(grid, ox, oy, (float(toward[0]), float(toward[1])))
    if est is not None:
        return est.normal
    v = (toward[0] - ox, toward[1] - oy)  # no wall found: face it from where the robot is
    n = math.hypot(*v)
    return (v[0] / n, v[1] / n) if n > 1e-6 else None


def _rotate(v, a):
    c, s = math.cos(a), math.sin(a)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def _facing(ox, oy, d, direction):
    x, y = ox + d * direction[0], oy + d * direction[1]
    return (x, y, math.atan2(oy - y, ox - x))


def _dedupe(poses, tol: float = 0.03) -> list:
    out: list = []
    for p in poses:
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) > tol or abs(wrap_angle(p[2] - q[2])) > 0.05
               for q in out):
            out.append(p)
    return out


def in_front_candidates(obj, services, pose, offsets, margin: float) -> list[tuple[float, float, float]]:
    """Poses facing ``obj`` at ``offsets`` ((distance, angle off its normal), ...), each with
    ``ROBOT_RADIUS + margin`` of clearance on the current costmap."""
    n = object_normal(obj, services.grid, pose[:2] if pose is not None else obj.position[:2])
    if n is None:
        return []
    ox, oy = float(obj.position[0]), float(obj.position[1])
    out = []
    for d, a in offsets:
        cand = _facing(ox, oy, d, _rotate(n, a))
        if services.clearance(cand[0], cand[1]) >= ROBOT_RADIUS + margin:
            out.append(cand)
    return out


def face_candidates(face, services, pose) -> list[tuple[float, float, float]]:
    """Where to stand to talk to a face: its tracked approach pose first (where clear), then in
    front of it at other distances and angles within hearing."""
    first = []
    ap = getattr(face, "approach", None)
    if ap is not None:  # first even where blocked: the planner says why, and the next one is taken
        first.append(tuple(float(v) for v in ap))
    return _dedupe(first + in_front_candidates(face, services, pose, FACE_OFFSETS, FACE_MARGIN))


def view_candidates(obj, services, pose, distances=VIEW_DISTANCES) -> list[tuple[float, float, float]]:
    """Where to look at an object from: in front of it, facing it, at ``distances`` along its
    normal, then at angles off it."""
    offsets = [(d, 0.0) for d in distances] + [(distances[0], a) for a in VIEW_ANGLES[1:]]
    return _dedupe(in_front_candidates(obj, services, pose, offsets, VIEW_MARGIN))


def well_candidates(well_xy, services, pose) -> list[tuple[float, float, float]]:
    """Poses beside a well for the coin toss: base centre one of ``WELL_STANDOFFS`` from the
    well's centre, right side toward it, all around it (from the robot's side first); each clear
    of the costmap's obstacles other than the well (the costmap holds the well itself) and of the
    static walls by ``WELL_MARGIN_STATIC``."""
    wx, wy = float(well_xy[0]), float(well_xy[1])
    base = math.atan2(pose[1] - wy, pose[0] - wx) if pose is not None else 0.0
    static = services.static_distance()
    g = services.grid
    out = []
    for standoff in WELL_STANDOFFS:
        for k in range(16):
            a = base + (k + 1) // 2 * (1 if k % 2 else -1) * math.pi / 8
            x, y = wx + standoff * math.cos(a), wy + standoff * math.sin(a)
            r, c = g.world_to_cell(x, y)
            if not g.in_bounds(r, c):
                continue
            if services.clearance(x, y) >= ROBOT_RADIUS + 0.03 and static[r, c] >= ROBOT_RADIUS + WELL_MARGIN_STATIC:
                out.append((x, y, wrap_angle(a + math.pi + math.pi / 2)))  # right side to the well
    return out


def ring_candidates(ring_xyz, services, pose, *, approach=None, params: RingParams | None = None,
                    along: float = 0.0) -> list[tuple[float, float, float]]:
    """Pick poses for a ring at ``ring_xyz``: right side to the wall, level with the ring along
    the wall (shifted ``along`` m along it, for a search after a miss), at the distances from
    the wall within the arm's reach (nominal first), on the current costmap with the detector's
    clearance margin, then with half of it. ``approach``: the tracked pick pose, whose heading
    gives the wall's side. ``params``: default the ring detector's (the robot's
    ``perception.rings`` where the services carry a parameter set)."""
    p = params or _robot_param(services, "perception.rings", RingParams)
    x, y = float(ring_xyz[0]), float(ring_xyz[1])
    toward = pose[:2] if pose is not None else (x, y)
    n = None
    if approach is not None:
        # the tracked pick pose's heading: right vector (sin, -cos) = -normal
        n = (-math.sin(approach[2]), math.cos(approach[2]))
    else:
        est = wall_normal(services.grid, x, y, (float(toward[0]), float(toward[1])), params=p.wall)
        if est is not None:
            n = est.normal
    if n is None:
        return []
    d_wall = _surface_distance(services, x, y, (-n[0], -n[1]))
    if d_wall is None:
        d_wall = 0.08  # rings hang about 8 cm out from the wall
    yaw = right_side_heading(n)
    t = (-n[1], n[0])  # along the wall
    cx, cy = x + along * t[0], y + along * t[1]
    dists = [p.pick_distance] + sorted(np.arange(p.pick_range[0], p.pick_range[1] + 1e-9, 0.02).tolist(),
                                       key=lambda d: abs(d - p.pick_distance))
    # only where the tine reaches through the ring: base centre to ring within the arm's reach
    lo, hi = pick_reach(services)
    dists = [d for d in dists if lo <= d - d_wall <= hi]
    out = []
    for margin in (p.clearance_margin, p.clearance_margin / 2):
        for d in dists:
            ax, ay = cx + n[0] * (d - d_wall), cy + n[1] * (d - d_wall)
            if services.clearance(ax, ay) >= p.robot_radius + margin:
                out.append((float(ax), float(ay), float(yaw)))
    return _dedupe(out, tol=0.01)


def pick_reach(services) -> tuple[float, float]:
    """Distances (m) from the base centre to a ring's centre at which the tine, reaching out to
    the right, passes through the ring and ``ArmParams.ring_past`` beyond it (PickRing's rule):
    from the arm's own limits where the robot tells them."""
    arm = _robot_param(services, "behaviours.arm", ArmParams)
    ext_lo, ext_hi = 0.0, 0.25
    robot = getattr(services, "robot", None)
    if robot is not None and hasattr(robot, "arm"):
        ext_lo, ext_hi = robot.arm.limits()["arm_extend"]
    return (TIP_REACH + ext_lo + 0.05, TIP_REACH + ext_hi - arm.ring_past / 2)


def _robot_param(services, path: str, default):
    """The part ``path`` of the robot's parameter set the services carry, else ``default()``."""
    robot_params = getattr(services, "robot_params", None)
    return default() if robot_params is None else robot_params.get(path)


def _surface_distance(services, x, y, direction, max_distance: float = 0.5, step: float = 0.005):
    """Distance (m) from (x, y) along ``direction`` to the first occupied cell of the static map."""
    g = services.grid
    occ = g.occupied
    for i in range(1, int(max_distance / step) + 1):
        r, c = g.world_to_cell(x + i * step * direction[0], y + i * step * direction[1])
        if not g.in_bounds(r, c) or occ[r, c]:
            return i * step
    return None
