"""DWA: commands stay in the dynamic window; no collision with a wall ahead; reaches goals."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ssw.envs  # noqa: F401
from ssw.policies.dwa import DWAConfig, DWAPolicy, dynamic_window, rollout_arcs
from ssw.robot import jackal

ANGLES = np.linspace(-0.75 * math.pi, 0.75 * math.pi, 1081)


def test_dynamic_window_is_the_one_step_reachable_set():
    r, c = jackal(), DWAConfig()
    # Jackal: 20 m/s^2 and 25 rad/s^2 over 0.05 s -> +-1.0 m/s, +-1.25 rad/s.
    assert dynamic_window(0.5, 0.0, r, c) == pytest.approx((0.0, 1.0, -1.25, 1.25))
    assert dynamic_window(0.0, 3.5, r, c) == pytest.approx((0.0, 1.0, 2.25, 4.0))
    assert dynamic_window(1.8, -4.0, r, c) == pytest.approx((0.8, 1.0, -4.0, -2.75))


def test_rollout_arcs_are_exact_unicycle_arcs():
    t = np.array([0.5, 1.0, math.pi])
    tr = rollout_arcs(np.array([1.0, 2.0]), np.array([1.0, 0.0]), t)
    # v = 1, w = 1: the unit circle centred at (0, 1).
    assert tr[0, :, 0] == pytest.approx(np.sin(t))
    assert tr[0, :, 1] == pytest.approx(1.0 - np.cos(t))
    assert tr[0, :, 2] == pytest.approx(t)
    assert tr[1, :, 0] == pytest.approx(2.0 * t) and np.all(tr[1, :, 1] == 0.0)


@settings(max_examples=60, deadline=None)
@given(
    v0=st.floats(0.0, 2.0),
    w0=st.floats(-4.0, 4.0),
    dist=st.floats(0.5, 8.0),
    bearing=st.floats(-math.pi, math.pi),
    seed=st.integers(0, 2**16),
)
def test_never_commands_outside_the_dynamic_window(v0, w0, dist, bearing, seed):
    rng = np.random.default_rng(seed)
    scan = rng.uniform(0.2, 10.0, 1081)
    scan[rng.random(1081) < 0.5] = 10.0
    pol = DWAPolicy(angles=ANGLES, range_max=10.0)
    v, w = pol.act({"raw_scan": scan, "goal": np.array([dist, bearing, v0, w0])})
    r = jackal()
    v_max = min(pol.cfg.v_max_mps, r.max_v)
    eps = 1e-9
    assert max(0.0, min(v0 - r.max_acc_v * 0.05, v_max)) - eps <= v
    assert v <= min(v_max, v0 + r.max_acc_v * 0.05) + eps
    assert max(-r.max_w, w0 - r.max_acc_w * 0.05) - eps <= w <= min(r.max_w, w0 + 1.25) + eps


def test_decelerates_for_a_wall_straight_ahead(wall_scan):
    # Moving at 1 m/s, 0.5 m of clearance to a wall across the path; goal behind the wall.
    r = jackal()
    scan = wall_scan(r.radius_m + 0.5, None, ANGLES)
    pol = DWAPolicy(angles=ANGLES, range_max=10.0)
    v, _ = pol.act({"raw_scan": scan, "goal": np.array([3.0, 0.0, 1.0, 0.0])})
    # Every admissible straight-ish command must keep the padded disc off the wall for 2 s.
    assert v < 1.0
    assert pol.last_admissible > 0


def _wall_run(make_wall_scene, wall_x: float, cfg: DWAConfig, steps: int = 200):
    """DWA in front of a long wall across its path, the goal 1 m behind it."""
    from ssw.sim2d import World
    from ssw.task.observation import goal_feature

    scene = make_wall_scene(wall_x, None, (wall_x + 1.0, 0.0), half_length=30.0)
    world = World()
    state = world.load(scene, np.random.default_rng(0))
    pol = DWAPolicy(cfg)
    pol.reset({"scene": scene, "dt": scene.dt})
    poses, vels = [], []
    for _ in range(steps):
        obs = {
            "goal": goal_feature(state.pose, state.velocity, scene.robot.goal),
            "raw_scan": world.scans()[-1],
        }
        state = world.step(pol.act(obs))
        assert not state.collision
        assert state.nearest_obstacle_m > 0.05
        poses.append(state.pose.copy())
        vels.append(state.velocity.copy())
    return np.array(poses), np.array(vels), wall_x - 0.05  # the wall is 0.1 m thick


@pytest.mark.parametrize("wall_x", [1.5, 3.0])
def test_stops_before_a_wall_straight_ahead(make_wall_scene, wall_x):
    """Fox's plain DWA (min_vel_x = 0): it never touches the wall nor drives its disc past the
    wall face, and comes to a stop in front of it (the only progress is through the wall)."""
    poses, vels, face = _wall_run(make_wall_scene, wall_x, DWAConfig(min_vel_x=0.0))
    r = jackal().radius_m
    assert poses[:, 0].max() < face - r
    assert np.abs(vels[-40:, 0]).max() < 0.05
    assert poses[-1, 0] > face - r - 0.5


@pytest.mark.parametrize("wall_x", [1.5, 3.0])
def test_ros_order_stops_advancing_at_a_wall_and_turns_along_it(make_wall_scene, wall_x):
    """The default (ROS's forward-first order): no contact, never past the face; at the wall
    its speed toward the wall falls to zero and it turns away to drive along the wall."""
    poses, vels, face = _wall_run(make_wall_scene, wall_x, DWAConfig())
    r = jackal().radius_m
    assert poses[:, 0].max() < face - r
    x_speed = vels[:, 0] * np.cos(poses[:, 2])
    closest = int(np.argmax(poses[:, 0]))
    assert abs(x_speed[closest]) < 0.05
    assert np.abs(poses[-1, 1]) > 0.5  # moved along the wall


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_reaches_the_goal_in_an_empty_scene(run_env_episode, seed):
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    outcome, _, _ = run_env_episode(env, DWAPolicy(), seed)
    assert outcome == "reached"
