"""The gymnasium envs on the PyBullet backend (``backend="bullet"``, built by ssw.envs)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import ssw.envs  # noqa: F401  (registers the ids)
from ssw.bullet import World
from ssw.bullet.maps import load_map


def test_env_runs_on_the_bullet_world_and_replays_a_map():
    env = gym.make("ssw/Combined-v0", backend="bullet", action_mode="vw")
    try:
        check_env(env.unwrapped, skip_render_check=True)
        assert isinstance(env.unwrapped.world, World)
        scene = load_map("map2")
        obs, info = env.reset(seed=1, options={"scene": scene})
        assert env.unwrapped.scene == scene
        assert obs["scan"].shape == (40, 216) and obs["goal"].shape == (4,)
        assert info["raw_scan"].shape == (1081,)
        start = env.unwrapped.world.state().pose.copy()
        for _ in range(10):
            obs, _, terminated, truncated, info = env.step(np.array([0.5, 0.0]))
            assert not (terminated or truncated)
        moved = env.unwrapped.world.state().pose[:2] - start[:2]
        assert 0.2 < float(np.hypot(*moved)) < 0.3  # ~0.5 m/s for 0.5 s
    finally:
        env.close()
