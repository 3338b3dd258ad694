"""StraightPolicy: drive straight at the goal, turning in place when the bearing is large.

A reference that ignores every obstacle and pedestrian; it only reads ``obs["goal"]``. The
crowd baselines must beat it in success (a robot that does not avoid anyone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssw.robot import RobotModel, jackal


@dataclass(frozen=True)
class StraightConfig:
    """Parameters of the straight-to-goal reference."""

    speed_mps: float = 1.0  # cruise speed [m/s] (the CADRL preferred speed, for a fair reference)
    k_turn: float = 3.0  # P gain omega = k_turn * bearing [1/s]
    turn_in_place_rad: float = 0.6  # |bearing| above this: v = 0, rotate in place [rad]


class StraightPolicy:
    """omega = k * bearing; v = speed * cos(bearing) when |bearing| is small, else 0."""

    name = "straight"
    privileged = False

    def __init__(self, cfg: StraightConfig | None = None, robot: RobotModel | None = None):
        self.cfg = cfg or StraightConfig()
        self.robot = robot or jackal()

    def reset(self, scene_info: dict[str, Any]) -> None:
        self.robot = scene_info.get("robot", self.robot) or self.robot

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        bearing = float(obs["goal"][1])
        c, r = self.cfg, self.robot
        w = float(np.clip(c.k_turn * bearing, -r.max_w, r.max_w))
        v = 0.0 if abs(bearing) > c.turn_in_place_rad else c.speed_mps * math.cos(bearing)
        return np.array([min(v, r.max_v), w])
