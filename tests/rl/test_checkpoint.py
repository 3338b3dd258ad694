"""Checkpoints: save -> load gives identical actions; missing / corrupt files fail clearly."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ssw.policies.ddpg import DDPGPolicy
from ssw.rl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from ssw.rl.config import TrainConfig
from ssw.rl.ddpg import DDPG, DDPGConfig
from ssw.rl.networks import NetConfig
from ssw.rl.trainer import policy_payload
from ssw.task.action import paper_action_to_cmd

SMALL = NetConfig(conv_channels=4, trunk_dim=16, hidden_dim=16)


def _obs(rng):
    return {
        "scan": rng.uniform(0, 10, (40, 216)).astype(np.float32),
        "goal": np.array([rng.uniform(0, 8), rng.uniform(-3, 3), 0.5, 0.1], dtype=np.float32),
    }


def test_save_load_gives_identical_actions(tmp_path):
    agent = DDPG(SMALL, DDPGConfig(), seed=0)
    with torch.no_grad():  # make the output non-trivial
        agent.actor.out.weight.mul_(300)
    path = save_checkpoint(
        tmp_path / "p.pt", policy_payload(agent, TrainConfig(net=SMALL), {"env_steps": 7}), "policy"
    )
    policy = DDPGPolicy.load(path)
    assert policy.meta["env_steps"] == 7 and policy.privileged is False
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs = _obs(rng)
        a = agent.act(obs["scan"], obs["goal"])
        assert np.array_equal(policy.paper_action(obs), a.astype(np.float32))
        cmd = policy.act(obs)
        assert np.array_equal(cmd, paper_action_to_cmd(a.astype(np.float32), policy.robot))
        assert 0.0 <= cmd[0] <= 2.0 and abs(cmd[1]) <= np.pi
    assert abs(a).max() > 0.1


def test_policy_checkpoint_is_small(tmp_path):
    agent = DDPG(NetConfig(), DDPGConfig(), seed=0)
    path = save_checkpoint(tmp_path / "p.pt", policy_payload(agent, TrainConfig(), {}), "policy")
    assert path.stat().st_size < 3_000_000  # actor + critic weights + configs


def test_missing_checkpoint_names_the_file(tmp_path):
    p = tmp_path / "nope.pt"
    with pytest.raises(CheckpointError) as e:
        DDPGPolicy.load(p)
    msg = str(e.value)
    assert str(p) in msg and "no such file" in msg and "\n" not in msg


@pytest.mark.parametrize("content", [b"", b"garbage" * 10, b"PK\x03\x04broken zip"])
def test_corrupt_checkpoint_names_the_file(tmp_path, content):
    p = tmp_path / "bad.pt"
    p.write_bytes(content)
    with pytest.raises(CheckpointError) as e:
        load_checkpoint(p)
    assert str(p) in str(e.value) and "corrupt" in str(e.value) and "\n" not in str(e.value)


def test_truncated_checkpoint_fails_clearly(tmp_path):
    agent = DDPG(SMALL, DDPGConfig(), seed=0)
    good = save_checkpoint(
        tmp_path / "g.pt", policy_payload(agent, TrainConfig(net=SMALL), {}), "policy"
    )
    data = good.read_bytes()
    cut = tmp_path / "cut.pt"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="cut.pt"):
        DDPGPolicy.load(cut)


def test_foreign_and_wrong_kind_checkpoints(tmp_path):
    p = tmp_path / "foreign.pt"
    torch.save({"state_dict": {}}, p)
    with pytest.raises(CheckpointError, match="not an ssw DDPG checkpoint"):
        load_checkpoint(p)
    agent = DDPG(SMALL, DDPGConfig(), seed=0)
    q = save_checkpoint(
        tmp_path / "p.pt", policy_payload(agent, TrainConfig(net=SMALL), {}), "policy"
    )
    with pytest.raises(CheckpointError, match="need 'train'"):
        load_checkpoint(q, kind="train")


def test_atomic_save_leaves_no_temp_files(tmp_path):
    agent = DDPG(SMALL, DDPGConfig(), seed=0)
    for _ in range(2):
        save_checkpoint(
            tmp_path / "p.pt", policy_payload(agent, TrainConfig(net=SMALL), {}), "policy"
        )
    assert [x.name for x in tmp_path.iterdir()] == ["p.pt"]
