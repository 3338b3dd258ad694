"""``empty``: an empty room, a random start heading and a goal 3-6 m away (learnability tests)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssw.scenarios.common import GeneratorError, check_range, uniform
from ssw.scene import RobotSpec, Scene


@dataclass(frozen=True)
class EmptyConfig:
    """Configuration of the ``empty`` generator."""

    room_size_m: float = 8.0
    """Side of the square room [m]; the bounds are centred on the origin. No walls, no obstacles."""
    goal_min_m: float = 3.0
    """Smallest start-goal distance [m]."""
    goal_max_m: float = 6.0
    """Largest start-goal distance [m] (drawn uniformly in [goal_min_m, goal_max_m])."""
    edge_margin_m: float = 0.5
    """Start and goal keep at least this distance from the room's edges [m]."""
    time_limit_s: float = 25.0
    """Episode time limit [s]."""
    dt: float = 0.05
    """Control step [s]."""
    max_tries: int = 200
    """Draws of (start, direction) for the drawn distance before giving up."""


def generate(cfg: EmptyConfig, rng: np.random.Generator) -> Scene:
    """An empty room: start uniform in the room, heading uniform, goal at a uniform distance."""
    check_range("goal_min_m/goal_max_m", cfg.goal_min_m, cfg.goal_max_m, ge=0.0)
    half = 0.5 * cfg.room_size_m
    inner = half - cfg.edge_margin_m
    if inner <= 0 or cfg.goal_max_m > 2 * math.sqrt(2) * inner:
        raise ValueError(
            f"room_size_m {cfg.room_size_m:g} too small for goal_max_m {cfg.goal_max_m:g}"
        )
    dist = uniform(rng, cfg.goal_min_m, cfg.goal_max_m)
    for _ in range(cfg.max_tries):
        sx, sy = uniform(rng, -inner, inner), uniform(rng, -inner, inner)
        phi = uniform(rng, -math.pi, math.pi)
        gx, gy = sx + dist * math.cos(phi), sy + dist * math.sin(phi)
        if abs(gx) <= inner and abs(gy) <= inner:
            break
    else:
        raise GeneratorError(f"empty: no goal {dist:.2f} m away fits in {cfg.max_tries} tries")
    heading = uniform(rng, -math.pi, math.pi)
    return Scene(
        robot=RobotSpec(start=(sx, sy, heading), goal=(gx, gy)),
        bounds=(-half, -half, half, half),
        dt=cfg.dt,
        time_limit_s=cfg.time_limit_s,
        name=f"empty-{dist:.1f}m",
    )
