"""The robot side's shared machinery, built once from the ``Robot`` and handed to every behaviour
through ``setup(services=...)``: localization, the costmap with its obstacle layer, planners, and
the perception pipeline (RGB-D pairing, detectors, robustifier).

It holds state and wires library functions together; the algorithms live in ``navigation`` and
``perception``. Nothing here reads ground truth: only the robot's sensors, map and gallery.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from navigation.costmap import Costmap, InflationParams, ObstacleLayer, ObstacleLayerParams, inflate
from navigation.grid import OCCUPIED, OccupancyGrid
from navigation.lattice import LatticeParams, LatticePlanner
from navigation.localization import ParticleFilter, ParticleFilterParams
from navigation.lost import LostDetector, LostParams
from navigation.planner2d import GridPlanner, GridPlannerParams
from perception.sync import FrameSync, SyncParams
from robot_api.platform import ROBOT_RADIUS


@dataclass(frozen=True)
class ServiceParams:
    robot_radius: float = ROBOT_RADIUS
    inflation: InflationParams = field(default_factory=lambda: InflationParams(robot_radius=ROBOT_RADIUS, inflation_radius=0.55))
    lattice: LatticeParams = field(default_factory=LatticeParams)
    grid: GridPlannerParams = field(default_factory=GridPlannerParams)  # the coarse planner (cost-aware A*)
    localization: ParticleFilterParams = field(default_factory=ParticleFilterParams)
    lost: LostParams = field(default_factory=LostParams)  # when the scans stop matching the map
    relocalize_sigma_xy: float = 1.0  # m: lost, half the particles around the last estimate ...
    relocalize_sigma_yaw: float = math.radians(60)
    relocalize_global: float = 0.5  # ... and this fraction uniform over the free space
    camera_rate: float = 5.0  # Hz while the base stands still (sharp, cheap: the scene does not move)
    #: Hz while it drives or turns: a pair whose camera turned more than max_pair_turn between its
    #: RGB and depth is dropped (turning), one taken driving straight registers (the 30 ms lag at
    #: 0.3 m/s is 9 mm of travel: a depth pixel moves by a fraction of a pixel)
    camera_rate_moving: float = 2.0
    #: rad/s: turning faster than this the camera does not stream while moving (0.005 rad in the
    #: 30 ms between its RGB and depth is 0.17 rad/s: such pairs would be dropped, rendered for nothing)
    camera_max_turn_rate: float = 0.15
    #: Hz once the base has stood still camera_idle_after s (talking, working the arm: the scene in
    #: view was seen at camera_rate already), unless a look is holding still for the camera
    camera_rate_idle: float = 1.0
    camera_idle_after: float = 1.0  # s
    max_pair_motion: float = 0.012  # m the camera may move between a pair's RGB and depth stamps
    max_pair_turn: float = 0.005  # rad it may turn between them
    still_v: float = 0.02  # m/s: slower counts as standing still
    still_omega: float = 0.05  # rad/s
    #: the scan obstacle layer: 3 net hits mark a cell, beams through it clear it, hits within
    #: 0.12 m of mapped walls are the walls themselves, marks up to 3 m, clears up to 4 m
    obstacles: ObstacleLayerParams = field(default_factory=ObstacleLayerParams)
    costmap_refresh: float = 1.0  # s between costmap rebuilds when the obstacle layer changed
    #: RGB-D pairing and the frame checks (perception.sync)
    sync: SyncParams = field(default_factory=SyncParams)


class RobotServices:
    """Localization, costmap, planners and perception for one robot.

    Args:
        robot: the ``Robot`` (protocol).
        rng: random generator of the particle filter.
        params: parameters.
        detectors: ``robot_api.protocol.Detector`` objects: ``detect(rgb, depth, pose, stamp=, seq=) -> list[ObjectDetection]``.
        tracker: the robustifier: ``add(detection)``, ``confirmed(type) -> list``.
        robot_params: the robot's whole parameter set (``behaviours.params.RobotParams``): its
            ``services`` part is ``params`` when that is None, and each node of a tree set up with
            these services takes its part (``Connected.params_path``). None: every node keeps
            its own defaults.
    """

    def __init__(self, robot, *, rng: np.random.Generator, params: ServiceParams | None = None,
                 detectors=(), tracker=None, robot_params=None):
        self.robot = robot
        self.robot_params = robot_params
        self.params = params or (robot_params.services if robot_params is not None else ServiceParams())
        self.grid: OccupancyGrid = robot.static_map()
        scan_max = 8.0
        self.pf = ParticleFilter(self.grid, rng, self.params.localization, range_max=scan_max)
        self.lost = LostDetector(self.pf.field, self.grid.occupied, self.params.lost)
        self.sync = FrameSync(self.params.sync)
        self.detectors = list(detectors)
        self.tracker = tracker
        self.detections = 0
        #: poses (map frame, at the RGB stamp) of the pairs that went through the detectors while
        #: the base drove: where the exploration may count on frames taken moving
        self.drive_frames: list[tuple[float, float, float]] = []
        self.stand_frames: list[tuple[float, float, float]] = []  # ... and while it stood still
        #: until this simulated time a behaviour holds still for the camera (``Look``): frames at
        #: the full standing rate however long the base has stood
        self.frames_wanted_until = -math.inf
        self.obstacles = ObstacleLayer(self.grid, self.params.obstacles)  # what scans see (cleared by them)
        self.wells = np.zeros(self.grid.shape, dtype=bool)  # detected wells: persistent, never cleared by scans
        self._dirty = False
        self._costmap: Costmap | None = None
        self._costmap_time = -math.inf
        self.costmap_version = 0  # bumped at every rebuild
        self._planners: dict = {}
        self._static_dist = None
        self.map_from_odom = (0.0, 0.0, 0.0)
        self.localized = False

    # ------------------------------------------------------------------ costmap and planners
    def static_distance(self) -> np.ndarray:
        if self._static_dist is None:
            from scipy import ndimage

            occ = self.grid.occupied
            self._static_dist = (ndimage.distance_transform_edt(~occ) * self.grid.resolution
                                 if occ.any() else np.full(occ.shape, np.inf))
        return self._static_dist

    def costmap(self, now: float | None = None) -> Costmap:
        """The static map plus the marked obstacles, inflated (rebuilt at most every costmap_refresh s)."""
        stale = self._dirty and (now is None or now - self._costmap_time >= self.params.costmap_refresh)
        if self._costmap is None or stale:
            data = np.array(self.grid.data, copy=True)
            data[self.obstacles.marked | self.wells] = OCCUPIED
            grid = OccupancyGrid(data, self.grid.resolution, self.grid.origin, source="costmap")
            self._costmap = inflate(grid, params=self.params.inflation)
            self._costmap_time = now if now is not None else 0.0
            self._dirty = False
            self.costmap_version += 1
            self._planners = {}
        return self._costmap

    def planner(self, kind: str, now: float | None = None):
        cm = self.costmap(now)
        if kind not in self._planners:
            self._planners[kind] = (GridPlanner(cm, params=self.params.grid) if kind == "grid"
                                    else LatticePlanner(cm, params=self.params.lattice))
        return self._planners[kind]

    def path_blocked(self, poses, now: float | None = None) -> bool:
        """True when any of the path poses lies on an inscribed, lethal or unknown cell of the current
        costmap (or outside it)."""
        from navigation.costmap import INSCRIBED

        cm = self.costmap(now)
        if len(poses) == 0:
            return False
        p = np.asarray(poses, dtype=float)
        r, c = self.grid.world_to_cell(p[:, 0], p[:, 1])
        ok = self.grid.in_bounds(r, c)
        return bool((~ok).any() or (cm.cost[r[ok], c[ok]] >= INSCRIBED).any())

    def clearance(self, x: float, y: float) -> float:
        """Distance (m) from a point to the nearest obstacle of the current costmap; 0 outside the
        map and on its unknown cells (``Costmap.clearance_at``)."""
        return self.costmap().clearance_at(x, y)

    def mark_disc(self, x: float, y: float, radius: float) -> None:
        """Put a disc obstacle (a detected well) into the costmap's well layer (scans never clear it)."""
        g = self.grid
        k = int(math.ceil(radius / g.resolution)) + 1
        r0, c0 = g.world_to_cell(x, y)
        rr, cc = np.mgrid[r0 - k:r0 + k + 1, c0 - k:c0 + k + 1]
        ok = g.in_bounds(rr, cc)
        wx, wy = g.cell_to_world(rr[ok], cc[ok])
        inside = np.hypot(wx - x, wy - y) <= radius
        sel_r, sel_c = rr[ok][inside], cc[ok][inside]
        new = ~self.wells[sel_r, sel_c]
        if new.any():
            self.wells[sel_r, sel_c] = True
            self._dirty = True

    def mark_scan(self, scan, pose) -> None:
        """One scan into the obstacle layer from the robot's ``pose`` (x, y, yaw): every beam clears
        the cells it crossed, hits away from mapped walls mark after ``min_hits`` scans (see
        ``navigation.costmap.ObstacleLayer``)."""
        mx, my = scan.mount_xy
        c, s = math.cos(pose[2]), math.sin(pose[2])
        origin = (pose[0] + c * mx - s * my, pose[1] + s * mx + c * my)
        if self.obstacles.update(origin, np.asarray(scan.angles, dtype=float) + pose[2], scan.ranges,
                                 range_max=scan.range_max, range_min=scan.range_min):
            self._dirty = True

    def clear_obstacles(self) -> None:
        """Forget the scan obstacle layer (detected wells stay)."""
        if self.obstacles.marked.any():
            self._dirty = True
        self.obstacles.clear()

    # ------------------------------------------------------------------ localization
    def check_localization(self, scan, pose) -> bool:
        """Score one scan against the map from ``pose`` (the localized estimate); True when the
        scans have stopped matching the map (see ``navigation.lost.LostDetector``)."""
        m = self.lost.score(pose, scan.ranges, scan.angles, range_min=scan.range_min, range_max=scan.range_max,
                            mount_xy=scan.mount_xy)
        return self.lost.update(m)

    def start_relocalization(self) -> None:
        """Lost: spread the particles (around the last estimate and over the free space) with the
        filter's recovery on, and forget the scan obstacles marked from the wrong pose."""
        p = self.params
        self.pf.start_recovery(self.pf.estimate(), sigma_xy=p.relocalize_sigma_xy, sigma_yaw=p.relocalize_sigma_yaw,
                               global_fraction=p.relocalize_global)
        self.lost.reset()
        self.clear_obstacles()

    # ------------------------------------------------------------------ poses
    def pose(self):
        return self.pf.estimate() if len(self.pf.particles) else None
