"""Sensing to the blackboard: odometry and scans -> localization -> pose (``PoseFromScans``); paired
RGB-D frames -> detectors -> robustifier -> the objects the robot knows (``ObjectsFromRgbd``);
``Sense`` is the two in sequence."""

from __future__ import annotations

import logging

import bisect
import math

import py_trees

from behaviours import events, keys, recovery
from behaviours.connect import Connected
from robot_api.geometry import compose, inverse
from robot_api.geometry import wrap_angle

Access = py_trees.common.Access
Status = py_trees.common.Status


class PoseFromScans(Connected, py_trees.behaviour.Behaviour):
    """Odometry and scans -> the particle filter -> the pose. Reads every odometry and scan
    message since the last tick: predicts to each scan's time, weights by it, publishes the
    estimate and its spread; keeps the odometry-to-map transform and the pose history that the
    RGB-D pairing stamps frames with (on the services). Always SUCCESS.

    While localized, every scan is scored against the map from the estimate (and marks the
    obstacle layer); when the scans stop matching (kidnapped, or the filter lost track) the robot
    is no longer localized: the particles spread with the filter's recovery on, a ``relocalize``
    recovery is recorded and the tree's localize job spins again.

    Blackboard:
        POSE [w], POSE_SPREAD [w], LOCALIZED [w]; the logs through the journal (``behaviours.events``)
    """

    def __init__(self, name: str = "Pose from scans"):
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        for k in (keys.POSE, keys.POSE_SPREAD):
            self.bb.register_key(key=k, access=Access.WRITE)
        self.bb.register_key(key=keys.LOCALIZED, access=Access.WRITE)  # cleared when the scans stop matching the map
        self.services = None

    def setup(self, **kwargs) -> None:
        super().setup(**kwargs)
        if self.services is None:
            raise ValueError(f"{type(self).__name__} {self.name!r}: setup() needs services=... "
                             "(behaviours.services.RobotServices)")
        self.services.odom = None
        self.services.pf.initialise(self.robot.initial_pose_guess())

    def update(self) -> Status:
        r, s = self.robot, self.services
        odoms = r.read_odometry()
        scans = r.read_scans()
        localized = bool(self.bb.get(keys.LOCALIZED))
        if odoms:
            stamps = [o.stamp for o in odoms]
            for scan in scans:  # predict to the scan's time, then weight by it
                i = min(bisect.bisect_left(stamps, scan.stamp - 1e-9), len(odoms) - 1)
                s.pf.predict(odoms[i].pose)
                s.pf.update_scan(scan)
                if localized:
                    est = s.pf.estimate()
                    if s.check_localization(scan, est):
                        self._lost(r.now(), est)
                        localized = False
                    else:
                        s.mark_scan(scan, est)
            s.odom = odoms[-1]
            s.pf.predict(s.odom.pose)
        if s.odom is None:
            return Status.SUCCESS
        est = s.pf.estimate()
        s.map_from_odom = compose(est, inverse(s.odom.pose))
        for o in odoms:
            s.sync.add_pose(o.stamp, compose(s.map_from_odom, o.pose))
        self.bb.set(keys.POSE, est)
        self.bb.set(keys.POSE_SPREAD, s.pf.spread())
        if localized:
            s.pf.recovery = False  # localized: no random particles any more (unmapped wells lower the likelihood)
        return Status.SUCCESS

    def _lost(self, now: float, est) -> None:
        """The scans stopped matching the map: re-localize."""
        s = self.services
        trigger = s.lost.trigger()
        s.start_relocalization()
        self.bb.set(keys.LOCALIZED, False)
        recovery.record(self.bb, now, "relocalize", trigger)
        events.log(self.bb, now, f"lost localization at ({est[0]:.2f}, {est[1]:.2f}, {est[2]:.2f}): "
                                 f"{trigger}; re-localizing", level=logging.WARNING)


class ObjectsFromRgbd(Connected, py_trees.behaviour.Behaviour):
    """RGB-D frames -> pairs -> detectors -> tracked objects. Reads every camera frame since the
    last tick and pairs RGB with depth by stamp, each with the pose it was taken from (bad frames
    are dropped and counted: ``perception/frames.py``; a pair the camera moved between is dropped
    as ``moved``). Once localized the camera streams (faster while standing still), every pair
    goes through the detectors, their detections into the tracker, and the confirmed objects and
    the unconfirmed sightings onto the blackboard. Once the base has stood still for a while the
    camera slows to ``camera_rate_idle`` (talking, working the arm), unless a ``Look`` holds still
    for it (``services.frames_wanted_until``). Always SUCCESS.

    Blackboard:
        LOCALIZED [r], FACES [w], RINGS [w], CYLINDERS [w], COINS [w], SIGHTINGS [w]; the logs through
        the journal
    """

    def __init__(self, name: str = "Objects from RGB-D"):
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        for k in (keys.FACES, keys.RINGS, keys.CYLINDERS, keys.COINS, keys.SIGHTINGS):
            self.bb.register_key(key=k, access=Access.WRITE)
        self.bb.register_key(key=keys.LOCALIZED, access=Access.READ)
        self.services = None
        self._camera_rate = 0.0
        self._still_since = None  # when the base came to stand still (None: moving)
        self._announced: set = set()

    def update(self) -> Status:
        r, s = self.robot, self.services
        images = r.read_images()
        odom = getattr(s, "odom", None)
        if odom is None:  # no pose yet to pair frames with
            return Status.SUCCESS
        localized = bool(self.bb.get(keys.LOCALIZED))
        if localized:  # detectors run once localized: the camera streams, faster when standing still
            p, now = s.params, r.now()
            still = abs(odom.v) < p.still_v and abs(odom.omega) < p.still_omega
            if not still:
                self._still_since = None
                # turning faster, its RGB and depth would not register (max_pair_turn): no frames
                rate = p.camera_rate_moving if abs(odom.omega) <= p.camera_max_turn_rate else 0.0
            else:
                if self._still_since is None:
                    self._still_since = now
                idle = now - self._still_since >= p.camera_idle_after and now >= getattr(s, "frames_wanted_until", -math.inf)
                rate = p.camera_rate_idle if idle else p.camera_rate
            if rate != self._camera_rate:
                r.set_camera_rate(rate)
                self._camera_rate = rate
        if images and s.sync.shape is None:  # frames of another size than the camera's are partial
            info = r.camera_info()
            s.sync.shape = (info.height, info.width)
        for im in images:
            s.sync.add(im)
        pairs = s.sync.pop_pairs()  # bad frames dropped and counted there (perception/frames.py)
        if localized and s.tracker is not None:
            for pair in pairs:
                (x0, y0, a0), (x1, y1, a1) = pair.pose, pair.depth_pose
                if (math.hypot(x1 - x0, y1 - y0) > s.params.max_pair_motion
                        or abs(wrap_angle(a1 - a0)) > s.params.max_pair_turn):
                    # the camera moved between its RGB and depth exposures: they do not register
                    s.sync.drop("moved", pair.stamp, f"rgb {pair.rgb.seq}, depth {pair.depth.seq}: camera moved "
                                                     f"{math.hypot(x1 - x0, y1 - y0) * 1000:.0f} mm, "
                                                     f"{math.degrees(wrap_angle(a1 - a0)):.1f} deg")
                    continue
                for det in s.detectors:
                    for d in det.detect(pair.rgb.data, pair.depth.data, pair.pose, stamp=pair.rgb.stamp,
                                        seq=pair.rgb.seq):
                        s.tracker.add(d)
                        s.detections += 1
                taken = getattr(s, "drive_frames" if self._still_since is None else "stand_frames", None)
                if taken is not None:  # where the exploration may count on frames (TrackViews)
                    taken.append(tuple(pair.pose))
            self._publish(r.now())
        return Status.SUCCESS

    def _publish(self, now: float) -> None:
        s = self.services
        if hasattr(s.tracker, "tracks"):
            self.bb.set(keys.SIGHTINGS, [t for t in s.tracker.tracks() if not t.confirmed and t.type != "coin"])
        for key, kind in ((keys.FACES, "face"), (keys.RINGS, "ring"), (keys.CYLINDERS, "cylinder"), (keys.COINS, "coin")):
            objs = list(s.tracker.confirmed(kind))
            self.bb.set(key, objs)
            for o in objs:
                if (kind, o.id) not in self._announced:
                    self._announced.add((kind, o.id))
                    label = getattr(o, "identity", None) or getattr(o, "colour", None) or ""
                    x, y = o.position[0], o.position[1]
                    events.log(self.bb, now, f"confirmed {kind} {label} at ({x:.2f}, {y:.2f})".replace("  ", " "))
                    if kind == "cylinder":
                        s.mark_disc(x, y, 0.13)


class Sense(py_trees.composites.Sequence):
    """Reads every sensor message since the last tick and updates the robot's beliefs, in two
    children in the manner of py_trees_ros' ToBlackboard: ``PoseFromScans`` (odometry and scans
    -> pose), then ``ObjectsFromRgbd`` (RGB-D pairs -> detections -> tracked objects). Always
    SUCCESS. A harness that ticks it without a tree sets it up with
    ``py_trees.trees.setup(sense, robot=..., services=...)`` (every node of it, once)."""

    def __init__(self, name: str = "Sense"):
        self.pose = PoseFromScans()
        self.objects = ObjectsFromRgbd()
        super().__init__(name, memory=False, children=[self.pose, self.objects])

    def take_odometry(self, odom) -> None:
        """The latest odometry, read from the robot by someone else (a harness that fed the
        particle filter itself): the next tick goes on from it."""
        self.pose.services.odom = odom
