"""The world in pybullet: floor, walls, faces, posters, rings, wells, and the robot in it.

``Simulation(world, seed=..., noise=...)`` builds everything headless (DIRECT) by default and
steps physics at a fixed rate (240 Hz). ``sim.robot`` is the robot side's view (it satisfies
``robot_api.protocol.Robot``); ``sim.truth`` is ground truth for scoring and test harnesses only.
Same world + same seed = the same sensor streams, byte for byte.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path

import numpy as np
from sim._bullet import connect as bullet_connect, pb

from sim.config import SimConfig
from sim.meshes import PAINT, quad_mesh, ring_collision_boxes, ring_picture, torus_mesh, upscale_grey
from sim.scene import (COIN_MASS, COIN_RADIUS, COIN_THICKNESS, RING_STANDOFF, WELL_WALL, FaceBody, PosterBody,
                       RingBody, Scene, WellBody)
from sim.walls import build_walls
from sim.world import FACE_SIZE, POSTER_SIZE, RING_MASS, RING_RADIUS, RING_TUBE, World, gallery_faces

class Simulation:
    """A running simulation of one world.

    Args:
        world: the loaded world.
        seed: seed of every random stream (sensor noise, odometry drift, speech).
        noise: ``none``, ``default`` or ``harsh`` (overrides ``config.noise``), or None to keep it.
        config: robot, sensor and physics parameters.
        gui: open a pybullet window (needs a display).
        faults: a fault spec (``sim/faults/spec.py``: a preset or ``name=intensity[@start[+duration]],...``)
            or a parsed ``FaultPlan``; ``none`` (the default) injects nothing and changes nothing.
            A malformed spec raises ``FaultSpecError`` before anything is built.
    """

    def __init__(self, world: World, *, seed: int = 0, noise: str | None = "default",
                 config: SimConfig | None = None, gui: bool = False, faults="none"):
        from sim.faults import FaultInjector, FaultPlan, parse_faults
        from sim.robot import RobotContext, RobotStreams, SimRobot

        plan = faults if isinstance(faults, FaultPlan) else parse_faults(faults)

        self.world = world
        config = config or SimConfig()
        self.config = config if noise is None else config.with_noise(noise)
        self.seed = int(seed)
        streams = np.random.SeedSequence(self.seed).spawn(6)
        self.rngs = {name: np.random.default_rng(s) for name, s in
                     zip(("odometry", "scan", "depth", "rgb", "speech", "arm"), streams)}
        self.hz = float(self.config.physics_hz)
        self.dt = 1.0 / self.hz
        self.steps = 0  # ticks of 1 / physics_hz: the clock
        self.physics_steps = 0  # pybullet steps (one covers up to config.max_stride ticks)
        self._stride = 1
        self.client = bullet_connect(pb.GUI if gui else pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("pybullet: could not connect")
        self._tmp = Path(tempfile.mkdtemp(prefix="mission-sim-"))
        try:
            pb.resetSimulation(physicsClientId=self.client)
            pb.setGravity(0, 0, -9.81, physicsClientId=self.client)
            pb.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=50,
                                         deterministicOverlappingPairs=1, physicsClientId=self.client)
            if gui:
                pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=self.client)
            self.scene = Scene()
            self._build_world()
            self.fault_plan = plan
            self.faults = FaultInjector(plan, self) if plan else None
            self.robot = SimRobot(RobotContext(
                client=self.client, world=self.world, config=self.config, scene=self.scene, dt=self.dt,
                clock=lambda: self.time, streams=RobotStreams(**self.rngs), spawn_coin=self.spawn_coin,
                faults=self.faults))
            self.truth = SimTruth(self)
        except Exception:
            self.close()
            raise

    # ----------------------------------------------------------------------------- time
    @property
    def time(self) -> float:
        """Simulated time (s): steps / physics rate, exact."""
        return self.steps / self.hz

    def step(self, duration: float) -> None:
        """Advance by ``duration`` seconds (rounded to whole ticks of 1 / physics_hz).

        Multi-rate: while nothing needs the fine rate (``SimRobot._quiet``: the base clear of every
        obstacle, the arm still and empty, no coin or loose ring moving) one physics step covers up
        to ``config.max_stride`` ticks, and ends on the next tick a sensor message, a reply or a
        delayed frame is due at, so every stamp is the one fine stepping gives. Otherwise, and for
        ``max_stride`` ticks before the next look, steps are one tick each. ``self.steps`` counts
        ticks (the clock), ``self.physics_steps`` pybullet steps.
        """
        n = int(round(duration * self.hz))
        robot = self.robot
        robot._moved_from_outside()  # a harness may have put the robot somewhere since the last step
        stride = max(1, int(self.config.max_stride))
        while n > 0:
            if stride == 1 or not robot._quiet():
                fine = min(n, stride)  # fine steps until the next look
                self._set_stride(1)
                for _ in range(fine):
                    robot._before_physics()
                    pb.stepSimulation(physicsClientId=self.client)
                    self.steps += 1
                    self.physics_steps += 1
                    robot._after_physics()
                n -= fine
                continue
            k = max(1, min(stride, n, robot._next_due(self.steps, self.hz) - self.steps))
            self._set_stride(k)
            robot._before_physics()
            pb.stepSimulation(physicsClientId=self.client)
            self.steps += k
            self.physics_steps += 1
            n -= k
            robot._after_physics()

    def _set_stride(self, k: int) -> None:
        """pybullet's time step to ``k`` ticks (and the robot's hooks with it)."""
        if k != self._stride:
            self._stride = k
            pb.setPhysicsEngineParameter(fixedTimeStep=k * self.dt, physicsClientId=self.client)
            self.robot._step_dt = k * self.dt

    def place_robot(self, pose) -> None:
        """Put the robot at ``pose`` (x, y, yaw), at rest (harnesses such as ``mission perceive``;
        the kidnap fault does the same). Odometry is not told. The simulator side's power: the
        robot's own view (``robot_api.protocol.Robot``) has no way to do it."""
        self.robot._teleport(float(pose[0]), float(pose[1]), float(pose[2]))

    def close(self) -> None:
        if getattr(self, "client", -1) >= 0:
            try:
                pb.disconnect(physicsClientId=self.client)
            except pb.error:
                pass
            self.client = -1
        if getattr(self, "_tmp", None) is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ----------------------------------------------------------------------------- building
    def _texture(self, name: str, rgb: np.ndarray) -> int:
        import cv2

        path = self._tmp / f"{name}.png"
        cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        return pb.loadTexture(str(path), physicsClientId=self.client)

    def _picture(self, rgb: np.ndarray, name: str, size: float, mount, height: float) -> tuple[int, tuple]:
        c = self.client
        verts, norms, uvs, idx = quad_mesh(size, size)
        vis = pb.createVisualShape(pb.GEOM_MESH, vertices=verts, normals=norms, uvs=uvs, indices=idx,
                                   physicsClientId=c)
        centre = (mount.x, mount.y, height)
        body = pb.createMultiBody(0.0, -1, vis, basePosition=centre,
                                  baseOrientation=pb.getQuaternionFromEuler((0, 0, mount.yaw)), physicsClientId=c)
        pb.changeVisualShape(body, -1, textureUniqueId=self._texture(name, rgb), rgbaColor=(1, 1, 1, 1),
                             physicsClientId=c)
        return body, centre

    def _build_world(self) -> None:
        w, c, sc = self.world, self.client, self.scene
        xmin, xmax, ymin, ymax = w.grid.extent()
        half = ((xmax - xmin) / 2 + 1.0, (ymax - ymin) / 2 + 1.0, 0.05)
        fcol = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        fvis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=(0.55, 0.55, 0.58, 1), physicsClientId=c)
        sc.floor = pb.createMultiBody(0.0, fcol, fvis, basePosition=((xmin + xmax) / 2, (ymin + ymax) / 2, -0.05),
                                      physicsClientId=c)
        pb.changeDynamics(sc.floor, -1, lateralFriction=0.8, physicsClientId=c)
        sc.walls = build_walls(c, w.grid, height=w.wall_height)

        faces = gallery_faces()
        for p in w.people:
            m = w.wall_mount(p.at)
            body, centre = self._picture(upscale_grey(faces[p.face]), f"face_{p.name}", FACE_SIZE, m, p.height)
            sc.faces.append(FaceBody(p.name, body, centre, (m.nx, m.ny)))
        for i, p in enumerate(w.posters):
            m = w.wall_mount(p.at)
            if p.image.startswith("nonface:"):
                rgb = upscale_grey(faces[100 + int(p.image.split(":")[1])])
            elif p.image.startswith("ring:"):
                rgb = ring_picture(p.image.split(":")[1])
            else:
                import cv2

                rgb = cv2.cvtColor(cv2.imread(p.image, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
            body, centre = self._picture(rgb, f"poster_{i}", POSTER_SIZE, m, p.height)
            sc.posters.append(PosterBody(p.image, body, centre, (m.nx, m.ny)))

        verts, norms, idx = torus_mesh(RING_RADIUS, RING_TUBE)
        halves, pos, orn = ring_collision_boxes(RING_RADIUS, RING_TUBE)
        for i, r in enumerate(w.rings):
            m = w.wall_mount(r.at)
            centre = (m.x + m.nx * RING_STANDOFF, m.y + m.ny * RING_STANDOFF, r.height)
            vis = pb.createVisualShape(pb.GEOM_MESH, vertices=verts, normals=norms, indices=idx,
                                       rgbaColor=(*PAINT[r.colour], 1.0), physicsClientId=c)
            col = pb.createCollisionShapeArray([pb.GEOM_BOX] * len(halves), halfExtents=halves,
                                               collisionFramePositions=pos, collisionFrameOrientations=orn,
                                               physicsClientId=c)
            orn_q = pb.getQuaternionFromEuler((0, 0, m.yaw))
            body = pb.createMultiBody(RING_MASS, col, vis, basePosition=centre, baseOrientation=orn_q,
                                      physicsClientId=c)
            peg = pb.createConstraint(body, -1, -1, -1, pb.JOINT_FIXED, (0, 0, 0), (0, 0, 0), centre,
                                      childFrameOrientation=orn_q, physicsClientId=c)
            pb.changeConstraint(peg, maxForce=500, physicsClientId=c)
            sc.rings.append(RingBody(i, r.colour, body, peg, centre, (m.nx, m.ny), orn=tuple(orn_q)))
            sc.pegs.append((centre, tuple(orn_q), (m.nx, m.ny)))

        for i, cy in enumerate(w.cylinders):
            # a hollow well: the bottom disc is the base, the tube is 24 boxes on fixed links
            # (a compound shape keeps only 16 children); the visual is a plain cylinder
            n = 24
            rr = cy.radius - WELL_WALL / 2
            seg = 2 * math.pi * cy.radius / n * 0.56
            box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=(WELL_WALL / 2, seg, cy.height / 2), physicsClientId=c)
            bottom = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=cy.radius - 0.002, height=0.06,
                                             collisionFramePosition=(0, 0, -cy.height / 2 + 0.03), physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=cy.radius, length=cy.height,
                                       rgbaColor=(*PAINT[cy.colour], 1.0), physicsClientId=c)
            angles = [2 * math.pi * k / n for k in range(n)]
            body = pb.createMultiBody(
                0.0, bottom, vis, basePosition=(cy.at[0], cy.at[1], cy.height / 2),
                linkMasses=[0.0] * n, linkCollisionShapeIndices=[box] * n, linkVisualShapeIndices=[-1] * n,
                linkPositions=[(rr * math.cos(a), rr * math.sin(a), 0.0) for a in angles],
                linkOrientations=[pb.getQuaternionFromEuler((0, 0, a)) for a in angles],
                linkInertialFramePositions=[(0, 0, 0)] * n, linkInertialFrameOrientations=[(0, 0, 0, 1)] * n,
                linkParentIndices=[0] * n, linkJointTypes=[pb.JOINT_FIXED] * n, linkJointAxis=[(0, 0, 1)] * n,
                physicsClientId=c)
            for j in range(n):  # links without a visual would be drawn as plain collision boxes
                pb.changeVisualShape(body, j, rgbaColor=(*PAINT[cy.colour], 1.0), physicsClientId=c)
            sc.wells.append(WellBody(i, cy.colour, body, cy.at[0], cy.at[1], cy.radius, cy.height))

    def spawn_coin(self, position, velocity) -> int:
        c = self.client
        col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=COIN_RADIUS, height=COIN_THICKNESS, physicsClientId=c)
        vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=COIN_RADIUS, length=COIN_THICKNESS,
                                   rgbaColor=(0.9, 0.75, 0.2, 1), physicsClientId=c)
        body = pb.createMultiBody(COIN_MASS, col, vis, basePosition=position, physicsClientId=c)
        pb.resetBaseVelocity(body, linearVelocity=velocity, physicsClientId=c)
        pb.changeDynamics(body, -1, ccdSweptSphereRadius=COIN_THICKNESS, lateralFriction=0.6,
                          restitution=0.1, physicsClientId=c)
        self.scene.coins.append(body)
        return body

    def add_box(self, xy, half: float, yaw: float, height: float = 0.4) -> int:
        """A static cardboard box (the blocked_path fault): an obstacle for contacts, laser, camera."""
        c = self.client
        ext = (half, half, height / 2)
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=ext, physicsClientId=c)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=ext, rgbaColor=(0.62, 0.46, 0.28, 1), physicsClientId=c)
        body = pb.createMultiBody(0.0, col, vis, basePosition=(xy[0], xy[1], height / 2),
                                  baseOrientation=pb.getQuaternionFromEuler((0, 0, yaw)), physicsClientId=c)
        self.scene.boxes.append(body)
        return body


class SimTruth:
    """Ground truth of a running simulation. For scoring and test harnesses only: the robot side
    never sees this object."""

    def __init__(self, sim: Simulation):
        self._sim = sim

    @property
    def time(self) -> float:
        return self._sim.time

    def robot_pose(self) -> tuple[float, float, float]:
        return self._sim.robot._true_pose()

    @property
    def contacts(self) -> int:
        """Number of separate contacts (onsets) of the robot's body with walls or wells."""
        return self._sim.robot._contacts

    @property
    def contact_events(self) -> list[tuple[float, str]]:
        """(sim time, what) of each contact onset: which obstacle, where it touched, where the base was."""
        return [e for e in self._sim.robot._events if e[1].startswith("contact with")]

    @property
    def contact_steps(self) -> int:
        return self._sim.robot._contact_steps

    @property
    def distance(self) -> float:
        """Distance (m) the robot's centre has travelled."""
        return self._sim.robot._distance

    def faces(self) -> list[dict]:
        return [{"name": f.name, "position": f.centre, "normal": f.normal} for f in self._sim.scene.faces]

    def posters(self) -> list[dict]:
        return [{"image": p.image, "position": p.centre, "normal": p.normal} for p in self._sim.scene.posters]

    def rings(self) -> list[dict]:
        c = self._sim.client
        out = []
        for r in self._sim.scene.rings:
            pos, _ = pb.getBasePositionAndOrientation(r.body, physicsClientId=c)
            out.append({"colour": r.colour, "position": tuple(pos), "on_wall": r.peg is not None,
                        "held": r.held_by_hook, "normal": r.normal})
        return out

    def wells(self) -> list[dict]:
        return [{"colour": w.colour, "position": (w.x, w.y, w.height / 2), "radius": w.radius, "height": w.height}
                for w in self._sim.scene.wells]

    def coins(self) -> list[tuple[float, float, float]]:
        c = self._sim.client
        return [tuple(pb.getBasePositionAndOrientation(b, physicsClientId=c)[0]) for b in self._sim.scene.coins]

    def coin_wells(self) -> list[str | None]:
        """For each released coin: the colour of the well it lies in, or None."""
        out = []
        for x, y, z in self.coins():
            hit = None
            for w in self._sim.scene.wells:
                if math.hypot(x - w.x, y - w.y) < w.radius - WELL_WALL and z < w.height:
                    hit = w.colour
            out.append(hit)
        return out

    def held_ring_colour(self) -> str | None:
        return self._sim.robot.arm._held_colour()

    @property
    def faults(self) -> list[tuple[float, str, str]]:
        """Every fault injection so far: (sim time, fault name, detail), in time order."""
        inj = self._sim.faults
        return sorted(inj.log, key=lambda e: e[0]) if inj is not None else []

    def fault_report(self) -> dict:
        """The report's ``faults`` entry: the spec, the injections and the counts per fault."""
        inj = self._sim.faults
        if inj is None:
            return {"spec": self._sim.fault_plan.spec, "injections": [], "counts": {}}
        return inj.report()

    def boxes(self) -> list[tuple[float, float, float]]:
        """Positions of the blocked_path fault's boxes standing now."""
        c = self._sim.client
        return [tuple(pb.getBasePositionAndOrientation(b, physicsClientId=c)[0]) for b in self._sim.scene.boxes]

    @property
    def transcript(self) -> list[tuple[float, str, str]]:
        return list(self._sim.robot._transcript)

    @property
    def shown(self) -> list[tuple[float, np.ndarray]]:
        return list(self._sim.robot._shown)

    @property
    def showings(self) -> list[tuple[float, str | None]]:
        """Each picture shown: (sim time, the person the robot stood in front of, or None)."""
        return list(self._sim.robot._shown_to)

    @property
    def said(self) -> list:
        """What the people actually said, in time order (``sim.people.Spoken``: speaker, words,
        meaning, the woman asked about, the picture shown to the speaker, the ring on the hook)."""
        return list(self._sim.robot._said)
