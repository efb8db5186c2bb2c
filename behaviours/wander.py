"""Exploration: visit the exploration points in order, looking around at each; resumable."""

from __future__ import annotations

import logging

import math
from dataclasses import replace

import py_trees

from behaviours import events, keys, recovery
from behaviours.connect import Connected
from behaviours.motion import approach, look
import numpy as np

from navigation.exploration import ExplorationParams, coverage_points, replan, seen_mask, tour_time
from robot_api.geometry import wrap_angle
from robot_api.platform import ROBOT_RADIUS

Access = py_trees.common.Access
Status = py_trees.common.Status


#: The second tour (a search for what the first missed, ``story.people.second_pass``): every
#: detector's view capped nearer and more head-on (1.8 m, 50 degrees) than the first tour's
#: (``navigation.exploration.FACE_VIEW``, ``RING_VIEW``, ``WELL_VIEW``: measured, faces found to
#: 2.6 m and 55 degrees, rings to 2.2 m and 65, wells to 2.6 m); more points than the first tour.
SECOND_PASS = ExplorationParams(max_range=1.8, max_incidence=math.radians(50))


class ViewLog:
    """Where the camera took frames: base poses (x, y, yaw) from the pose estimate, logged by
    ``TrackViews``: while the robot stands still and is localized, at most one per ``min_move`` m
    or ``min_turn`` rad (``poses``); and, where the camera streams while moving
    (``moving_frames``, set by ``NextPoint`` from ``services.camera_rate_moving``), while it drives
    without turning fast enough to spoil an RGB-D pair, one per ``drive_spacing`` m (``moving``,
    seen with the drive's narrower field of view). Robot side only: the estimate and the static
    map, never ground truth."""

    def __init__(self, min_move: float = 0.05, min_turn: float = math.radians(3), drive_spacing: float = 0.15):
        self.min_move, self.min_turn, self.drive_spacing = min_move, min_turn, drive_spacing
        self.poses: list[tuple[float, float, float]] = []
        self.moving: list[tuple[float, float, float]] = []
        self.moving_frames = False
        self._last_tick = None

    def note(self, pose, still: bool, steady: bool = False) -> None:
        """``still``: the base stands; ``steady``: it drives without turning fast (a frame
        registers)."""
        if not still:
            if steady and self.moving_frames:
                self.note_frame(pose)
            return
        if self.poses:
            x, y, a = self.poses[-1]
            if math.hypot(pose[0] - x, pose[1] - y) < self.min_move and abs(wrap_angle(pose[2] - a)) < self.min_turn:
                return
        self.poses.append((float(pose[0]), float(pose[1]), float(pose[2])))

    def note_frame(self, pose) -> None:
        """A frame that went through the detectors while the base drove (its pose at the stamp),
        one per ``drive_spacing`` m."""
        if self.moving:
            x, y, _ = self.moving[-1]
            if math.hypot(pose[0] - x, pose[1] - y) < self.drive_spacing:
                return
        self.moving.append((float(pose[0]), float(pose[1]), float(pose[2])))

    def array(self) -> np.ndarray:
        return np.array(self.poses, dtype=float).reshape(-1, 3)

    def moving_array(self) -> np.ndarray:
        return np.array(self.moving, dtype=float).reshape(-1, 3)


class TrackViews(Connected, py_trees.behaviour.Behaviour):
    """Log where the camera took frames (``ViewLog``) from the pairs that really reached the
    detectors (``services.stand_frames`` and ``drive_frames``, written by ``ObjectsFromRgbd``;
    pairs lost to drops, freezes, lag or a turn are not there, so the re-plan does not count on
    them): a standing pose once ``min_frames`` pairs were taken there (a look's dwell takes 4 at
    the camera's 5 Hz; a well is confirmed by 5 sightings: under camera faults a look that got 2
    pairs, both spoiled, had counted as seen and its well was never seen again); and, where the
    camera streams while moving, the poses of the pairs taken driving. Without such services (a
    harness), the pose estimate stands for the frames: standing when it has not moved since the
    last tick, and driving when it turned no more than ``steady_turn``. Always SUCCESS.

    Blackboard:
        POSE [r], LOCALIZED [r]
    """

    def __init__(self, name: str = "Track views", log: ViewLog | None = None, still_move: float = 0.003,
                 still_turn: float = 0.005, steady_turn: float = 0.015, min_frames: int = 3):
        super().__init__(name)
        self.log = log if log is not None else ViewLog()
        self.still_move, self.still_turn, self.steady_turn = still_move, still_turn, steady_turn
        self._prev = None
        self._frames_seen = 0
        self.min_frames = min_frames
        self._stand_seen, self._anchor, self._anchor_n = 0, None, 0
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.POSE, access=Access.READ)
        self.bb.register_key(key=keys.LOCALIZED, access=Access.READ)

    def update(self) -> Status:
        pose = self.bb.get(keys.POSE)
        if pose is None or not self.bb.get(keys.LOCALIZED):
            self._prev = None
            return Status.SUCCESS
        prev, self._prev = self._prev, pose
        frames = getattr(self.services, "drive_frames", None)
        standing = getattr(self.services, "stand_frames", None)
        if frames is None or standing is None:  # a harness without the camera's record: the poses
            if prev is not None:
                turn = abs(wrap_angle(pose[2] - prev[2]))
                still = math.hypot(pose[0] - prev[0], pose[1] - prev[1]) <= self.still_move and turn <= self.still_turn
                self.log.note(pose, still, steady=turn <= self.steady_turn)
            return Status.SUCCESS
        if self.log.moving_frames:
            for f in frames[self._frames_seen:]:
                self.log.note_frame(f)
        self._frames_seen = len(frames)
        for f in standing[self._stand_seen:]:
            a = self._anchor
            if (a is not None and math.hypot(f[0] - a[0], f[1] - a[1]) <= self.log.min_move
                    and abs(wrap_angle(f[2] - a[2])) <= self.log.min_turn):
                self._anchor_n += 1
            else:
                self._anchor, self._anchor_n = f, 1
            if self._anchor_n == self.min_frames:  # a look whose frames reached the detectors
                self.log.note(self._anchor, True)
        self._stand_seen = len(standing)
        return Status.SUCCESS


class NextPoint(Connected, py_trees.behaviour.Behaviour):
    """SUCCESS while an exploration point is left (computing the tour from the static map at the
    first call of each pass: ``params``, then ``SECOND_PASS``, or the robot's
    ``behaviours.exploration`` and ``behaviours.second_pass`` taken at setup); once every point has been visited:
    RUNNING for the tick that sets EXPLORED, then FAILURE.

    At every later call (the next point, or the exploration taken up again after the story had the
    robot elsewhere) the rest of the tour is re-planned from the pose estimate
    (``navigation.exploration.replan``): points whose walls and floor the camera has already seen
    from the poses in ``views`` (``ViewLog``) are dropped, the others look only where they still
    must, and the order starts from where the robot is. Frames while driving are credited in the
    plan only where the robot's camera streams while moving (``services.camera_rate_moving``).
    The tour's expected time (``Tour.extra["expected_time_s"]``) is logged with it, and weighed
    against the time left (``DEADLINE``): a denser second tour that would not fit gives way to the
    first tour's views, and a tour (or its rest, at a re-plan) expected to take longer than the
    time left less ``time_reserve`` puts the points that see least last until the rest fits (``_fit``).

    Blackboard:
        POSE [r], DEADLINE [r], EXPLORE_TOUR [w], EXPLORE_INDEX [r], EXPLORE_PASS [r], EXPLORED [w]
    """

    params_path = "behaviours.exploration"

    def __init__(self, name: str = "Next point?", params: ExplorationParams | None = None,
                 views: ViewLog | None = None):
        super().__init__(name)
        self.use_params(params, ExplorationParams())
        self.second_pass = SECOND_PASS
        self.views = views
        self.drive_credit = False
        self._planned_at = None  # (tour, index) last re-planned
        self._seen = None  # (the tour's targets, seen mask over them, log poses counted)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.POSE, access=Access.READ)
        self.bb.register_key(key=keys.EXPLORE_INDEX, access=Access.READ)
        self.bb.register_key(key=keys.EXPLORE_PASS, access=Access.READ)
        self.bb.register_key(key=keys.DEADLINE, access=Access.READ)
        for k in (keys.EXPLORE_TOUR, keys.EXPLORED):
            self.bb.register_key(key=k, access=Access.WRITE)

    def take_params(self, robot_params) -> None:
        super().take_params(robot_params)
        self.second_pass = robot_params.behaviours.second_pass
        self.drive_credit = getattr(getattr(robot_params, "services", None), "camera_rate_moving", 0.0) > 0.0
        if self.views is not None:
            self.views.moving_frames = self.drive_credit

    def _params(self, second: bool) -> ExplorationParams:
        p = self.second_pass if second else self.params
        return replace(p, drive_credit=p.drive_credit and self.drive_credit)

    def update(self) -> Status:
        tour = self.bb.get(keys.EXPLORE_TOUR)
        second = self.bb.get(keys.EXPLORE_PASS) >= 2
        i = self.bb.get(keys.EXPLORE_INDEX)
        if tour is None:
            pose = self.bb.get(keys.POSE)
            grid = self.robot.static_map()
            tour = coverage_points(grid, (pose[0], pose[1]), self._params(second))
            left, note = self._time_left(), ""
            p = self._params(second)
            if second and left is not None and tour.extra.get("expected_time_s", 0.0) > left - p.time_reserve:
                # the denser second tour would not fit: the first tour's views, if they take less
                plain = coverage_points(grid, (pose[0], pose[1]), self._params(False))
                if plain.extra.get("expected_time_s", 0.0) < tour.extra.get("expected_time_s", 0.0):
                    note = (f" (the denser tour, expected {tour.extra['expected_time_s']:.0f} s, does not fit "
                            f"the {left:.0f} s left: the first tour's views)")
                    tour = plain
            tour, dropped = self._fit(tour, 0, pose, second)
            self.bb.set(keys.EXPLORE_TOUR, tour)
            self._planned_at = (id(tour), i)
            expected = tour.extra.get("expected_time_s")
            events.log(self.bb, self.robot.now(), f"{'second ' if second else ''}exploration tour: {len(tour.points)} points, "
                                                               f"{tour.length:.1f} m, {tour.coverage:.1%} of the walls"
                       + (f", expected {expected:.0f} s" if expected is not None else "")
                       + (f" of the {left:.0f} s left" if left is not None else "") + note
                       + (f"; the {dropped} point(s) that see least go last, to fit the time left" if dropped else ""))
        elif (self.views is not None and i < len(tour.points) and tour.extra.get("targets") is not None
              and self._planned_at != (id(tour), i)):
            tour = self._replan(tour, i, second)
        if i >= len(tour.points):
            if not self.bb.get(keys.EXPLORED):
                # RUNNING for this one tick: the jobs that wait for a fully explored arena get
                # their turn on the next tick before anything falls through to giving up
                self.bb.set(keys.EXPLORED, True)
                events.log(self.bb, self.robot.now(), "arena fully explored")
                self.feedback_message = "all points visited"
                return Status.RUNNING
            self.feedback_message = "all points visited"
            return Status.FAILURE
        self.feedback_message = f"point {i + 1} of {len(tour.points)}"
        return Status.SUCCESS

    def _time_left(self) -> float | None:
        deadline = self.bb.get(keys.DEADLINE)
        return None if deadline is None else float(deadline) - self.robot.now()

    def _fit(self, tour, i: int, pose, second: bool):
        """The tour from ``i`` on weighed against the time left less ``time_reserve``
        (``DEADLINE``): while the expected time (``tour_time`` of the points, the path as straight
        legs from the pose) of the points kept first is more, the point that sees least (fewest
        own targets) goes to the end of the tour: what fits is seen first, the rest if time is
        left (the tour never claims to be done with a point it has not visited). Returns (tour,
        points moved); the tour unchanged without a deadline, when it fits, or when not even one
        point fits."""
        left = self._time_left()
        if left is None:
            return tour, 0
        p = self._params(second)
        rest = list(tour.points[i:])

        def expected(pts) -> float:
            xy = [(pose[0], pose[1])] + [(q.x, q.y) for q in pts]
            legs = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(xy, xy[1:]))
            return tour_time(pts, legs, p)

        kept, moved = list(rest), []
        while kept and expected(kept) > left - p.time_reserve:
            k = min(range(len(kept)), key=lambda j: (kept[j].covers, -j))
            moved.append(kept.pop(k))
        if not moved or not kept:
            return tour, 0
        later = [q for q in rest if any(q is m for m in moved)]  # in the tour's order
        extra = {**tour.extra, "moved_for_time": tour.extra.get("moved_for_time", 0) + len(moved)}
        return replace(tour, points=tuple(tour.points[:i]) + tuple(kept) + tuple(later), extra=extra), len(moved)

    def _replan(self, tour, i: int, second: bool):
        pose = self.bb.get(keys.POSE)
        p = self._params(second)
        grid, targets = self.robot.static_map(), tour.extra["targets"]
        if self._seen is None or self._seen[0] is not targets:  # a new tour: every logged view counts
            self._seen = (targets, np.zeros(len(targets), dtype=bool), 0, 0, np.zeros(len(targets), dtype=np.int64))
        _, mask, done, done_moving, counts = self._seen
        poses, moving = self.views.array(), self.views.moving_array()
        seen_mask(grid, targets, poses[done:], p, mask=mask)
        if len(moving) > done_moving:
            seen_mask(grid, targets, moving[done_moving:], p, fov=p.drive_fov, mask=mask, driving=True, counts=counts)
        self._seen = (targets, mask, len(poses), len(moving), counts)
        new = replan(grid, tour, i, pose, mask, p)
        new, dropped = self._fit(new, i, pose, second)
        if dropped:
            events.log(self.bb, self.robot.now(), f"exploration: the {dropped} point(s) that see least go last, to "
                                                  f"fit the {self._time_left():.0f} s left")
        skipped = new.extra.get("skipped_seen", 0) - tour.extra.get("skipped_seen", 0)
        if skipped or [(q.x, q.y, q.headings) for q in new.points] != [(q.x, q.y, q.headings) for q in tour.points]:
            # (a point kept with fewer looks, where its other targets were seen, is a new plan too)
            left = new.points[i:]
            expected = tour_time(left, 0.0, p)
            events.log(self.bb, self.robot.now(), f"exploration re-planned from ({pose[0]:.2f}, {pose[1]:.2f}): "
                                                  f"{skipped} point(s) seen already, {len(left)} left"
                                                  f" (looks and stops {expected:.0f} s)")
            self.bb.set(keys.EXPLORE_TOUR, new)
            tour = new
        self._planned_at = (id(tour), i)
        return tour


class AdvancePoint(py_trees.behaviour.Behaviour):
    """Mark the current exploration point visited.

    Blackboard:
        EXPLORE_INDEX [w]
    """

    def __init__(self, name: str = "Point done"):
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.EXPLORE_INDEX, access=Access.WRITE)

    def update(self) -> Status:
        self.bb.set(keys.EXPLORE_INDEX, self.bb.get(keys.EXPLORE_INDEX) + 1)
        return Status.SUCCESS


def _current(bb):
    tour = bb.get(keys.EXPLORE_TOUR)
    i = bb.get(keys.EXPLORE_INDEX)
    return tour.points[i] if tour is not None and i < len(tour.points) else None


POINT_CLEARANCE = ROBOT_RADIUS + 0.10  # m from obstacles a viewpoint needs (robot radius + margin)
POINT_SHIFT = 0.6  # m a viewpoint may move to get that clearance


def _goal(bb, services=None):
    """The current point's pose. The points come from the static map: a well (or another
    obstacle) found since may stand on or beside one; then the nearest place within
    POINT_SHIFT with POINT_CLEARANCE on the current costmap stands in for it."""
    p = _current(bb)
    if p is None:
        return None
    yaw = p.headings[0] if p.headings else bb.get(keys.POSE)[2]
    if services is None:
        return (p.x, p.y, yaw)
    at = services.costmap().nearest_clear(p.x, p.y, clearance=POINT_CLEARANCE, radius=POINT_SHIFT)
    return (at[0], at[1], yaw) if at is not None else None


class SkipPoint(Connected, py_trees.behaviour.Behaviour):
    """The current point could not be reached: say so (an event) and succeed, so that the
    exploration goes on with the next point. A point skipped for the first time comes back at the
    end of the tour (an obstacle in the way may be gone by then, or a free place beside a well
    found since); skipped again, it is left.

    Blackboard:
        EXPLORE_INDEX [r], EXPLORE_TOUR [w]
    """

    def __init__(self, name: str = "Skip the point", reason_from: py_trees.behaviour.Behaviour | None = None):
        super().__init__(name)
        self.reason_from = reason_from
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.EXPLORE_INDEX, access=Access.READ)
        for k in (keys.EXPLORE_TOUR,):
            self.bb.register_key(key=k, access=Access.WRITE)

    def update(self) -> Status:
        why = getattr(self.reason_from, "feedback_message", "") or "unreachable"
        i = self.bb.get(keys.EXPLORE_INDEX)
        tour = self.bb.get(keys.EXPLORE_TOUR)
        p = tour.points[i]
        retried = tour.extra.get("retried", ())
        again = (p.x, p.y) not in retried
        if again:
            self.bb.set(keys.EXPLORE_TOUR, replace(tour, points=tour.points + (p,),
                                                   extra={**tour.extra, "retried": retried + ((p.x, p.y),)}))
            recovery.record(self.bb, self.robot.now(), "retry_later", f"exploration point {i + 1}: {why}")
        events.log(self.bb, self.robot.now(), f"exploration point {i + 1} skipped: {why}"
                                              + ("; it comes again at the end of the tour" if again else ""), level=logging.WARNING)
        return Status.SUCCESS


LOOK_DWELL = 0.8  # s still at each heading: 4 frames at the camera's 5 Hz
MAX_LOOK_GAP = math.radians(60)  # headings at most this far apart: the camera (75 deg wide) sees all around


def _headings(bb):
    """The point's look headings, counter-clockwise from the first. Where a point carries its
    targets (the planner's walls and open floor: wells stand in the open too) they are all its
    looks; a point without (a tour from elsewhere) gets headings added so that no gap between
    neighbours exceeds MAX_LOOK_GAP."""
    p = _current(bb)
    if p is None:
        return ()
    if p.targets is not None and p.headings:
        return fill_headings(p.headings, 2 * math.pi + 1.0)
    return fill_headings(p.headings, MAX_LOOK_GAP)


def fill_headings(headings, max_gap: float) -> tuple[float, ...]:
    """Headings sorted counter-clockwise from the first, with extra ones in every gap wider
    than ``max_gap``."""
    if not headings:
        return tuple(wrap_angle(k * max_gap) for k in range(int(math.ceil(2 * math.pi / max_gap))))
    start = headings[0]
    rel = sorted(wrap_angle(h - start) % (2 * math.pi) for h in headings)
    out = []
    for a, b in zip(rel, rel[1:] + [rel[0] + 2 * math.pi]):
        out.append(a)
        n = int(math.ceil((b - a) / max_gap - 1e-9))
        out.extend(a + (b - a) * k / n for k in range(1, n))
    return tuple(wrap_angle(start + r) for r in out)


def wander_subtree(name: str = "Wander", params: ExplorationParams | None = None) -> py_trees.behaviour.Behaviour:
    """Visit the next exploration point and look around there; a point that cannot be reached is
    skipped (no look from wherever the robot stopped: it would see the wrong walls). Preemptible
    at any tick; resumes at the same point, and at the same heading of its look (the index is on
    the blackboard)."""
    go = approach("Go to point", _goal, mode="coarse", extra_keys=(keys.EXPLORE_TOUR, keys.EXPLORE_INDEX))
    look_around = py_trees.decorators.FailureIsSuccess(
        name="Look (best effort)", child=look("Look around", _headings, dwell=LOOK_DWELL,
                                          extra_keys=(keys.EXPLORE_TOUR, keys.EXPLORE_INDEX),
                                          resume=lambda bb: bb.get(keys.EXPLORE_INDEX)))
    visit = py_trees.composites.Selector("Visit (or skip)", memory=True, children=[
        py_trees.composites.Sequence("Visit", memory=True, children=[go, look_around]),
        SkipPoint(reason_from=go)])
    views = ViewLog()
    tour = py_trees.composites.Sequence("Tour", memory=True, children=[NextPoint(params=params, views=views), visit,
                                                                       AdvancePoint()])
    # the view log first at every tick (no memory), then the tour where it was (memory)
    return py_trees.composites.Sequence(name, memory=False, children=[TrackViews(log=views), tour])
