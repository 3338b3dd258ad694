"""Shared helpers of the baseline tests: closed-loop episodes in the env and in the 2D world."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from ssw.robot import jackal
from ssw.scene import RobotSpec, Scene, Wall


def env_episode(env: Any, policy: Any, seed: int) -> tuple[str, list[np.ndarray], float]:
    """Run one episode of ``policy`` in a gymnasium env (action_mode="vw").

    Returns the outcome string, the robot poses (after reset and after each step) and the time.
    """
    obs, info = env.reset(seed=seed)
    base = env.unwrapped
    policy.reset({"scene": base.scene, "robot": jackal(), "dt": base.scene.dt})
    poses = [base.state.pose.copy()]
    while True:
        o = dict(obs)
        o["raw_scan"] = info["raw_scan"]
        if policy.privileged:
            o["state"] = base.state
        obs, _, term, trunc, info = env.step(np.asarray(policy.act(o), dtype=np.float32))
        poses.append(base.state.pose.copy())
        if term or trunc:
            return info["outcome"], poses, float(base.state.t)


def wall_scene(
    wall_x: float,
    gap: tuple[float, float] | None,
    goal: tuple[float, float],
    half_length: float = 6.0,
    time_limit_s: float = 20.0,
) -> Scene:
    """Robot at the origin facing +x; a wall across x = wall_x from y = -half_length to
    +half_length, with an opening between gap = (y0, y1) if given."""
    if gap is None:
        walls = (Wall((wall_x, -half_length), (wall_x, half_length), thickness=0.1),)
    else:
        walls = (
            Wall((wall_x, -half_length), (wall_x, gap[0]), thickness=0.1),
            Wall((wall_x, gap[1]), (wall_x, half_length), thickness=0.1),
        )
    return Scene(
        robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=goal),
        obstacles=walls,
        time_limit_s=time_limit_s,
        name="wall",
    )


def analytic_wall_scan(
    wall_x: float,
    gap: tuple[float, float] | None,
    angles: np.ndarray,
    range_max: float = 10.0,
    span: tuple[float, float] = (-math.inf, math.inf),
) -> np.ndarray:
    """Exact ranges from the Jackal's laser (robot at the origin, heading 0) to an ideal wall
    x = wall_x spanning span[0] < y < span[1], open where gap[0] < y < gap[1]; no return ->
    range_max."""
    lx = jackal().laser_xyz[0]
    c = np.cos(angles)
    with np.errstate(divide="ignore"):
        t = np.where(c > 1e-9, (wall_x - lx) / c, math.inf)
    y = t * np.sin(angles)
    hit = np.isfinite(t) & (t <= range_max) & (y > span[0]) & (y < span[1])
    if gap is not None:
        hit &= ~((y > gap[0]) & (y < gap[1]))
    return np.where(hit, t, range_max).astype(np.float32)


@pytest.fixture
def angles() -> np.ndarray:
    from ssw.sim2d import LaserConfig

    return LaserConfig().angles()


@pytest.fixture
def run_env_episode():
    return env_episode


@pytest.fixture
def make_wall_scene():
    return wall_scene


@pytest.fixture
def wall_scan():
    return analytic_wall_scan
