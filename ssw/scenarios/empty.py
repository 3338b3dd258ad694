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
    """Draws of (start, direction) for the drawn distance before the exact fallback."""


def _fitting_segment(
    rng: np.random.Generator, dist: float, inner: float
) -> tuple[float, float, float, float]:
    """(sx, sy, gx, gy): a start-goal segment of length ``dist`` inside [-inner, inner]^2,
    drawn without rejection of the start: a direction whose extent fits (rejection over the
    direction only, then a diagonal), and the start uniform where the segment fits."""
    span = 2.0 * inner
    for _ in range(1000):
        phi = uniform(rng, -math.pi, math.pi)
        dx, dy = dist * math.cos(phi), dist * math.sin(phi)
        if abs(dx) <= span and abs(dy) <= span:
            break
    else:  # dist is near the diagonal: only the diagonals fit
        phi = math.pi / 4 + 0.5 * math.pi * int(rng.integers(4))
        dx, dy = dist * math.cos(phi), dist * math.sin(phi)
    sx = uniform(rng, max(-inner, -inner - dx), min(inner, inner - dx))
    sy = uniform(rng, max(-inner, -inner - dy), min(inner, inner - dy))
    gx, gy = min(max(sx + dx, -inner), inner), min(max(sy + dy, -inner), inner)
    if not math.isclose(math.hypot(gx - sx, gy - sy), dist, rel_tol=1e-6):
        raise GeneratorError(f"empty: no goal {dist:.2f} m away fits a {span:g} m room")
    return sx, sy, gx, gy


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
    else:  # a long goal in a small room (6 m room, 5.8 m goal: a few % of draws fit)
        sx, sy, gx, gy = _fitting_segment(rng, dist, inner)
    heading = uniform(rng, -math.pi, math.pi)
    return Scene(
        robot=RobotSpec(start=(sx, sy, heading), goal=(gx, gy)),
        bounds=(-half, -half, half, half),
        dt=cfg.dt,
        time_limit_s=cfg.time_limit_s,
        name=f"empty-{dist:.1f}m",
    )
