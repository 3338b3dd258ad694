"""The crowd generator: the paper's four scenarios, N, sizes, speeds, walk-ins, stop-and-go."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

import ssw.scenarios as scenarios
from ssw.scenarios.crowd import SCENARIOS, CrowdConfig
from ssw.scene import PED_SHAPES, Scene

N_SEEDS = 200


def crowd(seed: int, **cfg) -> Scene:
    return scenarios.generate("crowd", seed, cfg)


def path_frame(s: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Unit vector along the robot's path and the robot start."""
    a, b = np.asarray(s.robot.start[:2]), np.asarray(s.robot.goal)
    return (b - a) / np.linalg.norm(b - a), a


def first_leg_cosines(scenes: list[Scene]) -> np.ndarray:
    """cos(angle between each present pedestrian's first leg and the robot's path)."""
    out = []
    for s in scenes:
        u, _ = path_frame(s)
        for p in s.pedestrians:
            if p.enter_time_s > 0:
                continue  # walk-ins come from random directions
            leg = np.asarray(p.waypoints[0]) - np.asarray(p.start)
            out.append(float(leg @ u / np.linalg.norm(leg)))
    return np.asarray(out)


@pytest.fixture(scope="module")
def by_scenario() -> dict[str, list[Scene]]:
    return {sc: [crowd(seed, scenario=sc) for seed in range(50)] for sc in SCENARIOS}


def test_crossing_flows_are_perpendicular(by_scenario):
    c = first_leg_cosines(by_scenario["crossing"])
    assert len(c) > 250
    assert np.abs(c).max() < 1e-9  # the first leg is exactly across the path
    # both directions across the path, about half each
    scenes = by_scenario["crossing"]
    sides = []
    for s in scenes:
        u, _ = path_frame(s)
        n = np.array([-u[1], u[0]])
        sides += [
            np.sign((np.asarray(p.waypoints[0]) - p.start) @ n)
            for p in s.pedestrians
            if p.enter_time_s == 0
        ]
    assert 0.4 < np.mean(np.asarray(sides) > 0) < 0.6


def test_towards_walk_against_and_ahead_walk_with_the_robot(by_scenario):
    towards = first_leg_cosines(by_scenario["towards"])
    ahead = first_leg_cosines(by_scenario["ahead"])
    # the first leg runs exactly along the path (lane jitter applies to the way back)
    assert len(towards) > 250 and len(ahead) > 250
    np.testing.assert_allclose(towards, -1.0, atol=1e-9)
    np.testing.assert_allclose(ahead, 1.0, atol=1e-9)
    for sc in ("towards", "ahead"):
        for s in by_scenario[sc]:
            u, a = path_frame(s)
            for p in s.pedestrians:
                if p.enter_time_s == 0:  # they start ahead of the robot, >= 1 m along its path
                    assert (np.asarray(p.start) - a) @ u >= 1.0 - 1e-9


def test_random_scenario_has_no_preferred_direction(by_scenario):
    c = first_leg_cosines(by_scenario["random"])
    assert abs(c.mean()) < 0.15
    assert (c > 0.9).any() and (c < -0.9).any() and (np.abs(c) < 0.1).any()


def test_any_draws_all_four_scenarios():
    names = Counter(crowd(seed).name.split("-")[1] for seed in range(N_SEEDS))
    assert set(names) == set(SCENARIOS)
    assert min(names.values()) > 30  # ~50 each


@pytest.mark.parametrize("n", [0, 1, 4, 8, 12, 30])
def test_pedestrian_count_spacing_and_robot_clearance(n):
    for seed in range(20 if n < 30 else 5):
        s = crowd(seed, n_pedestrians=n)
        assert len(s.pedestrians) == n
        start = np.asarray(s.robot.start[:2])
        pos = np.array([p.start for p in s.pedestrians]).reshape(-1, 2)
        r = np.array([p.radius for p in s.pedestrians])
        for i in range(n):
            assert np.linalg.norm(pos[i] - start) - r[i] >= 1.0 - 1e-9
            for j in range(i):
                assert np.linalg.norm(pos[i] - pos[j]) >= r[i] + r[j] + 0.1 - 1e-9


def test_radius_speed_shape_and_heights_ranges():
    peds = [p for seed in range(N_SEEDS) for p in crowd(seed, n_pedestrians=12).pedestrians]
    r = np.array([p.radius for p in peds])
    v = np.array([p.pref_speed for p in peds])
    assert r.min() >= 0.2 and r.max() <= 0.35 and r.min() < 0.21 and r.max() > 0.34
    assert v.min() >= 0.5 and v.max() <= 1.5 and v.min() < 0.55 and v.max() > 1.45
    shapes = Counter(p.shape for p in peds)
    assert set(shapes) == set(PED_SHAPES) and min(shapes.values()) > 0.15 * len(peds)
    assert all(1.5 <= p.height <= 1.9 for p in peds)


def test_walk_ins_enter_later_from_outside_the_area():
    peds, n_total = [], 0
    for seed in range(N_SEEDS):
        s = crowd(seed)
        n_total += len(s.pedestrians)
        peds += [p for p in s.pedestrians if p.enter_time_s > 0]
    assert abs(len(peds) / n_total - 0.25) < 0.05  # p_walk_in = 0.25
    h = 2.5  # the area is a 5 x 5 m square centred on the origin (rotated with the path)
    psi = []
    for p in peds:
        assert 0.5 <= p.enter_time_s <= 10.0
        rho = math.hypot(*p.start)
        assert rho >= h + 0.5 - 1e-9  # outside even the inscribed circle
        psi.append(math.atan2(p.start[1], p.start[0]))
        # walks across: its first waypoint is on the other side of the centre
        assert np.dot(p.waypoints[0], p.start) < 0
    assert abs(np.mean(np.exp(1j * np.asarray(psi)))) < 0.15  # directions all around
    # outside the square itself: in the path frame, beyond the edge by >= 0.5 m
    for seed in range(50):
        s = crowd(seed)
        u, _ = path_frame(s)
        n = np.array([-u[1], u[0]])
        for p in s.pedestrians:
            if p.enter_time_s > 0:
                xp, yp = np.asarray(p.start) @ u, np.asarray(p.start) @ n
                assert max(abs(xp), abs(yp)) >= h + 0.5 - 1e-9


def test_stop_and_go_and_looping_routes():
    peds = [p for seed in range(N_SEEDS) for p in crowd(seed).pedestrians]
    paused = [p for p in peds if p.pauses]
    assert abs(len(paused) / len(peds) - 0.3) < 0.05  # p_stop_and_go = 0.3
    for p in paused:
        assert 1 <= len(p.pauses) <= 3
        assert list(p.pauses) == sorted(p.pauses)
        for t0, dur in p.pauses:
            assert 0.0 <= t0 <= 25.0 and 0.5 <= dur <= 3.0
    for p in peds:  # they keep moving: looping routes of >= 2 waypoints, >= 1 m legs
        assert p.loop and len(p.waypoints) >= 2
        pts = np.asarray([*p.waypoints, p.waypoints[0]])
        assert np.linalg.norm(np.diff(pts, axis=0), axis=1).min() >= 1.0


def test_config_checks_name_the_field():
    with pytest.raises(ValueError, match="n_pedestrians: must be >= 0"):
        crowd(0, n_pedestrians=-1)
    with pytest.raises(ValueError, match="radius_m: min 0.4 must be <= max 0.35"):
        crowd(0, radius_min_m=0.4)
    with pytest.raises(ValueError, match="scenario: must be one of"):
        crowd(0, scenario="sideways")
    assert CrowdConfig().area_size_m == 5.0 and CrowdConfig().n_pedestrians == 8
