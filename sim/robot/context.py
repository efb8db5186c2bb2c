"""What the simulated robot gets of the simulation it lives in: ``RobotContext``.

``Simulation`` builds one and hands it to ``SimRobot``; the robot, its sensors, speech and arm use
nothing else of the simulator: the physics client, the world, the configuration, the scene's
bodies (walls and wells it bumps into, rings it takes, coins and boxes the laser and camera see),
the physics step, the clock, its random streams, the coin dispenser's way of adding a coin to the
scene, and the fault injector.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from sim.config import SimConfig
from sim.faults import FaultInjector
from sim.scene import Scene
from sim.world import World


@dataclass(frozen=True)
class RobotStreams:
    """The random streams the robot draws from, one per concern (the simulation's own streams:
    each draw advances the same generator as before, in the same order)."""

    odometry: np.random.Generator  # the scale errors once per run, then the noise of every step
    scan: np.random.Generator
    depth: np.random.Generator
    rgb: np.random.Generator
    speech: np.random.Generator  # the replies (``sim.people.Dialogue``)
    arm: np.random.Generator  # the hook load's noise


@dataclass(frozen=True)
class RobotContext:
    """The simulation as the simulated robot sees it (see the module docstring)."""

    client: int  # the pybullet physics client
    world: World
    config: SimConfig
    scene: Scene  # walls, wells, rings and their pegs, coins, boxes
    dt: float  # the physics step (s)
    clock: Callable[[], float]  # simulated time (s)
    streams: RobotStreams
    spawn_coin: Callable[[tuple, tuple], int]  # (position, velocity) -> the coin's body
    faults: FaultInjector | None  # the simulator's fault injector (sim/faults/), or None
