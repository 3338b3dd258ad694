"""The three Gazebo-style maps: valid Scenes, reachable fixed targets, complexity increasing
from map 1 to map 3, and the seeded random-target mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.bullet.maps import MAP_NAMES, load_map, map_path, map_scenes, random_target
from ssw.geometry.shapes import StaticMap
from ssw.robot import jackal
from ssw.scenarios.reachability import is_reachable, occupancy_grid, straight_line_clear
from ssw.scene import Scene, SceneError

R = jackal().radius_m


def free_fraction(scene: Scene) -> float:
    grid = occupancy_grid(StaticMap.from_obstacles(scene.obstacles), scene.bounds, R, 0.1)
    return float(grid.free.mean())


def test_maps_load_and_their_fixed_targets_are_reachable():
    for name in MAP_NAMES:
        m = load_map(name)
        assert m == Scene.load(map_path(name)) and m.name == name
        smap = StaticMap.from_obstacles(m.obstacles)
        assert is_reachable(smap, m.bounds, m.robot.start[:2], m.robot.goal, R + 0.05)
        assert math.dist(m.robot.start[:2], m.robot.goal) > 10.0
        assert min(ob.height for ob in m.obstacles) > 0.3  # above the laser plane
        assert not m.pedestrians


def test_complexity_increases_by_blocking_passages_and_adding_obstacles():
    maps = [load_map(n) for n in MAP_NAMES]
    counts = [len(m.obstacles) for m in maps]
    assert counts[0] < counts[1] < counts[2]
    for a, b in zip(maps, maps[1:], strict=False):
        assert set(a.obstacles) <= set(b.obstacles)  # each map adds to the one before
    free = [free_fraction(m) for m in maps]
    assert free[0] > free[1] > free[2]
    # straight runs through the key passages, open (o) or blocked (x) in maps 1, 2, 3:
    passages = {
        ((1.0, 4.0), (3.0, 4.0)): "oxx",  # upper passage of the second wall: blocked in map 2
        ((-3.0, 0.85), (-1.0, 0.85)): "oox",  # first wall's passage: narrowed in map 3
        ((1.0, -4.9), (3.5, -4.9)): "oox",  # lower passage of the second wall: narrowed in 3
    }
    smaps = [StaticMap.from_obstacles(m.obstacles) for m in maps]
    for (a, b), want in passages.items():
        got = "".join(
            "o" if straight_line_clear(s, maps[0].bounds, a, b, R) else "x" for s in smaps
        )
        assert got == want, (a, b)


def test_random_targets_are_reachable_far_and_reproducible():
    m = load_map("map3")
    smap = StaticMap.from_obstacles(m.obstacles)
    a = map_scenes("map3", 5, seed=11, random_goal=True)
    b = map_scenes("map3", 5, seed=11, random_goal=True)
    assert a == b
    goals = {s.robot.goal for s in a}
    assert len(goals) == 5
    for s in a:
        assert s.obstacles == m.obstacles and s.robot.start == m.robot.start
        assert math.dist(s.robot.start[:2], s.robot.goal) >= 3.0
        assert smap.signed_distance(np.array([s.robot.goal]))[0] > R + 0.3
        assert is_reachable(smap, m.bounds, s.robot.start[:2], s.robot.goal, R + 0.05)
    fixed = map_scenes("map1", 3, seed=4)
    assert [s.seed for s in fixed] == [4, 5, 6]
    assert {s.robot.goal for s in fixed} == {load_map("map1").robot.goal}


def test_unknown_map_and_impossible_target_are_clear_errors():
    with pytest.raises(SceneError, match="unknown map 'map9'; valid: map1, map2, map3"):
        map_path("map9")
    m = load_map("map1")
    with pytest.raises(SceneError, match="no reachable random target in 20 tries"):
        random_target(m, np.random.default_rng(0), min_distance_m=100.0, max_tries=20)
