"""Greedy baseline: open-direction choice on exact scans, and closed-loop behaviour."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import ssw.envs  # noqa: F401  (registers the env ids)
from ssw.policies.greedy import (
    GreedyConfig,
    GreedyPolicy,
    corridor_free_length,
    free_range_profile,
)
from ssw.policies.laser_points import scan_points
from ssw.robot import jackal


def test_corridor_free_length_exact():
    r = 0.4
    pts = np.array([[3.0, 0.0], [2.0, 0.3], [1.0, 0.5], [-1.0, 0.0]])
    # (2, 0.3): the disc touches it after 2 - sqrt(0.4^2 - 0.3^2); (1, 0.5) is outside the band.
    assert corridor_free_length(pts, 0.0, r) == pytest.approx(2.0 - math.sqrt(0.16 - 0.09))
    assert corridor_free_length(pts, math.pi / 2, r) == math.inf
    assert corridor_free_length(np.zeros((0, 2)), 0.0, r) == math.inf


@pytest.mark.parametrize("seed", range(3))
def test_free_range_profile_matches_the_corridor_length(angles, seed):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.2, 10.0, len(angles))
    r[rng.random(len(angles)) < 0.3] = 10.0
    pts = scan_points(r, angles, jackal(), 10.0)
    dirs = angles[::3]
    prof = free_range_profile(pts, dirs, 0.41, 3.0)
    ref = [min(3.0, corridor_free_length(pts, d, 0.41)) for d in dirs]
    assert prof == pytest.approx(ref, abs=1e-12)


def test_empty_scan_drives_straight_at_the_goal(angles):
    pol = GreedyPolicy(angles=angles, range_max=10.0)
    pol.reset({})
    scan = np.full(len(angles), 10.0, np.float32)
    cfg = pol.cfg
    v, w = pol.act({"raw_scan": scan, "goal": np.array([4.0, 0.3, 0.0, 0.0])})
    assert pol.last_target_rad == pytest.approx(0.3)
    assert w == pytest.approx(cfg.k_p * 0.3)
    assert v == pytest.approx(cfg.v_max_mps * math.cos(0.3))
    v, w = pol.act({"raw_scan": scan, "goal": np.array([4.0, 0.0, 0.0, 0.0])})
    assert (v, w) == (pytest.approx(cfg.v_max_mps), 0.0)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_turns_toward_the_open_side_of_a_wall_with_a_gap(angles, wall_scan, side):
    # Wall 2 m ahead, an opening from y = 0.8 to 2.0 on one side; the goal straight ahead behind.
    gap = (0.8, 2.0) if side > 0 else (-2.0, -0.8)
    scan = wall_scan(2.0, gap, angles)
    pol = GreedyPolicy(angles=angles, range_max=10.0)
    pol.reset({})
    v, w = pol.act({"raw_scan": scan, "goal": np.array([4.0, 0.0, 0.0, 0.0])})
    # The chosen beam crosses the wall line inside the gap.
    y_at_wall = (2.0 - jackal().laser_xyz[0]) * math.tan(pol.last_target_rad)
    assert gap[0] < y_at_wall < gap[1]
    assert np.sign(w) == side and abs(w) > 0.5


def test_speed_is_scaled_by_the_free_range_ahead(angles, wall_scan):
    # A 0.4 m wide board 1 m ahead (robot frame x = 1) blocks the corridor; the goal behind it.
    pol = GreedyPolicy(angles=angles, range_max=10.0)
    scan = wall_scan(1.0, None, angles, span=(-0.2, 0.2))
    v, _ = pol.act({"raw_scan": scan, "goal": np.array([4.0, 0.0, 0.0, 0.0])})
    cfg = pol.cfg
    assert 0.0 < abs(pol.last_target_rad) < cfg.turn_in_place_rad
    free = 1.0 - (jackal().radius_m + cfg.margin_m)  # the disc touches the board's middle
    scale = (free - cfg.stop_dist_m) / (cfg.slow_dist_m - cfg.stop_dist_m)
    assert v == pytest.approx(cfg.v_max_mps * scale * math.cos(pol.last_target_rad), rel=1e-6)
    # Nearer than the stop distance: no forward motion.
    v, _ = pol.act({"raw_scan": scan * 0 + 0.5, "goal": np.array([4.0, 0.0, 0.0, 0.0])})
    assert v == 0.0


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_goes_through_the_gap_in_the_2d_world(make_wall_scene, side):
    from ssw.sim2d import World
    from ssw.task.observation import goal_feature

    gap = (0.8, 2.2) if side > 0 else (-2.2, -0.8)
    scene = make_wall_scene(2.0, gap, (4.0, 0.0))
    world = World()
    state = world.load(scene, np.random.default_rng(0))
    pol = GreedyPolicy()
    pol.reset({"scene": scene, "dt": scene.dt})
    robot = jackal()
    crossed_y = None
    for _ in range(int(scene.time_limit_s / scene.dt)):
        obs = {
            "goal": goal_feature(state.pose, state.velocity, scene.robot.goal),
            "raw_scan": world.scans()[-1],
        }
        x_before = state.pose[0]
        state = world.step(pol.act(obs))
        assert not state.collision
        if x_before < 2.0 <= state.pose[0]:
            crossed_y = state.pose[1]
        if math.dist(state.pose[:2], scene.robot.goal) <= scene.goal_tolerance_m:
            break
    assert math.dist(state.pose[:2], scene.robot.goal) <= scene.goal_tolerance_m
    assert crossed_y is not None
    assert gap[0] + robot.radius_m < crossed_y < gap[1] - robot.radius_m


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_reaches_the_goal_in_an_empty_scene_along_a_straight_line(run_env_episode, seed):
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    outcome, poses, _ = run_env_episode(env, GreedyPolicy(), seed)
    assert outcome == "reached"
    p = np.asarray(poses)
    goal = np.asarray(env.unwrapped.scene.robot.goal)
    path = np.hypot(*np.diff(p[:, :2], axis=0).T).sum()
    assert path < 1.03 * math.dist(p[0, :2], goal)
    # After 2.5 s it points straight at the goal (the P controller converged).
    bearing = np.arctan2(goal[1] - p[50:, 1], goal[0] - p[50:, 0]) - p[50:, 2]
    assert np.abs(np.angle(np.exp(1j * bearing))).max() < 0.02


def test_config_is_used():
    pol = GreedyPolicy(GreedyConfig(v_max_mps=0.5), angles=np.linspace(-2.3, 2.3, 1081))
    v, _ = pol.act({"raw_scan": np.full(1081, 10.0), "goal": np.array([4.0, 0.0, 0.0, 0.0])})
    assert v == pytest.approx(0.5)
