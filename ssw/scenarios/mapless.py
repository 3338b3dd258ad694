"""``mapless``: random static maps for the path-planning task (the paper's task 1).

A map is a random number of circles, oriented boxes and convex polygons of random size, plus
(by chance) free-standing walls, a corridor along the start-goal line (its side walls may
have a door-sized gap) and walls along the bounds. Obstacles keep at least
``r_i + start_clearance_m`` from the robot start and the goal; the goal must be reachable from
the start for a disc of radius ``r_i + reach_margin_m`` (``ssw.scenarios.reachability``), and
maps that fail are drawn again. ``fixed_target`` gives the paper's Table 1 protocol: start
(0, 0, 0), goal (5, 0), a new random map per seed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ssw.geometry.shapes import StaticMap, point_obstacle_distance
from ssw.scenarios.common import (
    GeneratorError,
    check_range,
    choice,
    convex_hull,
    integer,
    robot_radius,
    uniform,
)
from ssw.scenarios.reachability import is_reachable
from ssw.scene import Box, Circle, Obstacle, Polygon, RobotSpec, Scene, Wall


@dataclass(frozen=True)
class ObstacleConfig:
    """How random static obstacles are drawn (shared by ``mapless`` and ``combined``)."""

    n_obstacles_min: int = 3
    """Fewest circles/boxes/polygons (walls not counted)."""
    n_obstacles_max: int = 12
    """Most circles/boxes/polygons (drawn uniformly in [min, max])."""
    size_min_m: float = 0.15
    """Smallest obstacle size: circle radius, half the longer box side, polygon radius [m]."""
    size_max_m: float = 0.8
    """Largest obstacle size [m]."""
    shape_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Relative chances of circle, box and convex polygon."""
    polygon_vertices_max: int = 7
    """Most polygon vertices drawn before taking the convex hull (at least 3 remain)."""
    p_walls: float = 0.5
    """Chance that the map has free-standing walls."""
    n_walls_max: int = 3
    """Most free-standing walls (1..n_walls_max when there are any)."""
    wall_length_min_m: float = 1.0
    """Shortest free-standing wall [m]."""
    wall_length_max_m: float = 4.0
    """Longest free-standing wall [m]."""
    wall_thickness_min_m: float = 0.05
    """Thinnest wall [m]."""
    wall_thickness_max_m: float = 0.3
    """Thickest wall [m]."""
    p_corridor: float = 0.2
    """Chance of a corridor: two walls parallel to the start-goal line on either side of it."""
    corridor_width_min_m: float = 1.6
    """Narrowest corridor (between the wall centre lines) [m]."""
    corridor_width_max_m: float = 3.0
    """Widest corridor [m]."""
    p_corridor_gap: float = 0.5
    """Chance that each corridor wall has a gap (a door) somewhere along it."""
    p_bound_walls: float = 0.5
    """Chance of walls along the four edges of the bounds."""
    height_min_m: float = 0.5
    """Lowest obstacle height [m] (above the laser's 0.30 m, so the laser sees it)."""
    height_max_m: float = 2.0
    """Tallest obstacle height [m]."""
    start_clearance_m: float = 0.3
    """Obstacles keep at least r_i + this from the robot start and the goal [m]."""
    region_margin_m: float = 0.2
    """Obstacle centres keep this far inside the sampling region [m]."""
    place_tries: int = 100
    """Draws per obstacle before the whole map is drawn again."""

    def check(self) -> None:
        check_range("n_obstacles", self.n_obstacles_min, self.n_obstacles_max, ge=0)
        check_range("size_m", self.size_min_m, self.size_max_m, ge=1e-3)
        check_range("wall_length_m", self.wall_length_min_m, self.wall_length_max_m, ge=1e-3)
        check_range(
            "wall_thickness_m", self.wall_thickness_min_m, self.wall_thickness_max_m, ge=0.0
        )
        check_range("corridor_width_m", self.corridor_width_min_m, self.corridor_width_max_m)
        check_range("height_m", self.height_min_m, self.height_max_m, ge=1e-3)
        if self.polygon_vertices_max < 3:
            raise ValueError("polygon_vertices_max: must be >= 3")


@dataclass(frozen=True)
class MaplessConfig:
    """Configuration of the ``mapless`` generator."""

    fixed_target: bool = False
    """The paper's Table 1 protocol: start (0, 0, 0) and goal (5, 0); only the map is random."""
    map_size_m: float = 10.0
    """Side of the square map [m], centred on the start-goal midpoint."""
    goal_min_m: float = 3.0
    """Smallest start-goal distance [m] (ignored with fixed_target)."""
    goal_max_m: float = 6.0
    """Largest start-goal distance [m] (ignored with fixed_target)."""
    start_jitter_m: float = 1.0
    """The start is drawn uniformly in a square of this half-size around the origin [m]."""
    heading_noise_rad: float = math.pi
    """Start heading = direction to the goal + U(-noise, noise) [rad] (pi: uniform)."""
    obstacles: ObstacleConfig = field(default_factory=ObstacleConfig)
    """The obstacle distribution."""
    robot_radius_m: float | None = None
    """r_i [m]; None: the Jackal's, from its URDF."""
    reach_margin_m: float = 0.05
    """The reachability check uses a disc of r_i + this [m]."""
    grid_cell_m: float = 0.05
    """Occupancy-grid cell of the reachability check [m]."""
    time_limit_s: float = 25.0
    """Episode time limit [s]."""
    dt: float = 0.05
    """Control step [s]."""
    max_tries: int = 100
    """Maps drawn before giving up (GeneratorError)."""


# --------------------------------------------------------------------------- obstacle sampling


def _height(cfg: ObstacleConfig, rng: np.random.Generator) -> float:
    return uniform(rng, cfg.height_min_m, cfg.height_max_m)


def sample_shape(
    cfg: ObstacleConfig, rng: np.random.Generator, center: Sequence[float]
) -> Obstacle:
    """One circle, box or convex polygon centred at ``center``."""
    kind = choice(rng, ("circle", "box", "polygon"), cfg.shape_weights)
    s = uniform(rng, cfg.size_min_m, cfg.size_max_m)
    cx, cy = float(center[0]), float(center[1])
    if kind == "circle":
        return Circle(center=(cx, cy), radius=s, height=_height(cfg, rng))
    if kind == "box":
        size = (2.0 * s, 2.0 * s * uniform(rng, 0.3, 1.0))
        return Box(
            center=(cx, cy), size=size, yaw=uniform(rng, 0.0, math.pi), height=_height(cfg, rng)
        )
    while True:  # hull of >= 3 points on a jittered circle; almost never repeats
        n = integer(rng, 3, cfg.polygon_vertices_max)
        ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
        rad = s * rng.uniform(0.5, 1.0, n)
        hull = convex_hull(np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], axis=1))
        if len(hull) >= 3 and _area(hull) > 0.05 * s * s:
            break
    return Polygon(vertices=tuple(map(tuple, hull.tolist())), height=_height(cfg, rng))


def _area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _clear(ob: Obstacle, keep_clear: Sequence[Sequence[float]], clearance: float) -> bool:
    return all(point_obstacle_distance(p, ob) >= clearance for p in keep_clear)


def _wall(cfg: ObstacleConfig, rng: np.random.Generator, a, b) -> Wall:
    return Wall(
        start=(float(a[0]), float(a[1])),
        end=(float(b[0]), float(b[1])),
        thickness=uniform(rng, cfg.wall_thickness_min_m, cfg.wall_thickness_max_m),
        height=_height(cfg, rng),
    )


def bound_walls(bounds: Sequence[float], thickness: float = 0.1, height: float = 1.0) -> list[Wall]:
    """Four walls just inside the edges of ``bounds``, meeting at the corners."""
    x0, y0, x1, y1 = (float(b) for b in bounds)
    h = 0.5 * thickness
    return [
        Wall(start=(x0, y0 + h), end=(x1, y0 + h), thickness=thickness, height=height),
        Wall(start=(x1 - h, y0), end=(x1 - h, y1), thickness=thickness, height=height),
        Wall(start=(x1, y1 - h), end=(x0, y1 - h), thickness=thickness, height=height),
        Wall(start=(x0 + h, y1), end=(x0 + h, y0), thickness=thickness, height=height),
    ]


def _corridor(
    cfg: ObstacleConfig, rng: np.random.Generator, start: Sequence[float], goal: Sequence[float]
) -> list[Wall]:
    a, b = np.asarray(start[:2], dtype=float), np.asarray(goal[:2], dtype=float)
    d = float(np.hypot(*(b - a)))
    u = (b - a) / d
    n = np.array([-u[1], u[0]])
    mid = 0.5 * (a + b) + u * uniform(rng, -0.5, 0.5)
    half_len = 0.5 * (d + uniform(rng, 1.0, 3.0))
    half_w = 0.5 * uniform(rng, cfg.corridor_width_min_m, cfg.corridor_width_max_m)
    walls = []
    for side in (-1.0, 1.0):
        p0 = mid - half_len * u + side * half_w * n
        p1 = mid + half_len * u + side * half_w * n
        if rng.random() < cfg.p_corridor_gap:
            gap = uniform(rng, 0.8, 1.5)
            t = uniform(rng, 0.2, 0.8) * (2 * half_len - gap)
            q0, q1 = p0 + t * u, p0 + (t + gap) * u
            walls += [_wall(cfg, rng, p0, q0), _wall(cfg, rng, q1, p1)]
        else:
            walls.append(_wall(cfg, rng, p0, p1))
    return walls


def sample_obstacles(
    cfg: ObstacleConfig,
    rng: np.random.Generator,
    region: Sequence[float],
    bounds: Sequence[float],
    keep_clear: Sequence[Sequence[float]],
    robot_radius_m: float,
) -> list[Obstacle] | None:
    """Obstacles with centres in ``region`` (xmin, ymin, xmax, ymax), clear of ``keep_clear``.

    ``keep_clear`` = [start, goal]; every obstacle keeps r_i + start_clearance_m from both (and
    the corridor runs along start -> goal). None when an obstacle found no place in
    ``place_tries`` draws (the caller draws the map again).
    """
    cfg.check()
    clearance = robot_radius_m + cfg.start_clearance_m
    x0, y0, x1, y1 = region
    m = cfg.region_margin_m
    obstacles: list[Obstacle] = []
    if rng.random() < cfg.p_bound_walls:
        obstacles += bound_walls(bounds, height=_height(cfg, rng))
    if len(keep_clear) >= 2 and rng.random() < cfg.p_corridor:
        walls = _corridor(cfg, rng, keep_clear[0], keep_clear[1])
        if all(_clear(w, keep_clear, clearance) for w in walls):  # else: a too narrow corridor
            obstacles += walls
    if rng.random() < cfg.p_walls:
        for _ in range(integer(rng, 1, cfg.n_walls_max)):
            for _ in range(cfg.place_tries):
                c = np.array([uniform(rng, x0 + m, x1 - m), uniform(rng, y0 + m, y1 - m)])
                # half of the walls axis-aligned, like rooms; the others at any angle
                yaw = (
                    0.5 * math.pi * integer(rng, 0, 1)
                    if rng.random() < 0.5
                    else uniform(rng, 0.0, math.pi)
                )
                half = 0.5 * uniform(rng, cfg.wall_length_min_m, cfg.wall_length_max_m)
                e = half * np.array([math.cos(yaw), math.sin(yaw)])
                wall = _wall(cfg, rng, c - e, c + e)
                if _clear(wall, keep_clear, clearance):
                    obstacles.append(wall)
                    break
            else:
                return None
    for _ in range(integer(rng, cfg.n_obstacles_min, cfg.n_obstacles_max)):
        for _ in range(cfg.place_tries):
            c = (uniform(rng, x0 + m, x1 - m), uniform(rng, y0 + m, y1 - m))
            ob = sample_shape(cfg, rng, c)
            if _clear(ob, keep_clear, clearance):
                obstacles.append(ob)
                break
        else:
            return None
    return obstacles


# --------------------------------------------------------------------------- generator


def _edge_distance(bounds: Sequence[float], points: Sequence[Sequence[float]]) -> float:
    x0, y0, x1, y1 = bounds
    return min(min(p[0] - x0, x1 - p[0], p[1] - y0, y1 - p[1]) for p in points)


def generate(cfg: MaplessConfig, rng: np.random.Generator) -> Scene:
    """A random static map with a reachable goal (see the module doc)."""
    check_range("goal_min_m/goal_max_m", cfg.goal_min_m, cfg.goal_max_m, ge=0.0)
    r_i = robot_radius(cfg.robot_radius_m)
    half = 0.5 * cfg.map_size_m
    for _ in range(cfg.max_tries):
        if cfg.fixed_target:
            start, goal = (0.0, 0.0, 0.0), (5.0, 0.0)
        else:
            j = cfg.start_jitter_m
            sx, sy = uniform(rng, -j, j), uniform(rng, -j, j)
            dist = uniform(rng, cfg.goal_min_m, cfg.goal_max_m)
            phi = uniform(rng, -math.pi, math.pi)
            goal = (sx + dist * math.cos(phi), sy + dist * math.sin(phi))
            heading = phi + uniform(rng, -cfg.heading_noise_rad, cfg.heading_noise_rad)
            start = (sx, sy, float(math.atan2(math.sin(heading), math.cos(heading))))
        mx, my = 0.5 * (start[0] + goal[0]), 0.5 * (start[1] + goal[1])
        bounds = (mx - half, my - half, mx + half, my + half)
        if _edge_distance(bounds, [start, goal]) < r_i + cfg.obstacles.start_clearance_m:
            raise ValueError(f"map_size_m {cfg.map_size_m:g} too small for the start-goal distance")
        obstacles = sample_obstacles(cfg.obstacles, rng, bounds, bounds, [start[:2], goal], r_i)
        if obstacles is None:
            continue
        smap = StaticMap.from_obstacles(obstacles)
        if is_reachable(smap, bounds, start[:2], goal, r_i + cfg.reach_margin_m, cfg.grid_cell_m):
            return Scene(
                robot=RobotSpec(start=start, goal=goal),
                obstacles=tuple(obstacles),
                bounds=bounds,
                dt=cfg.dt,
                time_limit_s=cfg.time_limit_s,
                name=f"mapless-{len(obstacles)}{'-fixed' if cfg.fixed_target else ''}",
            )
    raise GeneratorError(f"mapless: no connected map in {cfg.max_tries} tries")
