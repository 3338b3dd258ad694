"""The paper's reward R = R_e + R_s + R_g (DESIGN.md §3), as pure functions of a WorldState.

- Ego-safety R_e: -10 on collision; -0.25 (1 - d / (r_i + 0.4)) when d < r_i + 0.4, where d is
  the distance from the robot CENTRE to the closest pedestrian/obstacle surface
  (= ``state.nearest_m + r_i``: the backends report clearances from the footprint); else 0.
- Social-safety R_s: every body (pedestrian or robot) has a zone, a rectangle in its own frame
  with x along its velocity: x in [0, r/2 + d_min + dt |v|], y in [-r, r] (d_min = 0.5 m,
  dt = 0.77 s). The robot's zone uses r_i and its signed forward speed v: along the heading
  for v >= 0, against it when reversing (length r_i/2 + d_min at v = 0). Pedestrians considered:
  the active ones within 5 m (centre distance); a violation: the robot's zone intersects the
  zone of a considered pedestrian moving faster than 0.1 m/s (exact separating-axis test;
  touching counts). R_s = -0.1 violations / considered, 0 when none is considered.
- Goal R_g: +10 on reaching (within the scene's goal tolerance, and no collision in the same
  step: a collision takes precedence, as in the outcome); else -0.01 ||p_t - p*|| / ||p_0 - p*||.

The ego policy is trained on R_e + R_g, the social policy on R_e + R_s + R_g; all three terms
are computed every step either way (the metrics need them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssw.task.kernels import count_social_violations
from ssw.types import WorldState

REWARD_MODES = ("ego", "social")


@dataclass(frozen=True)
class RewardConfig:
    """Reward constants (defaults: the paper)."""

    collision_reward: float = -10.0
    """R_e on a collision."""
    ego_margin_m: float = 0.4
    """Ego zone radius beyond the robot radius: the zone is a circle of r_i + ego_margin_m [m]."""
    ego_scale: float = 0.25
    """R_e = -ego_scale (1 - d / (r_i + ego_margin_m)) inside the ego zone."""
    social_d_min_m: float = 0.5
    """d_min: minimum safe headway of a social zone [m]."""
    social_horizon_s: float = 0.77
    """Delta t: look-ahead time that stretches a social zone with the speed [s]."""
    social_radius_m: float = 5.0
    """Only pedestrians within this centre distance of the robot are considered [m]."""
    moving_speed_mps: float = 0.1
    """A pedestrian counts for violations only when faster than this [m/s]."""
    social_scale: float = 0.1
    """R_s = -social_scale violations / considered."""
    goal_reward: float = 10.0
    """R_g on reaching the goal."""
    distance_scale: float = 0.01
    """R_g = -distance_scale ||p_t - p*|| / ||p_0 - p*|| while not reached."""

    def __post_init__(self) -> None:
        for name in ("ego_margin_m", "social_d_min_m", "social_radius_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"RewardConfig.{name} must be > 0, got {getattr(self, name)}")
        for name in ("social_horizon_s", "moving_speed_mps"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"RewardConfig.{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class RewardTerms:
    """One step's reward parts and the events behind them."""

    ego: float  # R_e
    social: float  # R_s
    goal: float  # R_g
    total: float  # R_e + R_g (ego mode) or R_e + R_s + R_g (social mode)
    ego_violation: bool  # collision or inside the ego zone
    social_violations: int  # pedestrians whose zone the robot's zone intersects
    considered: int  # pedestrians within social_radius_m
    reached: bool  # goal reached (and no collision)


# --------------------------------------------------------------------------- ego-safety


def ego_reward(state: WorldState, cfg: RewardConfig = RewardConfig()) -> tuple[float, bool]:
    """(R_e, ego-zone violation) of ``state``."""
    if state.collision:
        return cfg.collision_reward, True
    r_zone = state.robot_radius + cfg.ego_margin_m
    d = state.nearest_m + state.robot_radius  # robot centre to the closest surface [m]
    if d < r_zone:
        return -cfg.ego_scale * (1.0 - d / r_zone), True
    return 0.0, False


# --------------------------------------------------------------------------- social-safety


def zone_length(radius: Any, speed: Any, cfg: RewardConfig = RewardConfig()) -> Any:
    """Length [m] of a social zone along the body's velocity: r/2 + d_min + dt |v|."""
    return 0.5 * np.asarray(radius) + cfg.social_d_min_m + cfg.social_horizon_s * np.abs(speed)


def social_zone(
    position: Any, heading: Any, speed: Any, radius: Any, cfg: RewardConfig = RewardConfig()
) -> np.ndarray:
    """Corners (..., 4, 2) [m] of social zones, counter-clockwise.

    A zone is x in [0, r/2 + d_min + dt |speed|], y in [-r, r] in the body frame whose x axis
    points along ``heading`` [rad] from ``position`` (..., 2) [m].
    """
    p = np.asarray(position, dtype=np.float64)
    h = np.asarray(heading, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    length = zone_length(r, speed, cfg)
    u = np.stack([np.cos(h), np.sin(h)], axis=-1)  # along the velocity
    n = np.stack([-u[..., 1], u[..., 0]], axis=-1)  # to the left
    fwd = length[..., None] * u
    side = r[..., None] * n
    return np.stack([p - side, p + fwd - side, p + fwd + side, p + side], axis=-2)


def rectangles_intersect(a: np.ndarray, b: np.ndarray) -> Any:
    """Exact separating-axis test between rectangles given by their corners in order.

    ``a`` (..., 4, 2) and ``b`` (..., 4, 2) broadcast against each other; returns bool (...).
    The candidate axes are the two edge directions of each rectangle (edge normals of a
    rectangle are its other edge's direction). Closed sets: touching rectangles intersect.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = np.broadcast_arrays(a, b)
    axes = np.concatenate([a[..., 1:3, :] - a[..., 0:2, :], b[..., 1:3, :] - b[..., 0:2, :]], -2)
    # Projections (..., 4 axes, 4 corners).
    pa = np.einsum("...kd,...cd->...kc", axes, a)
    pb = np.einsum("...kd,...cd->...kc", axes, b)
    overlap = (pa.max(-1) >= pb.min(-1)) & (pb.max(-1) >= pa.min(-1))
    return overlap.all(-1)


def robot_zone(state: WorldState, cfg: RewardConfig = RewardConfig()) -> np.ndarray:
    """The robot's social zone (4, 2): along its velocity (heading, or reversed when v < 0)."""
    v = float(state.velocity[0])
    heading = float(state.pose[2]) + (math.pi if v < 0.0 else 0.0)
    return social_zone(state.pose[:2], heading, abs(v), state.robot_radius, cfg)


def social_violations(
    state: WorldState, cfg: RewardConfig = RewardConfig()
) -> tuple[int, int, np.ndarray]:
    """(violations, pedestrians considered, (N,) bool mask of violating pedestrians).

    Compiled (``ssw.task.kernels.count_social_violations``); equal to testing ``robot_zone``
    against each moving pedestrian's ``social_zone`` with ``rectangles_intersect``.
    """
    n = len(state.ped_radius)
    mask = np.zeros(n, dtype=np.bool_)
    if n == 0:
        return 0, 0, mask
    v = float(state.velocity[0])
    heading = float(state.pose[2]) + (math.pi if v < 0.0 else 0.0)
    k, considered = count_social_violations(
        float(state.pose[0]),
        float(state.pose[1]),
        heading,
        abs(v),
        float(state.robot_radius),
        np.ascontiguousarray(state.ped_pos, dtype=np.float64),
        np.ascontiguousarray(state.ped_vel, dtype=np.float64),
        np.ascontiguousarray(state.ped_radius, dtype=np.float64),
        np.ascontiguousarray(state.ped_active, dtype=np.bool_),
        cfg.social_d_min_m,
        cfg.social_horizon_s,
        cfg.social_radius_m**2,
        cfg.moving_speed_mps,
        mask,
    )
    return int(k), int(considered), mask


def social_reward(state: WorldState, cfg: RewardConfig = RewardConfig()) -> tuple[float, int, int]:
    """(R_s, violations, pedestrians considered) of ``state``."""
    k, n, _ = social_violations(state, cfg)
    if k == 0:
        return 0.0, 0, n
    return -cfg.social_scale * k / n, k, n


# --------------------------------------------------------------------------- goal


def goal_reward(
    state: WorldState,
    goal: Any,
    start_distance_m: float,
    goal_tolerance_m: float,
    cfg: RewardConfig = RewardConfig(),
) -> tuple[float, bool]:
    """(R_g, reached). Reaching needs no collision in the same step (collision wins).

    ``start_distance_m`` = ||p_0 - p*||; it is floored at the goal tolerance so a start next to
    the goal cannot blow the distance term up.
    """
    dist = math.hypot(float(state.pose[0]) - float(goal[0]), float(state.pose[1]) - float(goal[1]))
    if dist <= goal_tolerance_m and not state.collision:
        return cfg.goal_reward, True
    return -cfg.distance_scale * dist / max(start_distance_m, goal_tolerance_m), False


# --------------------------------------------------------------------------- total


def compute_reward(
    state: WorldState,
    goal: Any,
    start_distance_m: float,
    goal_tolerance_m: float,
    mode: str = "social",
    cfg: RewardConfig = RewardConfig(),
) -> RewardTerms:
    """All reward terms of ``state``; ``total`` follows ``mode`` ("ego" or "social")."""
    if mode not in REWARD_MODES:
        raise ValueError(f"unknown reward mode {mode!r}; valid: {', '.join(REWARD_MODES)}")
    r_e, ego_violation = ego_reward(state, cfg)
    r_s, k, n = social_reward(state, cfg)
    r_g, reached = goal_reward(state, goal, start_distance_m, goal_tolerance_m, cfg)
    total = r_e + r_g + (r_s if mode == "social" else 0.0)
    return RewardTerms(
        ego=r_e,
        social=r_s,
        goal=r_g,
        total=total,
        ego_violation=ego_violation,
        social_violations=k,
        considered=n,
        reached=reached,
    )
