"""Laser frame -> obstacle points in the robot frame, shared by the laser baselines.

The raw scan is the newest full 1081-beam frame (``obs["raw_scan"]``), beams at
``ssw.sim2d.LaserConfig().angles()`` in the laser frame, which sits at ``robot.laser_xyz``
(x, y) with ``robot.laser_yaw`` in base_link.
"""

from __future__ import annotations

import math

import numpy as np

from ssw.robot import RobotModel

#: The Hokuyo UTM-30LX defaults of ssw.sim2d.LaserConfig (270 deg, 1081 beams, 0.1-10 m).
DEFAULT_FOV_RAD = 1.5 * math.pi
DEFAULT_N_BEAMS = 1081
DEFAULT_RANGE_MAX = 10.0
DEFAULT_RANGE_MIN = 0.1


def default_angles(n_beams: int = DEFAULT_N_BEAMS) -> np.ndarray:
    """Beam angles [rad] in the laser frame, from ssw.sim2d.LaserConfig when it has n_beams."""
    try:
        from ssw.sim2d import LaserConfig
    except ImportError:  # pragma: no cover - sim2d is part of the package
        LaserConfig = None  # noqa: N806
    if LaserConfig is not None:
        ang = np.asarray(LaserConfig().angles(), dtype=float)
        if len(ang) == n_beams:
            return ang
    return np.linspace(-DEFAULT_FOV_RAD / 2, DEFAULT_FOV_RAD / 2, n_beams)


def default_range_max() -> float:
    try:
        from ssw.sim2d import LaserConfig

        return float(LaserConfig().range_max)
    except ImportError:  # pragma: no cover
        return DEFAULT_RANGE_MAX


def scan_points(
    ranges: np.ndarray,
    angles: np.ndarray,
    robot: RobotModel,
    range_max: float,
    max_dist_m: float | None = None,
) -> np.ndarray:
    """Hit points (P, 2) in the robot frame [m].

    Beams at or beyond ``0.999 * range_max`` (no return), non-finite or below the minimum
    range (dropouts) are dropped; ``max_dist_m`` also drops hits farther than that from the
    laser (the ROS costmap's obstacle_range).
    """
    r = np.asarray(ranges, dtype=float)
    keep = np.isfinite(r) & (r >= DEFAULT_RANGE_MIN) & (r < 0.999 * range_max)
    if max_dist_m is not None:
        keep &= r <= max_dist_m
    r, a = r[keep], angles[keep] + robot.laser_yaw
    lx, ly = robot.laser_xyz[0], robot.laser_xyz[1]
    return np.stack([lx + r * np.cos(a), ly + r * np.sin(a)], axis=1)
