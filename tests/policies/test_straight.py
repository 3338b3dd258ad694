"""StraightPolicy: the reference that heads at the goal and nothing else."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import ssw.envs  # noqa: F401
from ssw.policies.straight import StraightPolicy


def test_commands():
    pol = StraightPolicy()
    c = pol.cfg
    v, w = pol.act({"goal": np.array([3.0, 0.2, 0.0, 0.0])})
    assert (v, w) == (pytest.approx(c.speed_mps * math.cos(0.2)), pytest.approx(c.k_turn * 0.2))
    v, w = pol.act({"goal": np.array([3.0, -2.5, 0.0, 0.0])})
    assert v == 0.0 and w == -pol.robot.max_w  # turn in place, saturated


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reaches_the_goal_in_an_empty_scene(run_env_episode, seed):
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    outcome, _, t = run_env_episode(env, StraightPolicy(), seed)
    assert outcome == "reached"
