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

Each list ends with the poses from visibility (``visible_poses``): any free pose within the
step's range (``Reach``: hearing for a face, the detectors' range for a look), with line of sight
to the object on the static map, within the angle off its normal the step allows (any angle where
the normal is unknown), in the robot's connected free space, ranked by how far off the nominal
distance and how oblique they are: farther out and more oblique poses are the fallbacks. A list is
empty only where no free pose sees the object at all (next-best-view planners score candidate
views the same way).

The wall normal of an object comes from its tracked approach pose where it has one, else from
the static map (``perception.walls.wall_normal``, toward the robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from behaviours.arm import TIP_REACH, ArmParams
from navigation.costmap import NO_INFORMATION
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
#: m in front of a sighting to look at it from, head-on, before the oblique views: the nearest,
#: 0.6 m (the detectors' near limit), comes before 40 degrees off (on the --hard seed 412 arena
#: a face on a post 0.8 m from a wall was named from 0.6 m in front, 0.95, and "unknown" from
#: 1.0 m at 40 degrees, 0.71-0.77, where the closer look went)
VIEW_DISTANCES = (1.0, 0.8, 1.3, 0.6)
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


@dataclass(frozen=True)
class Reach:
    """What a step needs of the pose it is done from (``visible_poses``).

    Attributes:
        near, far: distances (m) from the object's centre to the base centre.
        nominal: the distance preferred; the ranking's cost grows with the distance from it.
        max_angle: the largest angle (rad) between the object's normal and the direction to the pose.
        margin: clearance (m) beyond the robot radius on the current costmap.
        oblique_weight: cost of the whole ``max_angle`` against one metre off ``nominal``.
        limit: at most this many poses (the best, at least ``spacing`` m apart).
        spacing: m between two poses kept (one pose per place; the planner tries them in order).
    """

    near: float
    far: float
    nominal: float
    max_angle: float
    margin: float
    oblique_weight: float = 1.0
    limit: int = 24
    spacing: float = 0.1


#: A face is talked to from within hearing: a person hears within 1 m and 50 degrees of her
#: face's normal (MISSION.md: "within about 1 m, facing them"), with a margin for the normal's error.
HEARING = Reach(near=0.35, far=0.85, nominal=0.5, max_angle=math.radians(40), margin=FACE_MARGIN)
#: An object is looked at from where the detectors confirm it: 0.6 to 2.2 m, up to 55 degrees off.
VIEWING = Reach(near=0.6, far=2.2, nominal=1.0, max_angle=math.radians(55), margin=VIEW_MARGIN)


def line_of_sight(grid, x0, y0, x1, y1, *, skip_end: float = 0.15) -> np.ndarray:
    """For each segment from ``(x0[i], y0[i])`` to ``(x1, y1)`` (map frame, m): True when no
    occupied or unknown cell of ``grid`` lies on it, but for its last ``skip_end`` m (the wall or
    pillar the object is on). Vectorised over the starts."""
    x0, y0 = np.atleast_1d(np.asarray(x0, dtype=float)), np.atleast_1d(np.asarray(y0, dtype=float))
    dx, dy = x1 - x0, y1 - y0
    length = np.hypot(dx, dy)
    step = grid.resolution / 2
    n = int(np.ceil(max(float(length.max(initial=0.0)) / step, 1.0)))
    t = np.arange(n + 1)[None, :] * step  # m along each segment
    usable = t <= (length - skip_end)[:, None]
    frac = np.divide(t, length[:, None], out=np.zeros_like(t * length[:, None]), where=length[:, None] > 0)
    px, py = x0[:, None] + frac * dx[:, None], y0[:, None] + frac * dy[:, None]
    blocked = ~grid.mask_at(grid.free, px, py)  # off the grid blocks too
    return ~np.any(blocked & usable, axis=1)


def visible_poses(target_xy, normal, services, pose, reach: Reach) -> list[tuple[float, float, float]]:
    """Poses from which a step can be done on an object at ``target_xy`` (map frame, m) whose
    surface faces ``normal`` (unit, or None where unknown): base centre ``reach.near`` to
    ``reach.far`` from it, within ``reach.max_angle`` of the normal (all around without one),
    clear by ``ROBOT_RADIUS + reach.margin`` on the current costmap, in the free space connected
    to the robot's ``pose`` (where given), with line of sight to the object on the static map;
    each facing the object. Best first: cost ``|d - nominal| + oblique_weight * angle / max_angle``,
    then at most ``reach.limit`` of them, ``reach.spacing`` apart."""
    tx, ty = float(target_xy[0]), float(target_xy[1])
    cm = services.costmap()
    g = cm.grid
    res = g.resolution
    dists = np.arange(reach.near, reach.far + 1e-9, res)
    if normal is not None:
        base = math.atan2(normal[1], normal[0])
        offs = np.arange(-reach.max_angle, reach.max_angle + 1e-9, math.radians(5.0))
    else:
        base = 0.0
        offs = np.arange(-math.pi, math.pi, math.radians(10.0))
    D, A = np.meshgrid(dists, offs, indexing="ij")
    D, A = D.ravel(), A.ravel()
    xs, ys = tx + D * np.cos(base + A), ty + D * np.sin(base + A)
    r, c = g.world_to_cell(xs, ys)
    ok = g.in_bounds(r, c)
    rr, cc = np.where(ok, r, 0), np.where(ok, c, 0)
    need = ROBOT_RADIUS + reach.margin
    ok &= (cm.distance[rr, cc] >= need) & (cm.cost[rr, cc] != NO_INFORMATION)
    if pose is not None and ok.any():
        space = (cm.distance >= ROBOT_RADIUS) & (cm.cost != NO_INFORMATION)
        pr, pc = g.world_to_cell(float(pose[0]), float(pose[1]))
        if g.in_bounds(pr, pc) and space[pr, pc]:
            labels, _ = ndimage.label(space)
            ok &= labels[rr, cc] == labels[pr, pc]
    if not ok.any():
        return []
    idx = np.nonzero(ok)[0]
    idx = idx[line_of_sight(g, xs[idx], ys[idx], tx, ty)]
    if len(idx) == 0:
        return []
    angle_cost = np.abs(A[idx]) / reach.max_angle if normal is not None else 0.0
    cost = np.abs(D[idx] - reach.nominal) + reach.oblique_weight * angle_cost
    out: list[tuple[float, float, float]] = []
    for i in idx[np.argsort(cost, kind="stable")]:
        x, y = float(xs[i]), float(ys[i])
        if all(math.hypot(x - q[0], y - q[1]) >= reach.spacing for q in out):
            out.append((x, y, math.atan2(ty - y, tx - x)))
            if len(out) >= reach.limit:
                break
    return out


def _visible(obj, services, pose, reach: Reach, *, all_round: bool = True) -> list[tuple[float, float, float]]:
    """``visible_poses`` about the object's normal; where none is found there, about the static
    map's wall normal toward the robot, then (``all_round``: a look, not a conversation: a person
    hears only from in front) all around: a sighting seen once can carry a normal that points
    into its wall (a face on the depot's wall, its approach 0.5 m behind it, was set aside three
    times with "no goal (no candidate pose with clearance)")."""
    toward = pose[:2] if pose is not None else obj.position[:2]
    n = object_normal(obj, services.grid, toward)
    out = visible_poses(obj.position[:2], n, services, pose, reach)
    if out or n is None:
        return out
    est = wall_normal(services.grid, float(obj.position[0]), float(obj.position[1]), (float(toward[0]), float(toward[1])))
    if est is not None and float(np.dot(est.normal, n)) < math.cos(reach.max_angle):
        out = visible_poses(obj.position[:2], est.normal, services, pose, reach)
    if out or not all_round:
        return out
    return visible_poses(obj.position[:2], None, services, pose, reach)


def face_candidates(face, services, pose) -> list[tuple[float, float, float]]:
    """Where to stand to talk to a face: its tracked approach pose first (where clear), then in
    front of it at other distances and angles within hearing, then any pose within hearing that
    sees it (``visible_poses`` with ``HEARING``)."""
    first = []
    ap = getattr(face, "approach", None)
    if ap is not None:  # first even where blocked: the planner says why, and the next one is taken
        first.append(tuple(float(v) for v in ap))
    return _dedupe(first + in_front_candidates(face, services, pose, FACE_OFFSETS, FACE_MARGIN)
                   + _visible(face, services, pose, HEARING, all_round=False))


def view_candidates(obj, services, pose, distances=VIEW_DISTANCES) -> list[tuple[float, float, float]]:
    """Where to look at an object from: in front of it, facing it, at ``distances`` along its
    normal, then at angles off it; then any pose in the detectors' range that sees it
    (``visible_poses`` with ``VIEWING``, out to the farthest of ``distances`` at least)."""
    offsets = [(d, 0.0) for d in distances] + [(distances[0], a) for a in VIEW_ANGLES[1:]]
    reach = VIEWING if max(distances) <= VIEWING.far else Reach(
        near=VIEWING.near, far=max(distances), nominal=VIEWING.nominal, max_angle=VIEWING.max_angle, margin=VIEWING.margin)
    return _dedupe(in_front_candidates(obj, services, pose, offsets, VIEW_MARGIN) + _visible(obj, services, pose, reach))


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
    g = services.grid
    r, c = g.world_to_cell(x, y)
    if g.in_bounds(r, c):
        # the surface the ring hangs by is its nearest: a ray along the normal from a ring at a
        # post's edge misses the post (turtlebot3_world's hollow pillars: 0.27 m to their far
        # side instead of 0.08, and no pick pose within the arm's reach)
        near = max(0.0, float(services.static_distance()[r, c]) - g.resolution / 2)
        if d_wall is None or near < d_wall - g.resolution:
            d_wall = near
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
