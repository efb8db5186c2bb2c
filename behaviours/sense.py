"""Sensing to the blackboard: odometry and scans -> localization -> pose; paired RGB-D frames ->
detectors -> robustifier -> the objects the robot knows."""

from __future__ import annotations

import bisect
import math

import py_trees

from behaviours import events, keys, recovery
from behaviours.connect import Connected
from robot_api.geometry import compose, inverse
from robot_api.geometry import wrap_angle

Access = py_trees.common.Access
Status = py_trees.common.Status


class Sense(Connected, py_trees.behaviour.Behaviour):
    """Reads every sensor message since the last tick and updates the robot's beliefs.

    Detectors run only once the robot is localized (the camera streams from then on). While
    localized, every scan is scored against the map from the estimate; when the scans stop
    matching (kidnapped, or the filter lost track) the robot is no longer localized: the particles
    spread with the filter's recovery on, a ``relocalize`` recovery is recorded and the tree's
    localize job spins again.

    Blackboard:
        POSE [w], POSE_SPREAD [w], FACES [w], RINGS [w], CYLINDERS [w], COINS [w], SIGHTINGS [w],
        LOCALIZED [w]; the logs through the journal (``behaviours.events``)
    """

    def __init__(self, name: str = "Sense"):
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        for k in (keys.POSE, keys.POSE_SPREAD, keys.FACES, keys.RINGS, keys.CYLINDERS, keys.COINS, keys.SIGHTINGS):
            self.bb.register_key(key=k, access=Access.WRITE)
        self.bb.register_key(key=keys.LOCALIZED, access=Access.WRITE)  # cleared when the scans stop matching the map
        self.services = None
        self._camera_rate = 0.0
        self._odom = None
        self._announced: set = set()

    def setup(self, **kwargs) -> None:
        super().setup(**kwargs)
        if self.services is None:
            raise ValueError(f"Sense {self.name!r}: setup() needs services=... (behaviours.services.RobotServices)")
        self.services.pf.initialise(self.robot.initial_pose_guess())

    def take_odometry(self, odom) -> None:
        """The latest odometry, read from the robot by someone else (a harness that fed the
        particle filter itself): the next tick goes on from it."""
        self._odom = odom

    def update(self) -> Status:
        r, s = self.robot, self.services
        odoms = r.read_odometry()
        scans = r.read_scans()
        images = r.read_images()
        localized = bool(self.bb.get(keys.LOCALIZED))
        if odoms:
            stamps = [o.stamp for o in odoms]
            for scan in scans:  # predict to the scan's time, then weight by it
                i = min(bisect.bisect_left(stamps, scan.stamp - 1e-9), len(odoms) - 1)
                s.pf.predict(odoms[i].pose)
                s.pf.update(scan.ranges, scan.angles, range_max=scan.range_max, range_min=scan.range_min,
                            mount_xy=scan.mount_xy)
                if localized:
                    est = s.pf.estimate()
                    if s.check_localization(scan, est):
                        self._lost(r.now(), est)
                        localized = False
                    else:
                        s.mark_scan(scan, est)
            self._odom = odoms[-1]
            s.pf.predict(self._odom.pose)
        if self._odom is None:
            return Status.SUCCESS
        est = s.pf.estimate()
        s.map_from_odom = compose(est, inverse(self._odom.pose))
        for o in odoms:
            s.sync.add_pose(o.stamp, compose(s.map_from_odom, o.pose))
        self.bb.set(keys.POSE, est)
        self.bb.set(keys.POSE_SPREAD, s.pf.spread())

        if localized:
            s.pf.recovery = False  # localized: no random particles any more (unmapped wells lower the likelihood)
        if localized:  # detectors run once localized: the camera streams, faster when standing still
            still = abs(self._odom.v) < s.params.still_v and abs(self._odom.omega) < s.params.still_omega
            rate = s.params.camera_rate if still else s.params.camera_rate_moving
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
            self._publish(r.now())
        return Status.SUCCESS

    def _lost(self, now: float, est) -> None:
        """The scans stopped matching the map: re-localize."""
        s = self.services
        trigger = s.lost.trigger()
        s.start_relocalization()
        self.bb.set(keys.LOCALIZED, False)
        recovery.record(self.bb, now, "relocalize", trigger)
        events.log(self.bb, now, f"lost localization at ({est[0]:.2f}, {est[1]:.2f}, {est[2]:.2f}): "
                                              f"{trigger}; re-localizing")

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

    def terminate(self, new_status: Status) -> None:
        pass
