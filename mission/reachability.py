"""Can the robot reach every object its story may need? Judged from a world's ground truth.

For each object the story may need, the candidate poses the robot itself would try
(``story.goals``, the same functions and clearances as the mission's own):

- a face (each woman's and gargamel's): ``face_candidates``: in front of it, within hearing
  (``HEARING``), the tracked approach pose first;
- a ring: ``ring_candidates``: the pick pose, right side to the wall, within the arm's reach;
- a well: ``well_candidates``: the toss pose beside it.

Each is judged on the costmap the robot will use (``behaviours.services.RobotServices.costmap``
with its ``ServiceParams.inflation``: the static map's walls inflated by the robot radius, the
wells marked as the robot marks each well it detects). A pose is reachable when its cell is
traversable (cost below ``INSCRIBED``, as the planners ask) and in the connected component of the
traversable space that holds the robot's start (4-connected: the grid planner's 8-connected
moves never cut a corner, so both give the same components). An object with no reachable pose
is named by name and place with the cause: none of its poses has the clearance the step needs,
or they are all cut off from the start, and then the narrowest point of the widest way there.

This is a tool on the world file (``mission world check``, ``mission world validate``, the
world generator through the ``accept`` hook of ``sim.generator``): it reads ground truth (where the
objects really are), never the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from scipy import ndimage

from behaviours.services import RobotServices, ServiceParams
from story import goals
from navigation.costmap import INSCRIBED, NO_INFORMATION
from perception.rings import right_side_heading
from perception.walls import approach_pose
from robot_api.platform import ROBOT_RADIUS
from sim.scene import RING_STANDOFF

#: the radius (m) the robot marks a detected well with (``behaviours.sense``)
WELL_MARK_RADIUS = 0.13
#: the distance (m) of a face's tracked approach pose (``perception.faces.FaceParams.approach_distance``)
FACE_APPROACH_DISTANCE = 0.5

FACE_STEP = "pose in front"
RING_STEP = "pick pose"
WELL_STEP = "toss pose"


class GroundTruthServices(RobotServices):
    """The robot's services as ``story.goals`` sees them (``grid``, ``costmap()``,
    ``clearance()``, ``static_distance()``, ``planner()``), built from the static map alone with
    the wells marked where they really stand: the same code as the robot's, without a robot,
    a localization or a perception pipeline."""

    def __init__(self, grid, wells=(), params: ServiceParams | None = None):  # noqa: D107 (no super().__init__: no robot)
        self.robot = None
        self.robot_params = None
        self.params = params or ServiceParams()
        self.grid = grid
        self.obstacles = SimpleNamespace(marked=np.zeros(grid.shape, dtype=bool))  # no scans
        self.wells = np.zeros(grid.shape, dtype=bool)
        self._dirty = False
        self._costmap = None
        self._costmap_time = -math.inf
        self.costmap_version = 0
        self._planners = {}
        self._static_dist = None
        for x, y, r in wells:
            self.mark_disc(x, y, r)


@dataclass(frozen=True)
class ObjectReach:
    """One object the story may need, and the poses the robot can do its step from.

    Attributes:
        key: the world file's key (``people[0]``, ``rings[2]``, ``cylinders[1]``).
        kind: ``face``, ``ring`` or ``well``.
        label: how it is named (``ana's face``, ``the green ring``, ``the red well``).
        at: the world file's ``at`` (x, y).
        where: where it really stands (a face's or ring's point on its wall; a well's centre).
        candidates: the candidate poses the robot would try (``story.goals``), best first.
        reachable: those of them reachable from the start, in the same order.
        reason: None when reachable, else why not (``no reachable pose in front (...)``).
    """

    key: str
    kind: str
    label: str
    at: tuple[float, float]
    where: tuple[float, float]
    candidates: tuple[tuple[float, float, float], ...]
    reachable: tuple[tuple[float, float, float], ...]
    reason: str | None

    @property
    def ok(self) -> bool:
        return self.reason is None

    @property
    def message(self) -> str:
        """``ana's face at (-0.30, 0.40): no reachable pose in front (...)`` (or ``...: reachable``)."""
        return f"{self.label} at ({self.at[0]:.2f}, {self.at[1]:.2f}): {self.reason or 'reachable'}"

    def to_dict(self) -> dict:
        def poses(ps):
            return [[round(p[0], 3), round(p[1], 3), round(p[2], 3)] for p in ps]

        return {"key": self.key, "kind": self.kind, "label": self.label,
                "at": [self.at[0], self.at[1]], "where": [round(self.where[0], 3), round(self.where[1], 3)],
                "candidates": len(self.candidates), "reachable": poses(self.reachable),
                "ok": self.ok, "reason": self.reason, "message": None if self.ok else self.message}


@dataclass(frozen=True)
class Reachability:
    """Every object the story may need, with its reachable poses (see the module docstring).

    Attributes:
        start: the robot's start (x, y, yaw).
        start_ok: the start is on a traversable cell (else nothing is reachable).
        objects: one :class:`ObjectReach` per face, ring and well, in the world file's order.
    """

    start: tuple[float, float, float]
    start_ok: bool
    objects: tuple[ObjectReach, ...] = field(default_factory=tuple)

    def unreachable(self) -> dict[str, str]:
        """``{key: message}`` of the objects with no reachable pose (``sim.solvability.check_story``'s
        ``unreachable``)."""
        return {o.key: o.message for o in self.objects if not o.ok}

    def to_dict(self) -> dict:
        return {"start": [self.start[0], self.start[1], self.start[2]], "start_ok": self.start_ok,
                "robot_radius": ROBOT_RADIUS, "objects": [o.to_dict() for o in self.objects]}

    def summary(self) -> str:
        bad = [o for o in self.objects if not o.ok]
        if not bad:
            return (f"reachable: all {len(self.objects)} faces, rings and wells from the start "
                    f"({self.start[0]:.2f}, {self.start[1]:.2f})")
        return "\n".join([f"unreachable ({len(bad)} of {len(self.objects)} objects):"]
                         + [f"  {o.message}" for o in bad])


def world_services(world, params: ServiceParams | None = None) -> GroundTruthServices:
    """The robot's services on ``world``'s static map with its wells marked."""
    return GroundTruthServices(world.grid, [(c.at[0], c.at[1], max(WELL_MARK_RADIUS, c.radius))
                                            for c in world.cylinders], params)


def check_reachability(world, *, params: ServiceParams | None = None) -> Reachability:
    """Which of the poses the robot would try for each face, ring and well of ``world`` (a
    :class:`sim.world.World`) it can reach from its start (``world.start``)."""
    services = world_services(world, params)
    cm = services.costmap()
    g = cm.grid
    trav = cm.cost < INSCRIBED
    labels, _ = ndimage.label(trav)
    start = tuple(float(v) for v in world.start)
    sr, sc = g.world_to_cell(start[0], start[1])
    start_label = int(labels[sr, sc]) if g.in_bounds(sr, sc) else 0
    ctx = _Context(services, cm, labels, start_label, start)

    out: list[ObjectReach] = []
    for i, p in enumerate(world.people):
        m = world.wall_mount(p.at)
        face = SimpleNamespace(position=(m.x, m.y, p.height), approach=approach_pose(
            (m.x, m.y), (m.nx, m.ny), distance=FACE_APPROACH_DISTANCE))
        cands = goals.face_candidates(face, services, start)
        out.append(ctx.judge(f"people[{i}]", "face", f"{p.name}'s face", p.at, (m.x, m.y), cands, FACE_STEP,
                             ROBOT_RADIUS + goals.FACE_MARGIN))
    ring_margin = _ring_margin()
    for i, r in enumerate(world.rings):
        m = world.wall_mount(r.at)
        n = (m.nx, m.ny)
        centre = (m.x + RING_STANDOFF * n[0], m.y + RING_STANDOFF * n[1], r.height)
        yaw = right_side_heading(n)
        approach = (centre[0], centre[1], yaw)  # only its heading is read: the wall's side
        cands = goals.ring_candidates(centre, services, start, approach=approach)
        out.append(ctx.judge(f"rings[{i}]", "ring", f"the {r.colour} ring", r.at, centre[:2], cands, RING_STEP,
                             ROBOT_RADIUS + ring_margin))
    for i, c in enumerate(world.cylinders):
        cands = goals.well_candidates(c.at, services, start)
        out.append(ctx.judge(f"cylinders[{i}]", "well", f"the {c.colour} well", c.at, c.at, cands, WELL_STEP,
                             ROBOT_RADIUS + 0.03))
    return Reachability(start=start, start_ok=start_label > 0, objects=tuple(out))


def story_reachable(world) -> str | None:
    """The generator's ``accept`` hook: None when the story, with the unreachable objects taken
    out, still has a solution; else why not (``mission world check``'s reason)."""
    from sim.solvability import check_story

    story = check_story(world, unreachable=check_reachability(world).unreachable())
    return None if story.solvable else f"unreachable: {story.reason}"


def _ring_margin() -> float:
    from perception.rings import RingParams

    return RingParams().clearance_margin / 2  # ring_candidates' smaller margin, its last resort


@dataclass
class _Context:
    services: GroundTruthServices
    cm: object
    labels: np.ndarray
    start_label: int
    start: tuple[float, float, float]

    def reachable(self, poses) -> list:
        g = self.cm.grid
        out = []
        for p in poses:
            r, c = g.world_to_cell(p[0], p[1])
            if self.start_label and g.in_bounds(r, c) and self.labels[r, c] == self.start_label:
                out.append(tuple(float(v) for v in p))
        return out

    def judge(self, key, kind, label, at, where, cands, step: str, clearance: float) -> ObjectReach:
        cands = [tuple(float(v) for v in p) for p in cands]
        ok = self.reachable(cands)
        reason = None if ok else f"no reachable {step} ({self.why(cands, step, clearance)})"
        return ObjectReach(key=key, kind=kind, label=label, at=(float(at[0]), float(at[1])),
                           where=(float(where[0]), float(where[1])), candidates=tuple(cands), reachable=tuple(ok),
                           reason=reason)

    def why(self, cands, step: str, clearance: float) -> str:
        if not self.start_label:
            return (f"the robot's start ({self.start[0]:.2f}, {self.start[1]:.2f}) is within the robot radius "
                    f"{ROBOT_RADIUS:.2f} m of a wall")
        g = self.cm.grid
        cells = []
        for p in cands:
            r, c = g.world_to_cell(p[0], p[1])
            if g.in_bounds(r, c) and self.cm.cost[r, c] < INSCRIBED:
                cells.append((r, c))
        if not cells:
            return f"no {step} has the clearance the robot needs, {clearance:.2f} m from every wall and well"
        width = widest_way(self.cm, (self.start[0], self.start[1]), cells)
        n = len(cands)
        cut = f"its {n} candidate pose{'s' if n != 1 else ''} {'are' if n != 1 else 'is'} cut off from the start"
        if width is None or width <= g.resolution:
            return f"{cut}: closed off"
        return f"{cut}: the widest way there narrows to {width:.2f} m < robot {2 * ROBOT_RADIUS:.2f} m"


def widest_way(cm, start_xy, goal_cells) -> float | None:
    """The width (m, about twice the clearance at its narrowest point) of the widest way from
    ``start_xy`` to any of ``goal_cells`` through the known cells of ``cm`` (the largest clearance
    ``t`` for which they are connected in the cells at least ``t`` from every obstacle); None when
    none is connected at all."""
    g = cm.grid
    known = cm.cost != NO_INFORMATION
    dist = np.where(known, cm.distance, 0.0)
    sr, sc = g.world_to_cell(start_xy[0], start_xy[1])
    levels = np.unique(dist[(dist > 0) & (dist <= dist[sr, sc])])
    rows = np.array([c[0] for c in goal_cells])
    cols = np.array([c[1] for c in goal_cells])

    def connected(t: float) -> bool:
        lab, _ = ndimage.label(dist >= t)
        return lab[sr, sc] > 0 and bool(np.any(lab[rows, cols] == lab[sr, sc]))

    lo, hi = 0, len(levels) - 1
    if hi < 0 or not connected(levels[0]):
        return None
    while lo < hi:  # the largest level still connected
        mid = (lo + hi + 1) // 2
        if connected(levels[mid]):
            lo = mid
        else:
            hi = mid - 1
    return float(2 * levels[lo])
