"""CADRL trained from scratch (imitation + RL) beats driving straight through a crowd of 4."""

from __future__ import annotations

import gymnasium as gym
import pytest

import ssw.envs  # noqa: F401
from ssw.policies.cadrl_train import TrainConfig, evaluate, train
from ssw.policies.straight import StraightPolicy


def _beats_straight(cfg: TrainConfig, episodes: int, margin: float) -> None:
    policy, stats = train(cfg)
    assert stats["imitation"]["demos_ok"] > 0.8 * cfg.demo_episodes
    cadrl = evaluate(policy, (4,), episodes, "val")["4"]
    straight = evaluate(StraightPolicy(), (4,), episodes, "val")["4"]
    assert cadrl["success"] >= straight["success"] + margin, (cadrl, straight)


def test_briefly_trained_cadrl_beats_straight_on_a_crowd_of_4():
    """The fast variant (~15 s): 30 demonstrations, 5 RL episodes."""
    _beats_straight(TrainConfig(seed=1, demo_episodes=30, rl_episodes=5), 30, 0.2)


@pytest.mark.slow
def test_cadrl_trained_for_a_few_minutes_beats_straight_on_a_crowd_of_4(run_env_episode):
    """The full check (~2-3 min on one core): 150 demonstrations, 300 RL episodes."""
    cfg = TrainConfig(seed=1, demo_episodes=150, rl_episodes=300)
    policy, _ = train(cfg)
    cadrl = evaluate(policy, (4,), 60, "val")["4"]
    straight = evaluate(StraightPolicy(), (4,), 60, "val")["4"]
    assert cadrl["success"] >= straight["success"] + 0.2, (cadrl, straight)
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    assert [run_env_episode(env, policy, s)[0] for s in range(4)] == ["reached"] * 4
