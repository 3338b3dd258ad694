"""``combined``: random static obstacles and a crowd at once (the paper's task 3).

The robot's path and the crowd scenario are drawn as in ``crowd``; static obstacles (as in
``mapless``, fewer by default) are drawn with centres in the crowd area grown by
``obstacle_margin_m``, clear of the robot start and goal; the goal must be reachable around
them; then the pedestrians are placed with their starts and waypoints in free space
(``radius + ped_gap_m`` from every obstacle).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ssw.geometry.shapes import StaticMap
from ssw.scenarios.common import GeneratorError, robot_radius
from ssw.scenarios.crowd import (
    CrowdConfig,
    crowd_bounds,
    draw_scenario,
    robot_frame,
    sample_pedestrians,
)
from ssw.scenarios.mapless import ObstacleConfig, sample_obstacles
from ssw.scenarios.reachability import is_reachable
from ssw.scene import Scene


def _default_obstacles() -> ObstacleConfig:
    return ObstacleConfig(
        n_obstacles_min=2,
        n_obstacles_max=8,
        size_max_m=0.6,
        p_walls=0.3,
        n_walls_max=2,
        wall_length_max_m=3.0,
        p_corridor=0.1,
        p_bound_walls=0.0,
    )


@dataclass(frozen=True)
class CombinedConfig:
    """Configuration of the ``combined`` generator."""

    crowd: CrowdConfig = field(default_factory=CrowdConfig)
    """The crowd (scenario, N, pedestrian distribution, robot path, time limit, dt)."""
    obstacles: ObstacleConfig = field(default_factory=_default_obstacles)
    """The static obstacles (defaults: 2-8 smaller obstacles, fewer walls, no bound walls)."""
    obstacle_margin_m: float = 1.0
    """Obstacle centres lie in the crowd area grown by this on every side [m]."""
    robot_radius_m: float | None = None
    """r_i [m]; None: the Jackal's, from its URDF."""
    reach_margin_m: float = 0.05
    """The reachability check uses a disc of r_i + this [m]."""
    grid_cell_m: float = 0.05
    """Occupancy-grid cell of the reachability check [m]."""
    max_tries: int = 100
    """Scenes drawn before giving up (GeneratorError)."""


def generate(cfg: CombinedConfig, rng: np.random.Generator) -> Scene:
    """Obstacles + crowd with a reachable goal (see the module doc)."""
    cc = cfg.crowd
    cc.check()
    cfg.obstacles.check()
    scenario = draw_scenario(cc, rng)
    bounds = crowd_bounds(cc)
    r_i = robot_radius(cfg.robot_radius_m)
    g = 0.5 * cc.area_size_m + cfg.obstacle_margin_m
    region = (-g, -g, g, g)
    for _ in range(cfg.max_tries):
        frame, robot = robot_frame(cc, rng)
        start, goal = robot.start[:2], robot.goal
        obstacles = sample_obstacles(cfg.obstacles, rng, region, bounds, [start, goal], r_i)
        if obstacles is None:
            continue
        smap = StaticMap.from_obstacles(obstacles)
        if not is_reachable(smap, bounds, start, goal, r_i + cfg.reach_margin_m, cfg.grid_cell_m):
            continue
        peds = sample_pedestrians(cc, rng, frame, robot, scenario, smap, bounds)
        if peds is None:
            continue
        return Scene(
            robot=robot,
            obstacles=tuple(obstacles),
            pedestrians=tuple(peds),
            bounds=bounds,
            dt=cc.dt,
            time_limit_s=cc.time_limit_s,
            name=f"combined-{scenario}-{cc.n_pedestrians}-{len(obstacles)}",
        )
    raise GeneratorError(f"combined: no valid scene in {cfg.max_tries} tries")
