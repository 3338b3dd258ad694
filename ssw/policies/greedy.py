"""The paper's greedy laser baseline (Jin et al., Sec. V "Baselines").

"takes input of laser scan and mimics human intuition on reaching the target while avoiding
collisions locally ... apply 1D convolution window with laser scan and find the index having the
higher convoluted value with a p controller to turn the robot to the direction."

Implemented as:
1. the newest full frame becomes a *free-range profile* over candidate directions a_i (every
   ``direction_step``-th beam): how far the robot's disc (radius + ``margin_m``) can travel
   along a_i before it touches a laser hit, capped at ``range_cap_m`` (openness saturates
   there). Raw ranges would make a gap narrower than the robot look open and steer the robot
   into a gap's edge; the body-width profile is the same scan seen by a robot of that width.
   The profile is convolved with a box window ``window_rad`` wide (zero padding beyond the FOV,
   so the FOV edges count as blocked): ``open_i`` in metres;
2. if the goal is inside the FOV and the straight corridor (robot width + margin) toward it is
   free up to the goal, the target direction is the goal bearing (the "intuition" part);
   otherwise the target beam is ``argmax_i open_i / range_cap - bias * |a_i - bearing| / pi``
   (bearing clipped to the FOV when the goal is behind);
3. omega = k_p * (target direction), clipped to the robot's limit (a P controller);
4. v = v_max * clip((free_ahead - stop) / (slow - stop), 0, 1) * cos(target), where
   free_ahead is the free length of the straight corridor ahead [m]; v = 0 (turn in place)
   when the target is more than ``turn_in_place_rad`` off the heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from ssw.policies.laser_points import default_angles, default_range_max, scan_points
from ssw.robot import RobotModel, jackal


@dataclass(frozen=True)
class GreedyConfig:
    """Parameters of the greedy planner."""

    window_rad: float = 0.1  # width of the box convolution window (~6 deg) [rad]
    range_cap_m: float = 3.0  # ranges clipped to this before the convolution [m]
    bias: float = 0.6  # weight of |direction - goal bearing| / pi against openness / cap
    k_p: float = 2.5  # P gain: omega = k_p * target angle [1/s]
    v_max_mps: float = 1.0  # cruise speed [m/s]
    slow_dist_m: float = 1.5  # free corridor length at and beyond which v = v_max [m]
    stop_dist_m: float = 0.15  # free corridor length at and below which v = 0 [m]
    margin_m: float = 0.1  # corridor half-width = robot radius + margin [m]
    turn_in_place_rad: float = 0.8  # target further off than this: rotate in place [rad]
    direction_step: int = 3  # candidate directions every this many beams (0.75 deg)


def corridor_free_length(points: np.ndarray, direction: float, half_width: float) -> float:
    """How far the robot centre can move along ``direction`` before its disc of radius
    ``half_width`` touches one of ``points`` (robot frame, (P, 2)) [m]; inf if never."""
    if len(points) == 0:
        return math.inf
    c, s = math.cos(direction), math.sin(direction)
    along = points[:, 0] * c + points[:, 1] * s
    lateral = -points[:, 0] * s + points[:, 1] * c
    hit = (np.abs(lateral) < half_width) & (along > -half_width)
    if not np.any(hit):
        return math.inf
    back = np.sqrt(half_width**2 - lateral[hit] ** 2)
    return float(max(0.0, np.min(along[hit] - back)))


def free_range_profile(
    points: np.ndarray, directions: np.ndarray, half_width: float, cap: float
) -> np.ndarray:
    """``corridor_free_length`` for evenly spaced directions (D,) at once, capped at ``cap`` [m].

    A hit at range rho and angle alpha can only block directions within asin(half_width / rho)
    of alpha, so each hit visits just that band of directions."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    dirs = np.ascontiguousarray(directions, dtype=np.float64)
    return _free_profile(pts, dirs, half_width, cap)


@njit(cache=True)
def _free_profile(pts, dirs, hw, cap):  # pragma: no cover - compiled
    n = dirs.shape[0]
    out = np.full(n, cap)
    if n == 0:
        return out
    d0 = dirs[0]
    step = (dirs[n - 1] - d0) / (n - 1) if n > 1 else 1.0
    hw2 = hw * hw
    cs = np.cos(dirs)
    sn = np.sin(dirs)
    for j in range(pts.shape[0]):
        px = pts[j, 0]
        py = pts[j, 1]
        rho = math.sqrt(px * px + py * py)
        if rho - hw >= cap:
            continue
        alpha = math.atan2(py, px)
        band = math.pi if rho <= hw else math.asin(hw / rho)
        lo = max(0, int(math.ceil((alpha - band - d0) / step)))
        hi = min(n - 1, int(math.floor((alpha + band - d0) / step)))
        for i in range(lo, hi + 1):
            c = cs[i]
            s = sn[i]
            along = px * c + py * s
            if along + hw <= 0.0:
                continue
            lat = -px * s + py * c
            if lat * lat < hw2:
                d = along - math.sqrt(hw2 - lat * lat)
                if d < out[i]:
                    out[i] = d
    for i in range(n):
        if out[i] < 0.0:
            out[i] = 0.0
    return out


class GreedyPolicy:
    """Convolution-window greedy planner on the raw laser frame (not privileged)."""

    name = "greedy"
    privileged = False

    def __init__(
        self,
        cfg: GreedyConfig | None = None,
        robot: RobotModel | None = None,
        angles: np.ndarray | None = None,
        range_max: float | None = None,
    ):
        self.cfg = cfg or GreedyConfig()
        self.robot = robot or jackal()
        self.angles = np.asarray(angles, dtype=float) if angles is not None else None
        self.range_max = range_max
        self.last_target_rad = 0.0  # the chosen direction (robot frame), for tests/plots

    def reset(self, scene_info: dict[str, Any]) -> None:
        self.robot = scene_info.get("robot", self.robot) or self.robot
        self.last_target_rad = 0.0

    def _geometry(self, n: int) -> tuple[np.ndarray, float]:
        if self.angles is None or len(self.angles) != n:
            self.angles = default_angles(n)
        if self.range_max is None:
            self.range_max = default_range_max()
        return self.angles, self.range_max

    def directions(self, n_beams: int) -> np.ndarray:
        """Candidate directions [rad, robot frame]."""
        angles, _ = self._geometry(n_beams)
        return angles[:: self.cfg.direction_step] + self.robot.laser_yaw

    def open_profile(self, points: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """The convolved openness per candidate direction [m] (box mean of the free ranges)."""
        c = self.cfg
        free = free_range_profile(
            points, directions, self.robot.radius_m + c.margin_m, c.range_cap_m
        )
        step = (directions[-1] - directions[0]) / max(1, len(directions) - 1)
        w = max(1, int(round(c.window_rad / step)) | 1)  # odd width, centred
        half = w // 2
        padded = np.concatenate([np.zeros(half + 1), free, np.zeros(half)])
        csum = np.cumsum(padded)
        return (csum[w:] - csum[:-w]) / w

    def target_direction(
        self, ranges: np.ndarray, goal_dist: float, bearing: float, points: np.ndarray | None = None
    ) -> float:
        """The direction [rad, robot frame] the P controller turns to."""
        c, robot = self.cfg, self.robot
        if points is None:
            angles, range_max = self._geometry(len(ranges))
            points = scan_points(ranges, angles, robot, range_max)
        half_width = robot.radius_m + c.margin_m
        dirs = self.directions(len(ranges))
        if dirs[0] <= bearing <= dirs[-1]:
            if corridor_free_length(points, bearing, half_width) >= goal_dist:
                return bearing
        # Hits beyond the cap plus the half width cannot shorten a capped free range.
        near = points[np.hypot(points[:, 0], points[:, 1]) < c.range_cap_m + half_width]
        openness = self.open_profile(near, dirs) / c.range_cap_m
        b = float(np.clip(bearing, dirs[0], dirs[-1]))
        score = openness - c.bias * np.abs(dirs - b) / math.pi
        return float(dirs[int(np.argmax(score))])

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        c, robot = self.cfg, self.robot
        ranges = np.asarray(obs["raw_scan"], dtype=float)
        goal_dist, bearing = float(obs["goal"][0]), float(obs["goal"][1])
        angles, range_max = self._geometry(len(ranges))
        pts = scan_points(ranges, angles, robot, range_max)
        target = self.target_direction(ranges, goal_dist, bearing, pts)
        self.last_target_rad = target
        w = float(np.clip(c.k_p * target, -robot.max_w, robot.max_w))
        if abs(target) > c.turn_in_place_rad:
            return np.array([0.0, w])
        free = corridor_free_length(pts, 0.0, robot.radius_m + c.margin_m)
        scale = np.clip((free - c.stop_dist_m) / (c.slow_dist_m - c.stop_dist_m), 0.0, 1.0)
        v = min(c.v_max_mps, robot.max_v) * float(scale) * math.cos(target)
        return np.array([max(v, 0.0), w])
