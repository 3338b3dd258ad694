"""Exact robot-footprint clearances and collision flags for every obstacle type and pedestrians."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.geometry.raycast import PackedObstacles
from ssw.geometry.shapes import StaticMap
from ssw.robot import jackal
from ssw.scene import Box, Circle, PedestrianSpec, Polygon, RobotSpec, Scene, Wall
from ssw.sim2d import LaserConfig, World
from ssw.sim2d.collision import robot_clearances, static_clearance

R = jackal().radius_m
QUIET = LaserConfig(noise_std=0.0, dropout_prob=0.0)


def world_at(obstacles=(), pedestrians=(), start=(0.0, 0.0, 0.0)) -> World:
    w = World(laser=QUIET)
    scene = Scene(
        robot=RobotSpec(start, (5.0, 5.0)),
        obstacles=tuple(obstacles),
        pedestrians=tuple(pedestrians),
    )
    w.load(scene, np.random.default_rng(0))
    return w


# Each factory puts an obstacle's nearest feature at clearance g [m] from the footprint of a
# robot at the origin (its nearest feature: a face, a corner, a wall end).
H = 0.5 * math.sqrt(2.0)
OBSTACLES = {
    "circle": lambda g: Circle((R + g + 0.5, 0.0), 0.5),
    "box face": lambda g: Box((R + g + 0.3, 0.0), (0.6, 2.0)),
    "box corner": lambda g: Box((R + g + H, 0.0), (1.0, 1.0), math.pi / 4),
    "polygon": lambda g: Polygon(((0.0, R + g), (1.0, R + g + 1.0), (-1.0, R + g + 1.0))),
    "thick wall": lambda g: Wall((R + g + 0.1, -2.0), (R + g + 0.1, 2.0), 0.2),
    "thin wall": lambda g: Wall((-2.0, -(R + g)), (2.0, -(R + g)), 0.0),
    "thin wall end": lambda g: Wall(
        ((R + g) / math.sqrt(2), (R + g) / math.sqrt(2)), (3.0, 3.0), 0.0
    ),
}


@pytest.mark.parametrize("kind", list(OBSTACLES))
@pytest.mark.parametrize("gap", [0.3, 0.02, -0.02, -0.25])
def test_clearance_and_collision_for_each_obstacle_type(kind, gap):
    s = world_at([OBSTACLES[kind](gap)]).state()
    assert s.nearest_obstacle_m == pytest.approx(gap, abs=1e-12)
    assert s.collision is (gap <= 0.0)
    assert s.collided_with == ("obstacle" if gap <= 0.0 else None)
    assert s.nearest_pedestrian_m == math.inf
    assert s.nearest_m == s.nearest_obstacle_m


def test_centre_inside_a_box_is_minus_depth_minus_radius():
    s = world_at([Box((0.1, 0.0), (1.0, 3.0))]).state()  # centre 0.4 m inside its -x face
    assert s.nearest_obstacle_m == pytest.approx(-0.4 - R, abs=1e-12)
    assert s.collision


def test_matches_static_map_signed_distance():
    rng = np.random.default_rng(0)
    obs = [
        Circle((1.0, 2.0), 0.4),
        Box((-2.0, 1.0), (1.0, 0.5), 0.7),
        Polygon(((2.0, -2.0), (3.0, -1.5), (2.5, -0.5))),
        Wall((-3.0, -3.0), (0.0, -2.5), 0.25),
        Wall((-1.0, 3.0), (1.0, 3.5), 0.0),
    ]
    smap = StaticMap.from_obstacles(obs)
    pk = PackedObstacles.from_static_map(smap)
    pts = rng.uniform(-4, 4, (500, 2))
    ref = smap.signed_distance(pts) - R
    got = [static_clearance(p[0], p[1], R, pk.circles, pk.poly_verts, pk.poly_start) for p in pts]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_no_obstacles_is_infinite_clearance():
    pk = PackedObstacles.from_static_map(StaticMap.from_obstacles([]))
    e = np.zeros((0, 2))
    assert robot_clearances((0, 0), R, pk, e, np.zeros(0), np.zeros(0, bool)) == (
        math.inf,
        math.inf,
    )


def standing(x, y, r=0.3, **kw) -> PedestrianSpec:
    return PedestrianSpec(start=(x, y), waypoints=((x, y),), radius=r, pref_speed=0.0, **kw)


@pytest.mark.parametrize("gap", [0.5, 0.01, -0.01, -0.3])
def test_pedestrian_clearance_and_collision(gap):
    w = world_at(pedestrians=[standing(0.0, R + 0.3 + gap)])
    s = w.state()
    assert s.nearest_pedestrian_m == pytest.approx(gap, abs=1e-12)
    assert s.collision is (gap <= 0)
    assert s.collided_with == ("pedestrian" if gap <= 0 else None)
    assert s.nearest_obstacle_m == math.inf


def test_walk_in_pedestrian_is_not_there_before_it_enters():
    s = world_at(pedestrians=[standing(0.0, 0.0, enter_time_s=5.0)]).state()
    assert not s.ped_active[0]
    assert s.nearest_pedestrian_m == math.inf and not s.collision


def test_deeper_contact_names_the_collision():
    w = world_at([Circle((R + 0.5 - 0.1, 0.0), 0.5)], [standing(0.0, R + 0.3 - 0.05)])
    assert w.state().collided_with == "obstacle"
    w = world_at([Circle((R + 0.5 - 0.05, 0.0), 0.5)], [standing(0.0, R + 0.3 - 0.1)])
    assert w.state().collided_with == "pedestrian"


def test_world_keeps_going_after_a_collision():
    w = world_at([Wall((0.5, -3.0), (0.5, 3.0), 0.0)])  # thin wall 0.5 m ahead
    states = [w.step(np.array([1.0, 0.0])) for _ in range(40)]
    flags = [s.collision for s in states]
    first = flags.index(True)
    assert 0 < first < 10 and not all(flags[first:])  # drives into it, then through it
    assert states[-1].pose[0] > 1.0
