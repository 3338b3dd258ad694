"""Shared fixtures of the PyBullet world tests: noise-free worlds and small scenes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ssw.scene import Box, Circle, PedestrianSpec, Polygon, RobotSpec, Scene, Wall
from ssw.sim2d import LaserConfig

#: The laser without noise or dropouts: exact ranges.
EXACT = LaserConfig(noise_std=0.0, dropout_prob=0.0)


@pytest.fixture(scope="module")
def world():
    """A noise-free PyBullet world, shared by the tests of a module."""
    from ssw.bullet import World

    w = World(laser=EXACT)
    yield w
    w.close()


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def empty_scene(start=(0.0, 0.0, 0.0), goal=(5.0, 0.0)) -> Scene:
    return Scene(robot=RobotSpec(start, goal), bounds=(-20.0, -20.0, 20.0, 20.0), name="empty")


def mixed_scene() -> Scene:
    """Every obstacle type around the origin (thin and thick walls, box, polygon, discs)."""
    return Scene(
        robot=RobotSpec((0.0, 0.0, 0.3), (4.0, 0.0)),
        obstacles=(
            Circle((2.0, 1.0), 0.4, 1.0),
            Circle((-1.5, -2.0), 0.25, 0.6),
            Box((3.0, -1.5), (1.0, 0.5), 0.3, 1.5),
            Polygon(((5.0, 0.0), (6.0, 1.0), (5.0, 2.0)), 1.2),
            Wall((-2.0, 3.0), (4.0, 3.0), 0.1, 1.0),
            Wall((-2.0, -3.0), (4.0, -3.0), 0.0, 1.0),
            Wall((-4.0, -2.0), (-4.0, 2.5), 0.3, 0.8),
        ),
        bounds=(-8.0, -8.0, 8.0, 8.0),
        name="mixed",
    )


def mixed_with_crossing(n: int, x0: float, dx: float, radius: float, speed: float) -> Scene:
    """``mixed_scene`` with n looping pedestrians (every shape in turn) crossing y = 0 in
    front of its walls, the i-th at x = x0 + i dx, alternately from y = -2.5 and +2.5."""
    base = mixed_scene()
    peds = tuple(
        PedestrianSpec(
            start=(x0 + dx * i, -2.5 if i % 2 else 2.5),
            waypoints=((x0 + dx * i, 2.5 if i % 2 else -2.5),),
            radius=radius,
            pref_speed=speed,
            shape=("circle", "ellipse", "box", "legs")[i % 4],
            loop=True,
        )
        for i in range(n)
    )
    return Scene(
        robot=base.robot,
        obstacles=base.obstacles,
        pedestrians=peds,
        bounds=base.bounds,
        name="crossing in front of walls",
    )


@pytest.fixture(scope="session")
def kit() -> SimpleNamespace:
    """The helpers above for the test modules (conftest is not importable as a module)."""
    return SimpleNamespace(
        exact=EXACT, rng=rng, empty=empty_scene, mixed=mixed_scene, crossing=mixed_with_crossing
    )
