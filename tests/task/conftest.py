"""A WorldState factory for the task tests."""

from __future__ import annotations

import numpy as np
import pytest

from ssw.types import WorldState


def _make_state(
    pose=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0),
    peds=(),
    t=0.0,
    collision=False,
    nearest_obstacle_m=np.inf,
    nearest_pedestrian_m=np.inf,
    robot_radius=0.309,
    fault=False,
) -> WorldState:
    """peds: rows (x, y, vx, vy, radius, active)."""
    p = np.asarray(peds, dtype=float).reshape(-1, 6)
    return WorldState(
        t=t,
        pose=np.asarray(pose, dtype=float),
        velocity=np.asarray(velocity, dtype=float),
        ped_pos=p[:, 0:2].copy(),
        ped_vel=p[:, 2:4].copy(),
        ped_radius=p[:, 4].copy(),
        ped_active=p[:, 5].astype(bool),
        collision=collision,
        collided_with="obstacle" if collision else None,
        nearest_obstacle_m=nearest_obstacle_m,
        nearest_pedestrian_m=nearest_pedestrian_m,
        robot_radius=robot_radius,
        fault=fault,
    )


@pytest.fixture
def make_state():
    return _make_state
