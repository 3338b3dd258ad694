"""The gymnasium envs: API compliance, determinism, replay, outcomes, render, vector envs."""

from __future__ import annotations

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from ssw.envs import ENV_IDS, BackendUnavailableError
from ssw.envs.render import ROBOT
from ssw.scene import Circle, RobotSpec, Scene
from ssw.seeding import SPLIT_OFFSETS, SPLIT_SIZE
from ssw.sim2d import LaserConfig


def line_scene(obstacles=(), goal=(4.0, 0.0), time_limit_s=25.0) -> Scene:
    return Scene(
        robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=goal),
        obstacles=tuple(obstacles),
        bounds=(-2.0, -3.0, 6.0, 3.0),
        time_limit_s=time_limit_s,
    )


def rollout(env, seed, n, options=None, action_seed=0):
    obs, _ = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(action_seed)
    out = [(obs["scan"].copy(), obs["goal"].copy(), 0.0)]
    for _ in range(n):
        a = rng.uniform(-1.5, 1.5, size=2).astype(np.float32)
        obs, r, term, trunc, _ = env.step(a)
        out.append((obs["scan"].copy(), obs["goal"].copy(), r))
        if term or trunc:
            break
    return out


def assert_same(a, b):
    assert len(a) == len(b)
    for (s1, g1, r1), (s2, g2, r2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(s1, s2)
        np.testing.assert_array_equal(g1, g2)
        assert r1 == r2


def test_import_pulls_neither_torch_nor_pybullet():
    code = (
        "import sys, ssw.envs, gymnasium as gym; "
        "env = gym.make('ssw/Empty-v0'); env.reset(seed=0); "
        "bad = [m for m in ('torch', 'pybullet', 'matplotlib') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_passes(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)
    assert env.unwrapped.generator == ENV_IDS[env_id]
    env.close()


def test_check_env_passes_direct_action_and_ego_reward():
    env = gym.make("ssw/Crowd-v0", action_mode="vw", reward="ego", n_beams=1081)
    check_env(env.unwrapped)
    assert env.action_space.high.tolist() == [2.0, 4.0]


def test_same_seed_gives_identical_episode():
    a = rollout(gym.make("ssw/Crowd-v0"), 11, 40)
    b = rollout(gym.make("ssw/Crowd-v0"), 11, 40)
    assert_same(a, b)
    c = rollout(gym.make("ssw/Crowd-v0"), 12, 40)
    assert not np.array_equal(a[0][0], c[0][0])


def test_options_replay_a_scene_and_a_scene_seed():
    env = gym.make("ssw/Combined-v0")
    first = rollout(env, 5, 30)
    scene = env.unwrapped.scene
    assert SPLIT_OFFSETS["train"] <= scene.seed < SPLIT_OFFSETS["train"] + SPLIT_SIZE
    # The same seed with the scene given replays the episode exactly (same laser noise too).
    assert_same(first, rollout(env, 5, 30, options={"scene": scene}))
    env.reset(seed=99, options={"scene_seed": scene.seed})
    assert env.unwrapped.scene == scene
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"scenes": scene})


def test_split_draws_its_seed_range():
    env = gym.make("ssw/Empty-v0", split="test")
    for s in range(3):
        env.reset(seed=s)
        assert (
            SPLIT_OFFSETS["test"] <= env.unwrapped.scene.seed < SPLIT_OFFSETS["test"] + SPLIT_SIZE
        )


@pytest.mark.parametrize(
    ("mode", "a"), [("paper", (np.nan, 0.0)), ("paper", (1.6, 0.0)), ("vw", (0.0, 4.5))]
)
def test_bad_action_raises(mode, a):
    env = gym.make("ssw/Empty-v0", action_mode=mode)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(a, dtype=np.float32))


def test_collision_terminates_with_minus_ten():
    env = gym.make("ssw/Empty-v0", action_mode="vw", reward="ego")
    scene = line_scene([Circle(center=(1.5, 0.0), radius=0.3)])
    env.reset(seed=0, options={"scene": scene})
    for _ in range(100):
        obs, r, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        if term or trunc:
            break
    assert term and not trunc and info["outcome"] == "collision"
    assert info["r_ego"] == -10.0 and info["ego_violation"]
    d = math.hypot(*(env.unwrapped.state.pose[:2] - np.array(scene.robot.goal)))
    assert info["r_goal"] == pytest.approx(-0.01 * d / 4.0)
    assert r == pytest.approx(-10.0 + info["r_goal"])
    # 0.05 m per step: the first step whose footprint touches the disc.
    x = env.unwrapped.state.pose[0]
    assert 1.5 - 0.3 - 0.309 - 1e-9 <= x < 1.5 - 0.3 - 0.309 + 0.0501
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(2, np.float32))


def test_reaching_terminates_with_plus_ten():
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    env.reset(seed=0, options={"scene": line_scene(goal=(1.0, 0.0))})
    for _ in range(100):
        obs, r, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        if term or trunc:
            break
    assert term and not trunc and info["outcome"] == "reached"
    assert info["r_goal"] == 10.0 and r == 10.0  # nothing around: R_e = R_s = 0
    assert obs["goal"][0] <= 0.3 + 1e-6


def test_timeout_truncates():
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    env.reset(seed=0, options={"scene": line_scene(time_limit_s=0.5)})
    flags = [env.step(np.zeros(2, np.float32))[2:4] for _ in range(10)]
    assert flags[:-1] == [(False, False)] * 9 and flags[-1] == (False, True)


def test_reward_terms_add_up_in_info():
    for mode in ("ego", "social"):
        env = gym.make("ssw/Crowd-v0", reward=mode)
        env.reset(seed=3)
        rng = np.random.default_rng(0)
        for _ in range(30):
            _, r, term, trunc, info = env.step(rng.uniform(-1.5, 1.5, 2).astype(np.float32))
            expected = (
                info["r_ego"] + info["r_goal"] + (info["r_social"] if mode == "social" else 0)
            )
            assert r == pytest.approx(expected, abs=1e-12)
            assert isinstance(info["social_violations"], int)
            assert info["raw_scan"].shape == (1081,)
            if term or trunc:
                break


def test_observation_goal_feature_at_reset():
    env = gym.make("ssw/Empty-v0", n_beams=108)
    obs, info = env.reset(seed=0, options={"scene": line_scene(goal=(3.0, 4.0))})
    np.testing.assert_allclose(obs["goal"], [5.0, math.atan2(4.0, 3.0), 0.0, 0.0], atol=1e-6)
    assert obs["scan"].shape == (40, 108) and env.observation_space.contains(obs)
    # At reset the history is 40 copies of the load frame.
    assert np.all(obs["scan"] == obs["scan"][-1])


def test_render_draws_the_robot():
    env = gym.make("ssw/Empty-v0", render_mode="rgb_array", render_size=(400, 300))
    env.reset(seed=0, options={"scene": line_scene([Circle(center=(3.0, 1.0), radius=0.5)])})
    frame = env.render()
    assert frame.shape == (300, 400, 3) and frame.dtype == np.uint8
    # Scene bounds 8 x 6 m in 380 x 280 px: 46.67 px/m; the robot disc r_i = 0.309 m at (0, 0).
    scale = min(380 / 8.0, 280 / 6.0)
    robot = np.all(frame == np.array(ROBOT, np.uint8), axis=-1)
    ys, xs = np.nonzero(robot)
    area = math.pi * (0.309 * scale) ** 2
    assert 0.8 * area < len(xs) < 1.1 * area
    cx = 0.5 * (400 - scale * 8.0) + scale * 2.0  # world x = 0
    cy = 0.5 * (300 + scale * 6.0) - scale * 3.0  # world y = 0
    assert abs(xs.mean() - cx) < 2.0 and abs(ys.mean() - cy) < 2.0
    assert gym.make("ssw/Empty-v0").unwrapped.render() is None  # no render_mode


def test_bullet_backend_missing_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ssw.bullet", None)  # as if it were not installed
    with pytest.raises(BackendUnavailableError, match="ssw.bullet"):
        gym.make("ssw/Empty-v0", backend="bullet")


def test_bad_kwargs_are_rejected():
    with pytest.raises(ValueError, match="reward"):
        gym.make("ssw/Empty-v0", reward="greedy")
    with pytest.raises(ValueError, match="split"):
        gym.make("ssw/Empty-v0", split="dev")
    with pytest.raises(ValueError, match="backend"):
        gym.make("ssw/Empty-v0", backend="3d")
    with pytest.raises(ValueError, match="n_beams"):
        gym.make("ssw/Empty-v0", n_beams=2000)
    with pytest.raises(ValueError, match="generator_cfg"):
        gym.make("ssw/Empty-v0", generator_cfg={"no_such_field": 1})


def test_noise_free_laser_option():
    env = gym.make("ssw/Empty-v0", laser=LaserConfig(noise_std=0.0, dropout_prob=0.0))
    obs, info = env.reset(seed=0, options={"scene": line_scene([Circle((2.0, 0.0), 0.5)])})
    # The beam straight ahead (index 540) from the laser mount at x = 0.12 m: 2 - 0.5 - 0.12.
    assert info["raw_scan"][540] == pytest.approx(2.0 - 0.5 - 0.12, abs=1e-5)


@pytest.mark.parametrize("kind", ["sync", "async"])
def test_vector_envs(kind):
    fns = [lambda: gym.make("ssw/Crowd-v0") for _ in range(2)]
    venv = gym.vector.SyncVectorEnv(fns) if kind == "sync" else gym.vector.AsyncVectorEnv(fns)
    try:
        obs, info = venv.reset(seed=4)
        assert obs["scan"].shape == (2, 40, 216) and obs["goal"].shape == (2, 4)
        assert not np.array_equal(obs["scan"][0], obs["scan"][1])  # seeds 4 and 5
        for _ in range(5):
            obs, r, term, trunc, info = venv.step(venv.action_space.sample())
        assert r.shape == (2,) and info["raw_scan"].shape == (2, 1081)
        assert venv.observation_space.contains(obs)
    finally:
        venv.close()


def test_env_module_exports():
    assert set(ENV_IDS.values()) == {"empty", "mapless", "crowd", "combined", "train"}
