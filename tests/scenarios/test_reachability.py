"""ssw.scenarios.reachability: occupancy grid and BFS against analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from ssw.geometry.shapes import StaticMap
from ssw.scenarios.reachability import (
    grid_connected,
    is_reachable,
    occupancy_grid,
    straight_line_clear,
)
from ssw.scene import Box, Circle, Polygon, Wall

BOUNDS = (-5.0, -5.0, 5.0, 5.0)


def smap(*obstacles):
    return StaticMap.from_obstacles(obstacles)


def test_open_floor_is_reachable():
    m = smap()
    assert straight_line_clear(m, BOUNDS, (-4, 0), (4, 0), 0.4)
    assert is_reachable(m, BOUNDS, (-4, 0), (4, 0), 0.4)
    # the disc must stay inside the bounds: 0.4 from the edge at x = -5 is not enough for 0.6
    assert not is_reachable(m, BOUNDS, (-4.6, 0), (4, 0), 0.6)


def divider(gap_m: float):
    """A wall across the map at x = 0 (thickness 0.2) with a gap of ``gap_m`` around y = 0."""
    h = 0.5 * gap_m
    return (
        Wall(start=(0.0, -5.0), end=(0.0, -h), thickness=0.2),
        Wall(start=(0.0, h), end=(0.0, 5.0), thickness=0.2),
    )


def test_divider_blocks_then_gap_lets_a_small_disc_through():
    start, goal = (-3.0, 3.0), (3.0, -3.0)
    closed = smap(Wall(start=(0.0, -5.0), end=(0.0, 5.0), thickness=0.2))
    assert not is_reachable(closed, BOUNDS, start, goal, 0.36)
    door = smap(*divider(1.0))  # 1.0 m door: a disc of diameter 0.72 fits, 1.2 does not
    assert not straight_line_clear(door, BOUNDS, start, goal, 0.36)
    assert is_reachable(door, BOUNDS, start, goal, 0.36)
    assert not is_reachable(door, BOUNDS, start, goal, 0.6)
    # threshold within a cell: a 0.9 m door passes r = 0.40 but not r = 0.50
    narrow = smap(*divider(0.9))
    assert is_reachable(narrow, BOUNDS, start, goal, 0.40)
    assert not is_reachable(narrow, BOUNDS, start, goal, 0.50)


def test_detour_around_an_enclosure_and_a_sealed_one():
    # a U of boxes around the goal, open on the far side: reachable only by going round
    u_open = smap(
        Box(center=(2.0, 1.5), size=(3.0, 0.2)),
        Box(center=(2.0, -1.5), size=(3.0, 0.2)),
        Box(center=(0.5, 0.0), size=(0.2, 3.2)),
    )
    start, goal = (-3.0, 0.0), (2.0, 0.0)
    assert not straight_line_clear(u_open, BOUNDS, start, goal, 0.3)
    assert is_reachable(u_open, BOUNDS, start, goal, 0.3)
    sealed = smap(
        Box(center=(2.0, 1.5), size=(3.0, 0.2)),
        Box(center=(2.0, -1.5), size=(3.0, 0.2)),
        Box(center=(0.5, 0.0), size=(0.2, 3.2)),
        Box(center=(3.5, 0.0), size=(0.2, 3.2)),
    )
    assert not is_reachable(sealed, BOUNDS, start, goal, 0.3)


def test_start_or_goal_in_collision_is_unreachable():
    m = smap(Circle(center=(0.0, 0.0), radius=1.0))
    assert not is_reachable(m, BOUNDS, (1.2, 0.0), (4.0, 0.0), 0.3)  # 0.2 clearance < 0.3
    assert not is_reachable(m, BOUNDS, (-4.0, 0.0), (0.0, 1.1), 0.3)
    assert is_reachable(m, BOUNDS, (1.4, 0.0), (-4.0, 0.0), 0.3)


def test_grid_cells_match_the_inflated_circle_exactly():
    g = occupancy_grid(smap(Circle(center=(0.0, 0.0), radius=1.0)), BOUNDS, 0.5, cell_m=0.05)
    assert g.free.shape == (200, 200) and g.origin == (-5.0, -5.0)
    assert not g.free[g.cell_of((1.45, 0.01))]  # centre (1.475, 0.025): 1.4752 < 1.5
    assert g.free[g.cell_of((1.51, 0.01))]  # centre (1.525, 0.025): > 1.5
    assert g.cell_of((5.0, 0.0)) is None and g.cell_of((-5.01, 0.0)) is None
    # free-cell count = grid minus disc of radius 1.5 minus the 0.5 m bounds band
    inner = (10.0 - 2 * 0.5) ** 2 / 0.05**2
    disc = np.pi * 1.5**2 / 0.05**2
    assert abs(g.free.sum() - (inner - disc)) < 0.01 * disc


def test_windowed_grid_equals_full_signed_distance_field():
    rng = np.random.default_rng(3)
    obs = [Circle(center=tuple(rng.uniform(-4, 4, 2)), radius=float(rng.uniform(0.2, 1)))]
    obs += [Box(center=tuple(rng.uniform(-4, 4, 2)), size=(1.5, 0.4), yaw=0.3)]
    obs += [Polygon(vertices=((1.0, 1.0), (2.0, 1.2), (1.5, 2.5)))]
    obs += [Wall(start=(-4.0, 3.0), end=(3.0, -4.0), thickness=0.0)]
    m = smap(*obs)
    r, cell = 0.35, 0.1
    g = occupancy_grid(m, BOUNDS, r, cell)
    xs = -5 + (np.arange(100) + 0.5) * cell
    gx, gy = np.meshgrid(xs, xs)
    d = m.signed_distance(np.stack([gx.ravel(), gy.ravel()], 1)).reshape(gx.shape)
    inside = (np.abs(gx) <= 5 - r) & (np.abs(gy) <= 5 - r)
    np.testing.assert_array_equal(g.free, (d >= r) & inside)


def test_grid_connected_needs_free_endpoints():
    g = occupancy_grid(smap(Circle(center=(0.0, 0.0), radius=1.0)), BOUNDS, 0.3)
    assert grid_connected(g, (-3.0, 0.0), (3.0, 0.0))
    assert not grid_connected(g, (0.0, 0.0), (3.0, 0.0))
    assert not grid_connected(g, (-3.0, 0.0), (30.0, 0.0))


@pytest.mark.parametrize("r", [0.2, 0.5])
def test_straight_line_respects_the_sampling_bound(r):
    # a circle whose clearance to the segment is exactly r + 1 mm: the line test must accept
    # only when clearance exceeds r + step/2 (it is conservative, never optimistic)
    m = smap(Circle(center=(0.0, 1.0), radius=1.0 - r - 0.001))
    assert not straight_line_clear(m, BOUNDS, (-2, 0), (2, 0), r, step_m=0.05)
    assert is_reachable(m, BOUNDS, (-2, 0), (2, 0), r)  # the grid still finds the way
    m2 = smap(Circle(center=(0.0, 1.0), radius=1.0 - r - 0.05))
    assert straight_line_clear(m2, BOUNDS, (-2, 0), (2, 0), r, step_m=0.05)


def test_polyline_clearance_matches_segment_distance():
    from ssw.scenarios.reachability import polyline_clearance

    rng = np.random.default_rng(11)
    m = smap(
        Circle(center=(1.0, 1.0), radius=0.5),
        Box(center=(-2.0, 2.0), size=(1.0, 2.0), yaw=0.4),
        Polygon(vertices=((2.0, -2.0), (3.0, -2.5), (3.0, -1.0))),
        Wall(start=(-4.0, -3.0), end=(0.0, -4.0), thickness=0.0),
        Wall(start=(-4.0, 0.0), end=(-3.0, 0.0), thickness=0.3),
    )
    for _ in range(300):
        pts = rng.uniform(-5, 5, (int(rng.integers(2, 5)), 2))
        ref = float(m.segment_distance(pts[:-1], pts[1:]).min())
        assert polyline_clearance(m, pts) == pytest.approx(ref, abs=1e-12)
    assert polyline_clearance(m, np.array([[-2.0, 2.0], [-2.0, 2.1]])) == 0.0  # inside the box
    assert polyline_clearance(m, np.array([[0.0, 1.0], [0.0, -1.0]])) == pytest.approx(0.5)
    assert polyline_clearance(smap(), np.array([[0.0, 0.0], [1.0, 0.0]])) == np.inf
