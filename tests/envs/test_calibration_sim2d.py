"""Calibration against the real 2D laser: a pure rotation in a static world is undone."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ssw.robot import jackal
from ssw.scene import Box, Circle, RobotSpec, Scene, Wall
from ssw.sim2d import LaserConfig, World
from ssw.task.observation import MotionHistory, pool_scan

POOL_STEP = 1.5 * math.pi / 216


def test_rotation_in_place_history_equals_current_scan_except_rolled_in_beams():
    # Laser on the rotation axis so a pure rotation changes nothing but the beam angles.
    robot = dataclasses.replace(jackal(), laser_xyz=(0.0, 0.0, jackal().laser_xyz[2]))
    world = World(robot=robot, laser=LaserConfig(noise_std=0.0, dropout_prob=0.0))
    base = Scene(
        robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=(5.0, 0.0)),
        obstacles=(
            Circle(center=(2.0, 0.5), radius=0.4),
            Box(center=(-1.5, 2.0), size=(1.0, 0.6), yaw=0.3),
            Wall(start=(-4.0, -3.0), end=(4.0, -3.0), thickness=0.2),
            Circle(center=(-2.5, -1.0), radius=0.3),
            Wall(start=(4.0, -3.0), end=(4.0, 1.0), thickness=0.0),
            Wall(start=(-4.0, 3.0), end=(1.0, 3.0), thickness=0.1),
        ),
    )
    theta_now = 0.7
    shifts = (np.arange(40) % 13 - 6) * 7  # whole pooled beams, both directions, up to 42
    shifts[-1] = 0
    hist = MotionHistory(40, 216, max_range=10.0)
    rng = np.random.default_rng(0)
    for i, s in enumerate(shifts):
        scene = base.replace(
            robot=RobotSpec(start=(0.0, 0.0, theta_now + s * POOL_STEP), goal=(5, 0))
        )
        world.load(scene, rng)
        scans, poses = world.scans(), world.scan_poses()
        (hist.reset if i == 0 else hist.push)(scans[-1:], poses[-1:])
    current = pool_scan(scans[-1], 216)
    assert np.count_nonzero(current < 10.0) > 150  # the scene is visible
    feat = hist.feature()
    j = np.arange(216)
    for i, s in enumerate(shifts):
        src = j - s
        rolled_in = (src < 0) | (src > 215)
        assert np.all(feat[i, rolled_in] == 10.0)
        keep = ~rolled_in & (src != 215) & (j != 215)  # the 6-beam last window differs
        np.testing.assert_allclose(feat[i, keep], current[keep], atol=1e-4)
