"""Measurements of how closely the PyBullet world follows the 2D world (the parity evidence).

Used by ``tests/bullet/test_parity.py`` (which asserts the thresholds of issue 6) and by
``eval/parity_report.py`` (which prints them):

- ``scan_parity``: |range difference| of noise-free scans, same Scene and pose, both worlds;
- ``drive_parity``: end-pose difference after a scripted command sequence (``SCRIPTS``);
- ``tracking``: steady-state achieved (v, omega) against a constant command.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ssw.geometry.shapes import StaticMap
from ssw.robot import jackal
from ssw.scene import RobotSpec, Scene
from ssw.sim2d import LaserConfig
from ssw.sim2d import World as World2D

#: The laser without noise or dropouts.
EXACT = LaserConfig(noise_std=0.0, dropout_prob=0.0)

#: 5 s command scripts (100 steps of 0.05 s). "mixed" is the one the parity test holds to
#: 5 cm / 3 deg: straight, left arc, right arc, turn on the spot, gentle arc, with a gentle
#: start (the 2D model reaches any speed within a step, a Jackal on mu = 0.5 tyres
#: accelerates at 4.9 m/s^2 at most). The others show where the two worlds part.
SCRIPTS: dict[str, list[tuple[float, float]]] = {
    "mixed": [(0.2 * (k + 1), 0.0) for k in range(3)]
    + [(0.6, 0.0)] * 17
    + [(0.6, 0.6)] * 30
    + [(0.3, -1.0)] * 20
    + [(0.0, 1.5)] * 10
    + [(0.8, 0.2)] * 20,
    "arc": [(0.5, 0.5)] * 100,
    "spin-and-go": [(0.0, 1.0)] * 30 + [(1.0, 0.0)] * 40 + [(1.0, -0.8)] * 30,
    "fast": [(2.0, 0.0)] * 40 + [(1.5, 1.0)] * 60,
}

#: Constant commands (v [m/s], omega [rad/s]) of the tracking measurement.
TRACKING_COMMANDS = [
    (0.5, 0.0),
    (2.0, 0.0),
    (0.0, 1.0),
    (0.0, 3.0),
    (0.5, 0.5),
    (1.0, -1.0),
    (1.5, 0.5),
    (0.3, 2.0),
]


def open_scene(start: Sequence[float] = (0.0, 0.0, 0.0)) -> Scene:
    """No obstacles, room to drive."""
    return Scene(
        robot=RobotSpec(tuple(start), (start[0] + 5.0, start[1])),
        bounds=(-30.0, -30.0, 30.0, 30.0),
        name="open",
    )


def free_poses(scene: Scene, n: int, seed: int, margin_m: float = 0.1) -> list[tuple]:
    """``n`` random poses (x, y, theta) whose footprint is ``margin_m`` clear of obstacles."""
    g = np.random.default_rng(seed)
    smap = StaticMap.from_obstacles(scene.obstacles)
    xmin, ymin, xmax, ymax = scene.bounds
    r = jackal().radius_m + margin_m
    poses: list[tuple] = []
    while len(poses) < n:
        x, y = g.uniform(xmin + r, xmax - r), g.uniform(ymin + r, ymax - r)
        if smap.signed_distance(np.array([[x, y]]))[0] > r:
            poses.append((float(x), float(y), float(g.uniform(-math.pi, math.pi))))
    return poses


def scan_parity(world3d, world2d, scene: Scene, poses: Sequence[Sequence[float]]) -> np.ndarray:
    """|range difference| [m] of the first frame at each pose, all beams, (len(poses) * n,).

    Both worlds must use a noise-free laser (``EXACT``).
    """
    out = []
    for pose in poses:
        s = scene.replace(robot=RobotSpec(tuple(pose), scene.robot.goal))
        world3d.load(s, np.random.default_rng(0))
        world2d.load(s, np.random.default_rng(0))
        out.append(np.abs(world3d.exact_scans()[0] - world2d.exact_scans()[0]))
    return np.concatenate(out)


@dataclass(frozen=True)
class DriveResult:
    dpos_m: float  # end position difference [m]
    dtheta_deg: float  # end heading difference [deg]
    distance_m: float  # how far the 2D robot went [m]
    collision: bool
    fault: bool


def drive_parity(
    world3d, script: Sequence[Sequence[float]], start: Sequence[float] = (1.0, -2.0, 0.5)
) -> DriveResult:
    """Drive ``script`` from ``start`` in an open scene in both worlds; compare the end poses."""
    scene = open_scene(start)
    w2 = World2D(laser=EXACT)
    world3d.load(scene, np.random.default_rng(0))
    w2.load(scene, np.random.default_rng(0))
    for cmd in script:
        s3 = world3d.step(cmd)
        s2 = w2.step(cmd)
    return DriveResult(
        dpos_m=float(np.hypot(*(s3.pose[:2] - s2.pose[:2]))),
        dtheta_deg=math.degrees(abs(math.remainder(float(s3.pose[2] - s2.pose[2]), 2 * math.pi))),
        distance_m=float(np.hypot(*(s2.pose[:2] - np.asarray(start[:2])))),
        collision=bool(s3.collision),
        fault=bool(s3.fault),
    )


def tracking(
    world3d, commands: Sequence[Sequence[float]] = TRACKING_COMMANDS, steps: int = 60
) -> list[tuple[tuple[float, float], np.ndarray, np.ndarray]]:
    """(command, mean achieved (v, omega), std) over the second half of ``steps`` from rest."""
    rows = []
    for cmd in commands:
        world3d.load(open_scene(), np.random.default_rng(0))
        got = np.array([world3d.step(cmd).velocity for _ in range(steps)][steps // 2 :])
        rows.append(((float(cmd[0]), float(cmd[1])), got.mean(axis=0), got.std(axis=0)))
    return rows
