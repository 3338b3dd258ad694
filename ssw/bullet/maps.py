"""The three Gazebo-style maps of the mapless path-planning validation (the paper's Fig. 7).

``assets/maps/map1.json`` ... ``map3.json`` are Scene files (12 x 12 m rooms, walls 1 m
high, obstacles 0.6-1.2 m, all above the laser plane at 0.30 m). Map 1 is a room split by two
walls with three passages; map 2 blocks the upper passage of the second wall and adds
obstacles; map 3 also narrows the two remaining passages and adds more obstacles (convex
polygons among them). See ``assets/maps/README.md`` for the layout.

Two modes, as in the paper:

- fixed target: ``load_map(name)`` - the start and goal stored in the file;
- random target: ``random_target(scene, rng)`` - the same map with a goal drawn uniformly in
  the free space, at least ``min_distance_m`` from the start, ``clearance_m`` clear of every
  obstacle and reachable from the start for the robot's footprint (the scenario generators'
  occupancy-grid check). ``map_scenes(name, n, seed)`` gives n of them, reproducibly.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ssw.assets import asset_path
from ssw.geometry.shapes import StaticMap
from ssw.robot import jackal
from ssw.scenarios.reachability import is_reachable
from ssw.scene import RobotSpec, Scene, SceneError

MAP_NAMES = ("map1", "map2", "map3")


def map_path(name: str) -> Path:
    """Path of a shipped map (``map1`` .. ``map3``)."""
    if name not in MAP_NAMES:
        raise SceneError(f"unknown map {name!r}; valid: {', '.join(MAP_NAMES)}")
    return asset_path("maps", f"{name}.json")


def load_map(name: str | os.PathLike[str]) -> Scene:
    """A shipped map by name (``map1`` .. ``map3``) or any Scene file by path (fixed target)."""
    if isinstance(name, str) and name in MAP_NAMES:
        return Scene.load(map_path(name))
    return Scene.load(name)


def random_target(
    scene: Scene,
    rng: np.random.Generator,
    min_distance_m: float = 3.0,
    clearance_m: float = 0.3,
    radius_m: float | None = None,
    max_tries: int = 1000,
) -> Scene:
    """``scene`` with a random reachable goal (module docstring); SceneError if none found.

    ``radius_m`` is the robot's footprint radius (default: the Jackal's r_i).
    """
    r = float(radius_m if radius_m is not None else jackal().radius_m)
    smap = StaticMap.from_obstacles(scene.obstacles)
    xmin, ymin, xmax, ymax = scene.bounds
    inset = r + clearance_m
    start = scene.robot.start[:2]
    for _ in range(max_tries):
        gx = float(rng.uniform(xmin + inset, xmax - inset))
        gy = float(rng.uniform(ymin + inset, ymax - inset))
        if math.dist(start, (gx, gy)) < min_distance_m:
            continue
        if smap.signed_distance(np.array([[gx, gy]]))[0] <= inset:
            continue
        if not is_reachable(smap, scene.bounds, start, (gx, gy), r + 0.05):
            continue
        return scene.replace(robot=RobotSpec(start=scene.robot.start, goal=(gx, gy)))
    raise SceneError(f"{scene.name or '<scene>'}: no reachable random target in {max_tries} tries")


def map_scenes(name: str, n: int, seed: int = 0, random_goal: bool = False) -> list[Scene]:
    """``n`` scenes of a map: the fixed target n times, or n random targets (seeded)."""
    base = load_map(name)
    if not random_goal:
        return [base.replace(seed=seed + i) for i in range(n)]
    rng = np.random.default_rng(seed)
    return [random_target(base, rng).replace(seed=seed + i) for i in range(n)]
