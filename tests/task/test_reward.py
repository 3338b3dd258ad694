"""Every reward case of the paper against its formula at hand-picked states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.task.reward import (
    RewardConfig,
    compute_reward,
    ego_reward,
    goal_reward,
    rectangles_intersect,
    robot_zone,
    social_reward,
    social_violations,
    social_zone,
)

R_I = 0.309


def rect(x0, y0, x1, y1):
    """Axis-aligned rectangle corners, counter-clockwise."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def diamond(cx, cy, h):
    """A square rotated 45 deg: vertices at distance h from the centre along the axes."""
    return np.array([[cx, cy - h], [cx + h, cy], [cx, cy + h], [cx - h, cy]], dtype=float)


# ------------------------------------------------------------------ ego


def test_collision_is_minus_ten(make_state):
    assert ego_reward(make_state(collision=True, nearest_obstacle_m=0.0)) == (-10.0, True)


@pytest.mark.parametrize("clearance", [0.0, 0.1, 0.25, 0.39])
def test_inside_ego_zone(make_state, clearance):
    s = make_state(nearest_pedestrian_m=clearance, nearest_obstacle_m=3.0)
    d = clearance + R_I  # from the robot centre
    r, viol = ego_reward(s)
    assert viol and r == pytest.approx(-0.25 * (1.0 - d / (R_I + 0.4)), abs=1e-12)


def test_ego_zone_hand_value_and_outside(make_state):
    # d = 0.2 + 0.309 = 0.509 m from the centre; zone radius 0.709 m.
    r, _ = ego_reward(make_state(nearest_obstacle_m=0.2))
    assert r == pytest.approx(-0.25 * 0.2 / 0.709, abs=1e-12)  # 1 - 0.509/0.709 = 0.2/0.709
    assert ego_reward(make_state(nearest_obstacle_m=0.4)) == (0.0, False)  # on the boundary
    assert ego_reward(make_state(nearest_obstacle_m=0.41)) == (0.0, False)
    assert ego_reward(make_state()) == (0.0, False)  # nothing around: inf clearance


def test_ego_margin_is_configurable(make_state):
    r, viol = ego_reward(make_state(nearest_obstacle_m=0.5), RewardConfig(ego_margin_m=0.691))
    assert viol and r == pytest.approx(-0.25 * (1 - 0.809 / 1.0))


# ------------------------------------------------------------------ social zones


def test_social_zone_corners_hand_worked():
    z = social_zone((1.0, 2.0), math.pi / 2, 1.0, 0.3)
    # length = 0.15 + 0.5 + 0.77 = 1.42 along +y, width +-0.3 across.
    np.testing.assert_allclose(z, [[1.3, 2.0], [1.3, 3.42], [0.7, 3.42], [0.7, 2.0]], atol=1e-12)


def test_robot_zone_follows_velocity_sign(make_state):
    fwd = robot_zone(make_state(pose=(0, 0, 0), velocity=(1.0, 0.0)))
    assert fwd[:, 0].min() == pytest.approx(0.0) and fwd[:, 0].max() == pytest.approx(
        R_I / 2 + 0.5 + 0.77
    )
    rev = robot_zone(make_state(pose=(0, 0, 0), velocity=(-1.0, 0.0)))
    assert rev[:, 0].max() == pytest.approx(0.0) and rev[:, 0].min() == pytest.approx(
        -(R_I / 2 + 0.5 + 0.77)
    )
    still = robot_zone(make_state(pose=(0, 0, 0), velocity=(0.0, 1.0)))
    assert still[:, 0].max() == pytest.approx(R_I / 2 + 0.5)


def test_sat_touching_edges_intersect():
    assert rectangles_intersect(rect(0, 0, 1, 1), rect(1, 0, 2, 1))
    assert rectangles_intersect(rect(0, 0, 1, 1), rect(1, 1, 2, 2))  # corner to corner


def test_sat_separated_by_a_few_cm():
    assert not rectangles_intersect(rect(0, 0, 1, 1), rect(1.03, 0, 2, 1))
    assert not rectangles_intersect(rect(0, 0, 1, 1), rect(0, 1.02, 1, 2))


def test_sat_rotated_45_degrees():
    a = rect(0, 0, 1, 1)
    assert not rectangles_intersect(a, diamond(1.6, 0.5, 0.5))  # tip at x = 1.1
    assert rectangles_intersect(a, diamond(1.4, 0.5, 0.5))  # tip at x = 0.9
    # Bounding boxes overlap in [0.85, 1]^2 but the diamond's edge separates them:
    # |1 - 1.5| + |1 - 1.5| = 1.0 > 0.65 at the square's corner.
    assert not rectangles_intersect(a, diamond(1.5, 1.5, 0.65))
    assert rectangles_intersect(a, diamond(1.5, 1.5, 1.0))  # the corner is on its edge
    assert rectangles_intersect(a, diamond(1.5, 1.5, 1.05))


def test_sat_one_inside_the_other_and_broadcast():
    a, b = rect(0, 0, 1, 1), rect(0.4, 0.4, 0.6, 0.6)
    assert rectangles_intersect(a, b) and rectangles_intersect(b, a)
    many = np.stack([rect(0.4, 0.4, 0.6, 0.6), rect(1.03, 0, 2, 1), diamond(1.4, 0.5, 0.5)])
    np.testing.assert_array_equal(rectangles_intersect(a[None], many), [True, False, True])


# ------------------------------------------------------------------ social reward


def crowd_state(make_state, velocity=(1.0, 0.0)):
    # Robot at the origin facing +x at 1 m/s: its zone is x in [0, 1.4245], |y| <= 0.309.
    peds = [
        (2.0, 0.0, -1.0, 0.0, 0.3, 1),  # head-on, zone x in [0.58, 2.0]: violation
        (0.0, 3.0, 0.0, 1.0, 0.3, 1),  # walking away on the left: no violation
        (1.0, -1.0, 0.0, 1.0, 0.3, 1),  # crossing, zone y in [-1, 0.42]: violation
        (1.0, 0.8, 0.0, 0.0, 0.3, 1),  # standing: considered, never a violation
        (1.0, 0.35, 0.05, 0.0, 0.3, 1),  # drifting at 0.05 m/s: below 0.1, not "moving"
        (6.0, 0.0, -1.0, 0.0, 0.3, 1),  # 6 m away: not considered
        (0.5, 0.5, 1.0, 0.0, 0.3, 0),  # not entered yet: not considered
    ]
    return make_state(pose=(0.0, 0.0, 0.0), velocity=velocity, peds=peds)


def test_k_of_n_social_violations(make_state):
    s = crowd_state(make_state)
    k, n, mask = social_violations(s)
    assert (k, n) == (2, 5)
    np.testing.assert_array_equal(mask, [True, False, True, False, False, False, False])
    r, k, n = social_reward(s)
    assert r == pytest.approx(-0.1 * 2 / 5) and (k, n) == (2, 5)


def test_social_thresholds_are_configurable(make_state):
    s = crowd_state(make_state)
    # Radius 7 m takes the far pedestrian in (its zone misses the robot's: x in [4.58, 6]).
    assert social_reward(s, RewardConfig(social_radius_m=7.0))[1:] == (2, 6)
    # A 0.01 m/s threshold makes the drifter at (1, 0.35) moving; its zone overlaps the robot's.
    assert social_reward(s, RewardConfig(moving_speed_mps=0.01))[1:] == (3, 5)
    # Look-ahead 0.3 s: robot zone x in [0, 0.9545]; head-on zone x in [1.05, 2] misses it,
    # the crossing one (x in [0.7, 1.3], y in [-1, -0.05]) still overlaps.
    assert social_reward(s, RewardConfig(social_horizon_s=0.3))[1:] == (1, 5)
    # No headway at all but d_min = 0.2: the crossing zone y in [-1, -0.65] misses too.
    assert social_reward(s, RewardConfig(social_d_min_m=0.2, social_horizon_s=0.0))[1:] == (0, 5)


def test_no_pedestrian_considered_gives_zero(make_state):
    assert social_reward(make_state()) == (0.0, 0, 0)
    far = make_state(peds=[(9.0, 0.0, -1.0, 0.0, 0.3, 1)])
    assert social_reward(far) == (0.0, 0, 0)


# ------------------------------------------------------------------ goal and total


def test_reaching_is_plus_ten_and_distance_term(make_state):
    goal = (5.0, 0.0)
    assert goal_reward(make_state(pose=(4.8, 0.0, 0.0)), goal, 5.0, 0.3) == (10.0, True)
    r, reached = goal_reward(make_state(pose=(3.0, 0.0, 0.0)), goal, 5.0, 0.3)
    assert not reached and r == pytest.approx(-0.01 * 2.0 / 5.0)
    r, _ = goal_reward(make_state(pose=(5.0, 0.31, 0.0)), goal, 5.0, 0.3)
    assert r == pytest.approx(-0.01 * 0.31 / 5.0)


def test_collision_on_the_goal_is_not_a_reach(make_state):
    s = make_state(pose=(5.0, 0.1, 0.0), collision=True)
    r, reached = goal_reward(s, (5.0, 0.0), 5.0, 0.3)
    assert not reached and r == pytest.approx(-0.01 * 0.1 / 5.0)


def test_total_ego_vs_social(make_state):
    s = crowd_state(make_state)
    s.nearest_pedestrian_m = 0.2
    social = compute_reward(s, (5.0, 0.0), 5.0, 0.3, "social")
    ego = compute_reward(s, (5.0, 0.0), 5.0, 0.3, "ego")
    r_e = -0.25 * 0.2 / 0.709
    r_s = -0.1 * 2 / 5
    r_g = -0.01 * 5.0 / 5.0
    assert social.total == pytest.approx(r_e + r_s + r_g)
    assert ego.total == pytest.approx(r_e + r_g)
    assert ego.social == pytest.approx(r_s) and ego.social_violations == 2  # still reported
    assert social.ego_violation and not social.reached and social.considered == 5
    with pytest.raises(ValueError, match="reward mode"):
        compute_reward(s, (5.0, 0.0), 5.0, 0.3, "both")


def test_reward_config_rejects_nonsense():
    with pytest.raises(ValueError, match="social_radius_m"):
        RewardConfig(social_radius_m=0.0)


def test_compiled_social_test_agrees_with_corner_sat(make_state):
    """The kernel behind social_violations equals robot_zone vs social_zone by corners."""
    rng = np.random.default_rng(7)
    cfg = RewardConfig()
    n_hits = 0
    for _ in range(300):
        n = 10
        peds = np.c_[
            rng.uniform(-3, 3, (n, 2)),
            rng.uniform(-1.5, 1.5, (n, 2)),
            rng.uniform(0.2, 0.4, n),
            rng.random(n) < 0.9,
        ]
        s = make_state(
            pose=(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi)),
            velocity=(rng.uniform(-2, 2), 0.0),
            peds=peds,
        )
        k, considered, mask = social_violations(s, cfg)
        speed = np.hypot(s.ped_vel[:, 0], s.ped_vel[:, 1])
        dist = np.hypot(*(s.ped_pos - s.pose[:2]).T)
        near = s.ped_active & (dist <= 5.0)
        zones = social_zone(
            s.ped_pos, np.arctan2(s.ped_vel[:, 1], s.ped_vel[:, 0]), speed, s.ped_radius, cfg
        )
        ref = near & (speed > 0.1) & rectangles_intersect(robot_zone(s, cfg)[None], zones)
        np.testing.assert_array_equal(mask, ref)
        assert (k, considered) == (int(ref.sum()), int(near.sum()))
        n_hits += k
    assert n_hits > 100  # the sample exercised both outcomes
