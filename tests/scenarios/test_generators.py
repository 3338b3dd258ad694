"""Every generator over 200 seeds: valid, exact JSON round trip, reachable goal, documented ranges."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

import ssw.scenarios as scenarios
from ssw.geometry.shapes import StaticMap, point_obstacle_distance
from ssw.robot import jackal
from ssw.scenarios.reachability import is_reachable
from ssw.scene import Scene, Wall
from ssw.seeding import split_seed

R_I = jackal().radius_m
N_SEEDS = 200
_CACHE: dict[str, list[Scene]] = {}


def scenes(name: str) -> list[Scene]:
    """The first 200 scenes of a generator (shared by the tests of this module)."""
    if name not in _CACHE:
        _CACHE[name] = [scenarios.generate(name, seed) for seed in range(N_SEEDS)]
    return _CACHE[name]


def goal_distance(s: Scene) -> float:
    return math.dist(s.robot.start[:2], s.robot.goal)


@pytest.mark.parametrize("name", scenarios.names())
def test_valid_round_trip_and_reachable_over_200_seeds(name):
    for seed, s in enumerate(scenes(name)):
        assert s.seed == seed and s.generator == name
        text = s.to_json()
        back = Scene.from_json(text, f"{name}:{seed}")  # the loader's full validation
        assert back == s and back.to_json() == text
        m = StaticMap.from_obstacles(s.obstacles)
        assert is_reachable(m, s.bounds, s.robot.start[:2], s.robot.goal, R_I + 0.05), seed
        assert s.time_limit_s == 25.0 and s.dt == 0.05
        for ob in s.obstacles:  # obstacles keep r_i + 0.3 from start and goal
            for p in (s.robot.start[:2], s.robot.goal):
                assert point_obstacle_distance(p, ob) >= R_I + 0.3 - 1e-9, (seed, ob)
        for p in s.pedestrians:
            # waypoints inside the bounds, starts never overlap obstacles
            assert all(
                s.bounds[0] < w[0] < s.bounds[2] and s.bounds[1] < w[1] < s.bounds[3]
                for w in (p.start, *p.waypoints)
            )
            assert float(m.signed_distance(np.array([p.start]))[0]) >= p.radius + 0.1 - 1e-9


@pytest.mark.parametrize("name", scenarios.names())
def test_target_distance_is_3_to_6_m(name):
    d = np.array([goal_distance(s) for s in scenes(name) if "fixed" not in s.name])
    assert d.min() >= 3.0 and d.max() <= 6.0
    assert d.min() < 3.3 and d.max() > 5.7  # the whole range is used


def test_empty_room():
    for s in scenes("empty"):
        assert s.obstacles == () and s.pedestrians == ()
        assert s.bounds == (-4.0, -4.0, 4.0, 4.0)
        for x, y in (s.robot.start[:2], s.robot.goal):
            assert abs(x) <= 3.5 and abs(y) <= 3.5
    headings = np.array([s.robot.start[2] for s in scenes("empty")])
    # uniform heading: all four quadrants, mean resultant length small
    assert abs(np.mean(np.exp(1j * headings))) < 0.2
    assert len({int((h + math.pi) // (math.pi / 2)) for h in headings}) == 4


def test_empty_room_fits_a_long_goal_in_a_small_room():
    """A 5.8-6 m goal in a 6 m room (5 m inside the margins): most random (start, direction)
    draws do not fit; the generator still returns one, of the drawn length, inside the room
    (the training mixture's rooms go down to 6 m: a 3 h run died of this draw)."""
    from ssw.scenarios.empty import EmptyConfig, generate

    cfg = EmptyConfig(room_size_m=6.0, goal_min_m=5.8, goal_max_m=6.0, max_tries=200)
    for seed in range(200):
        sc = generate(cfg, np.random.default_rng(seed))
        (sx, sy, _), (gx, gy) = sc.robot.start, sc.robot.goal
        assert 5.8 - 1e-9 <= math.hypot(gx - sx, gy - sy) <= 6.0 + 1e-9
        assert max(abs(sx), abs(sy), abs(gx), abs(gy)) <= 2.5 + 1e-9
    # the diagonal only: 2 sqrt(2) * 2.5 = 7.07 m
    long = EmptyConfig(room_size_m=6.0, goal_min_m=7.0, goal_max_m=7.07)
    sc = generate(long, np.random.default_rng(1))
    assert math.dist(sc.robot.start[:2], sc.robot.goal) >= 7.0


def test_train_mixture_redraws_a_scene_its_generator_cannot_realise(monkeypatch):
    import ssw.scenarios.train as train
    from ssw.scenarios.common import GeneratorError

    real = train._draw
    calls = []

    def flaky(cfg, rng):
        calls.append(1)
        if len(calls) == 1:
            raise GeneratorError("no fit")
        return real(cfg, rng)

    monkeypatch.setattr(train, "_draw", flaky)
    sc = train.generate(train.TrainConfig(), np.random.default_rng(0))
    assert len(calls) == 2 and sc.name.startswith("train/")

    def never(cfg, rng):
        raise GeneratorError("no fit")

    monkeypatch.setattr(train, "_draw", never)
    with pytest.raises(GeneratorError, match="no fit"):
        train.generate(train.TrainConfig(), np.random.default_rng(0))


def test_mapless_maps_are_varied():
    counts = Counter()
    n_solid = []
    for s in scenes("mapless"):
        kinds = Counter(ob.type for ob in s.obstacles)
        counts.update(kinds)
        n_solid.append(kinds["circle"] + kinds["box"] + kinds["polygon"])
        assert s.pedestrians == ()
        b = s.bounds
        assert b[2] - b[0] == pytest.approx(10.0) and b[3] - b[1] == pytest.approx(10.0)
    assert min(n_solid) >= 3 and max(n_solid) <= 12
    assert min(n_solid) == 3 and max(n_solid) == 12  # the whole range occurs in 200 maps
    assert all(counts[k] > 100 for k in ("circle", "box", "polygon", "wall"))
    with_bound_walls = sum(
        sum(isinstance(o, Wall) and o.thickness == 0.1 for o in s.obstacles) >= 4
        for s in scenes("mapless")
    )
    assert 60 < with_bound_walls < 140  # p_bound_walls = 0.5


def test_mapless_fixed_target_protocol():
    maps = [scenarios.generate("mapless", seed, {"fixed_target": True}) for seed in range(30)]
    for s in maps:
        assert s.robot.start == (0.0, 0.0, 0.0) and s.robot.goal == (5.0, 0.0)
        m = StaticMap.from_obstacles(s.obstacles)
        assert is_reachable(m, s.bounds, (0.0, 0.0), (5.0, 0.0), R_I + 0.05)
    assert len({s.obstacles for s in maps}) == 30  # a new map per seed


def test_mapless_resamples_until_connected():
    # a wall across the whole map on most draws: only the draws without it may be returned
    cfg = {
        "obstacles": {
            "p_walls": 1.0,
            "n_walls_max": 1,
            "wall_length_min_m": 14.0,
            "wall_length_max_m": 14.0,
            "wall_thickness_min_m": 0.2,
            "n_obstacles_min": 0,
            "n_obstacles_max": 0,
            "p_corridor": 0.0,
            "p_bound_walls": 1.0,
        }
    }
    for seed in range(20):
        s = scenarios.generate("mapless", seed, cfg)
        m = StaticMap.from_obstacles(s.obstacles)
        assert is_reachable(m, s.bounds, s.robot.start[:2], s.robot.goal, R_I + 0.05)


def test_combined_has_obstacles_and_a_crowd_in_free_space():
    for s in scenes("combined"):
        assert len(s.pedestrians) == 8 and len(s.obstacles) >= 2
        m = StaticMap.from_obstacles(s.obstacles)
        for p in s.pedestrians:
            # every leg of the route (start, waypoints, back to the first) clears the obstacles
            pts = np.array([p.start, *p.waypoints, p.waypoints[0]])
            assert m.segment_distance(pts[:-1], pts[1:]).min() >= p.radius + 0.1 - 1e-9


def test_train_mixture_and_ranges():
    mix = scenes("train") + [scenarios.generate("train", seed) for seed in range(200, 400)]
    kinds = Counter(s.name.split("/")[1] for s in mix)
    expected = {"empty": 0.15, "mapless": 0.30, "crowd": 0.25, "combined": 0.30}
    for k, p in expected.items():  # binomial sd <= 0.023 at n = 400
        assert abs(kinds[k] / 400 - p) < 0.08, kinds
    for s in mix:
        kind = s.name.split("/")[1]
        assert s.generator == "train" and s.time_limit_s == 25.0
        n = len(s.pedestrians)
        if kind in ("empty", "mapless"):
            assert n == 0
        elif kind == "crowd":
            assert 1 <= n <= 14 and not s.obstacles
        else:
            assert 1 <= n <= 10 and s.obstacles
    crowd_n = {len(s.pedestrians) for s in mix if "/crowd/" in s.name}
    assert {1, 14} <= crowd_n
    # domain randomisation: area and map sizes vary
    assert len({s.bounds for s in mix if "/crowd/" in s.name}) > 20


def test_split_seeds_give_distinct_scenes():
    train = {scenarios.generate("crowd", split_seed("train", i)).to_json() for i in range(10)}
    val = {scenarios.generate("crowd", split_seed("val", i)).to_json() for i in range(10)}
    test = {scenarios.generate("crowd", split_seed("test", i)).to_json() for i in range(10)}
    assert len(train | val | test) == 30
    assert scenarios.generate("crowd", split_seed("test", 3)).seed == 2_000_000_003
