"""The ORCA kernels: RVO2's linear programs on analytic cases, and ORCA's guarantees.

ORCA's guarantee (van den Berg et al. 2011): a velocity inside an agent's ORCA half-plane of a
static obstacle is collision-free for ``time_horizon_obst``; two agents that both pick a
velocity inside their reciprocal half-planes are collision-free for ``time_horizon``.
"""

from __future__ import annotations

import numpy as np
import pytest

from ssw.crowd import Crowd, OrcaParams
from ssw.crowd import orca_kernels as K
from ssw.geometry.shapes import StaticMap
from ssw.scene import Box, Wall


def _lines(*rows):
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def _violation(line, v):
    """How far v lies on the forbidden (right) side of a line [m/s]; <= 0 when allowed."""
    px, py, dx, dy = line
    return dx * (py - v[1]) - dy * (px - v[0])


def test_lp2_unconstrained_keeps_or_projects_the_preferred_velocity():
    empty = _lines()
    assert K.linear_program2(empty, 0, 1.0, 0.3, -0.4, False) == (0, 0.3, -0.4)
    fail, x, y = K.linear_program2(empty, 0, 1.0, 3.0, 4.0, False)
    assert fail == 0 and (x, y) == pytest.approx((0.6, 0.8), abs=1e-15)


def test_lp2_single_line_projects_onto_it():
    # vy >= 0.5 (allowed side is left of the direction (1, 0)).
    lines = _lines((0.0, 0.5, 1.0, 0.0))
    fail, x, y = K.linear_program2(lines, 1, 1.0, 0.2, 0.0, False)
    assert fail == 1 and (x, y) == pytest.approx((0.2, 0.5), abs=1e-15)
    # Preferred velocity far outside: the optimum is where the line meets the speed circle.
    fail, x, y = K.linear_program2(lines, 1, 1.0, 5.0, -5.0, False)
    assert fail == 1 and (x, y) == pytest.approx((np.sqrt(0.75), 0.5), abs=1e-12)


def test_lp2_two_lines_meet_at_their_corner():
    # vy >= 0.5 and vx <= -0.2 (direction (0, 1): allowed side, its left, is x <= -0.2).
    lines = _lines((0.0, 0.5, 1.0, 0.0), (-0.2, 0.0, 0.0, 1.0))
    fail, x, y = K.linear_program2(lines, 2, 1.0, 0.5, 0.0, False)
    assert fail == 2 and (x, y) == pytest.approx((-0.2, 0.5), abs=1e-15)


def test_lp3_minimises_the_largest_agent_line_violation():
    # vy >= 0.5 and vy <= -0.5 are infeasible together: the best is vy = 0, both violated by 0.5.
    lines = _lines((0.0, 0.5, 1.0, 0.0), (0.0, -0.5, -1.0, 0.0))
    proj = np.zeros((2, 4))
    fail, x, y = K.linear_program2(lines, 2, 1.0, 0.0, 0.0, False)
    assert fail == 1
    x, y = K.linear_program3(lines, 2, 0, fail, 1.0, x, y, proj)
    assert y == pytest.approx(0.0, abs=1e-12)
    assert max(_violation(li, (x, y)) for li in lines) == pytest.approx(0.5, abs=1e-12)


def test_lp3_keeps_obstacle_lines_hard():
    # Line 0 is an obstacle line (vy >= 0.5): it must hold; the agent line (vy <= -0.5) yields.
    lines = _lines((0.0, 0.5, 1.0, 0.0), (0.0, -0.5, -1.0, 0.0))
    proj = np.zeros((2, 4))
    fail, x, y = K.linear_program2(lines, 2, 1.0, 0.0, 0.0, False)
    x, y = K.linear_program3(lines, 2, 1, fail, 1.0, x, y, proj)
    assert y == pytest.approx(0.5, abs=1e-12)
    assert x * x + y * y <= 1.0 + 1e-12


def _min_dist_along(rel, vrel, horizon, n=2001):
    t = np.linspace(0.0, horizon, n)
    return float(np.min(np.hypot(rel[0] - vrel[0] * t, rel[1] - vrel[1] * t)))


def test_reciprocal_lines_give_collision_free_velocities_for_the_horizon():
    rng = np.random.default_rng(3)
    tau, dt, checked = 5.0, 0.05, 0
    for _ in range(300):
        r = rng.uniform(0.2, 0.4, 2)
        p = rng.uniform(-3, 3, (2, 2))
        if np.linalg.norm(p[1] - p[0]) <= r.sum() + 0.05:
            continue
        v = rng.uniform(-1, 1, (2, 2))
        pref = rng.uniform(-1.5, 1.5, (2, 2))
        new = []
        for i, j in ((0, 1), (1, 0)):
            rel = p[j] - p[i]
            rvel = v[i] - v[j]
            ok, *line = K.disc_orca_line(*rel, *rvel, *v[i], r.sum(), 1 / tau, 1 / dt, 0.5, 0, 1.0)
            assert ok
            fail, x, y = K.linear_program2(_lines(line), 1, 1.5, *pref[i], False)
            if fail < 1:
                break
            new.append((x, y))
        else:
            vrel = np.subtract(new[0], new[1])  # relative velocity of 0 with respect to 1
            assert _min_dist_along(p[1] - p[0], vrel, tau) >= r.sum() - 1e-6
            checked += 1
    assert checked > 250


def _dist_to_map(smap: StaticMap, pts: np.ndarray) -> np.ndarray:
    return smap.signed_distance(pts)


@pytest.mark.parametrize(
    "obstacles",
    [[Wall((-1.0, 0.0), (1.5, 0.3), 0.0)], [Box((0.0, 0.0), (1.2, 0.8), 0.5)]],
    ids=["segment", "box"],
)
def test_obstacle_lines_give_collision_free_velocities_for_the_obstacle_horizon(obstacles):
    smap = StaticMap.from_obstacles(obstacles)
    tau_o, r = 2.0, 0.3
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(300):
        p = rng.uniform(-3, 3, 2)
        if _dist_to_map(smap, p[None])[0] <= r + 0.02:
            continue
        pref = rng.uniform(-1.5, 1.5, 2)
        crowd = Crowd.from_arrays(
            p[None], (p + 100.0 * pref)[None], r, 100.0, max_speeds=1.5, static_map=smap,
            params=OrcaParams(time_horizon_obst=tau_o),
        )  # fmt: skip
        crowd.velocities[0] = rng.uniform(-1, 1, 2)  # the lines depend on the current velocity
        crowd.step(0.05)
        v = crowd.velocities[0]
        assert np.hypot(*v) <= 1.5 + 1e-9
        path = p[None] + np.linspace(0.0, tau_o, 401)[:, None] * v[None]
        assert _dist_to_map(smap, path).min() >= r - 1e-6
        checked += 1
    assert checked > 200


def test_neighbours_are_limited_to_neighbor_dist_and_max_neighbors():
    # 9 m apart, closing at 2 m/s: they would collide in 4.5 s < time_horizon.
    starts = [[0.0, 0.0], [9.0, 0.05]]
    goals = [[20.0, 0.0], [-20.0, 0.05]]
    far = Crowd.from_arrays(starts, goals, 0.3, 1.0, params=OrcaParams(neighbor_dist=8.0))
    far.velocities[:] = [[1.0, 0.0], [-1.0, 0.0]]
    far.step(0.05)
    np.testing.assert_array_equal(far.velocities[0], [1.0, 0.0])  # 9 m away: not a neighbour
    near = Crowd.from_arrays(starts, goals, 0.3, 1.0, params=OrcaParams(neighbor_dist=10.0))
    near.velocities[:] = [[1.0, 0.0], [-1.0, 0.0]]
    near.step(0.05)
    assert near.velocities[0, 1] != 0.0  # now it starts to step aside
    none = Crowd.from_arrays(
        starts, goals, 0.3, 1.0, params=OrcaParams(neighbor_dist=10.0, max_neighbors=0)
    )
    none.velocities[:] = [[1.0, 0.0], [-1.0, 0.0]]
    none.step(0.05)
    np.testing.assert_array_equal(none.velocities[0], [1.0, 0.0])


def test_max_neighbors_keeps_the_nearest():
    # Agent 0 walks +x; a standing agent sits right in front (2 m), another far behind (8 m).
    starts = [[0.0, 0.0], [2.0, 0.01], [-8.0, 0.0]]
    goals = [[20.0, 0.0], [2.0, 0.01], [-8.0, 0.0]]
    one = Crowd.from_arrays(starts, goals, 0.3, 1.0, params=OrcaParams(max_neighbors=1))
    two = Crowd.from_arrays(starts, goals, 0.3, 1.0, params=OrcaParams(max_neighbors=2))
    for c in (one, two):
        c.velocities[0] = [1.0, 0.0]
        c.step(0.05)
    # The one neighbour kept is the near blocker, so agent 0 reacts exactly as with both.
    np.testing.assert_array_equal(one.velocities[0], two.velocities[0])
    assert one.velocities[0, 0] < 1.0
