"""Shared helpers of the deploy tests: small policies that record what they see."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest


class FixedPolicy:
    """Returns one command and records every observation it is given."""

    name = "fixed"
    privileged = False

    def __init__(self, cmd=(1.0, 0.5)) -> None:
        self.cmd = np.asarray(cmd, dtype=float)
        self.seen: list[dict[str, Any]] = []
        self.resets = 0

    def reset(self, scene_info: dict[str, Any]) -> None:
        self.resets += 1

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        self.seen.append({k: np.array(v, copy=True) for k, v in obs.items()})
        return self.cmd.copy()


def random_actor(seed: int = 0):
    """A DDPG actor with random weights and a last layer scaled up so its actions are large
    (the DDPG init makes them ~0), so the robot drives and turns."""
    import torch

    from ssw.rl.networks import Actor, NetConfig

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        actor = Actor(NetConfig())
        torch.nn.init.normal_(actor.out.weight, std=0.3)
        torch.nn.init.normal_(actor.out.bias, std=0.3)
    return actor.eval()


class Recording:
    """Wraps a policy and records every observation it is given."""

    privileged = False

    def __init__(self, policy) -> None:
        self.policy = policy
        self.name = getattr(policy, "name", "recorded")
        self.seen: list[dict[str, Any]] = []

    def reset(self, scene_info: dict[str, Any]) -> None:
        self.policy.reset(scene_info)

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        self.seen.append({k: np.array(v, copy=True) for k, v in obs.items()})
        return self.policy.act(obs)


@pytest.fixture
def fixed_policy():
    return FixedPolicy()


@pytest.fixture
def make_fixed_policy():
    return FixedPolicy


@pytest.fixture
def make_actor_policy():
    """make_actor_policy(seed) -> (a recorded DDPGPolicy of a random actor, the actor)."""

    def make(seed: int = 0):
        from ssw.policies.ddpg import DDPGPolicy

        actor = random_actor(seed)
        return Recording(DDPGPolicy(actor)), actor

    return make
