"""Near-range inputs (NetConfig.near_sectors, a departure from the paper, off by default): the
frames read back from the conv patches, the features against numpy, and the zero-column
widening that lets a fine-tune start from exactly a checkpoint of the paper's network."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ssw.policies.ddpg import DDPGPolicy
from ssw.rl.checkpoint import save_checkpoint
from ssw.rl.config import TrainConfig
from ssw.rl.ddpg import DDPG, DDPGConfig
from ssw.rl.networks import (
    NetConfig,
    expand_near_weights,
    frame_from_patches,
    near_range_features,
    scan_blocks,
    scan_patches,
)
from ssw.rl.trainer import load_init_weights, policy_payload


def _scan(b: int = 4, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(b, 40, 216, generator=g) * 12.0  # some beyond near_range_m and range_max


@pytest.mark.parametrize(
    "kernel,stride", [((4, 16), (4, 8)), ((3, 15), (1, 3)), ((5, 24), (5, 12))]
)
def test_frames_read_back_from_patches_exactly(kernel, stride):
    cfg = NetConfig(conv_kernel=kernel, conv_stride=stride, pool=(1, 1))
    scan = _scan()
    p = scan_patches(scan, cfg)
    for row in (39, 29, 20, 0):
        assert torch.equal(frame_from_patches(p, row, cfg), scan[:, row])


@pytest.mark.parametrize("kernel,stride", [((4, 16), (4, 8)), ((2, 6), (2, 3))])
def test_frames_and_near_features_read_back_from_blocks_exactly(kernel, stride):
    # The trainer's batches come as blocks (scan_blocks) where the conv allows it.
    cfg = NetConfig(conv_kernel=kernel, conv_stride=stride, pool=(1, 1), near_sectors=12)
    scan = _scan()
    x = scan_blocks(scan, cfg)
    for row in range(40):
        assert torch.equal(frame_from_patches(x, row, cfg), scan[:, row])
    ref = near_range_features(scan_patches(scan, cfg), cfg)
    assert torch.equal(near_range_features(x, cfg), ref)
    with pytest.raises(ValueError, match="do not tile"):
        scan_blocks(scan, NetConfig(conv_kernel=(3, 15), conv_stride=(1, 5), pool=(1, 1)))


def test_near_features_match_numpy():
    cfg = NetConfig(near_sectors=12, near_lag_frames=10, near_range_m=5.0)
    scan = _scan(3)
    scan[0, 39, 18:36] = 10.0
    scan[0, 39, 20] = 0.7  # sector 1's nearest return, 0.7 m
    scan[0, 29, 18:36] = 9.0  # and 0.25 s before, nothing nearer than 9 m (saturates at 5 m)
    f = near_range_features(scan_patches(scan, cfg), cfg).numpy()
    s = scan.numpy()
    d_now = np.minimum(s[:, 39].reshape(3, 12, 18).min(-1), 5.0)
    d_lag = np.minimum(s[:, 29].reshape(3, 12, 18).min(-1), 5.0)
    np.testing.assert_allclose(f[:, :12], 1.0 - d_now / 5.0, atol=1e-6)
    np.testing.assert_allclose(f[:, 12:], (d_lag - d_now) / 5.0, atol=1e-6)
    assert f.shape == (3, 24)
    assert f[0, 1] == pytest.approx(1.0 - 0.7 / 5.0, abs=1e-6)  # proximity 0.86
    assert f[0, 13] == pytest.approx((5.0 - 0.7) / 5.0, abs=1e-6)  # closing 0.86


def test_bad_near_configs_are_rejected():
    with pytest.raises(ValueError, match="must divide n_beams 216"):
        NetConfig(near_sectors=10)
    with pytest.raises(ValueError, match="near_lag_frames must be in"):
        NetConfig(near_sectors=12, near_lag_frames=40)
    with pytest.raises(ValueError, match="must tile every beam"):
        NetConfig(near_sectors=12, conv_kernel=(3, 15), conv_stride=(1, 5))
    with pytest.raises(ValueError, match="frame 39 of o_m is in no conv patch"):
        NetConfig(near_sectors=12, conv_kernel=(2, 16), conv_stride=(4, 8), pool=(1, 1))
    with pytest.raises(ValueError, match="near_range_m must be > 0"):
        NetConfig(near_sectors=12, near_range_m=0.0)


def test_widened_networks_compute_the_same_function_and_learn_the_new_inputs(tmp_path):
    paper, near = NetConfig(), NetConfig(near_sectors=12)
    src = DDPG(paper, DDPGConfig(), seed=3)
    actor, critic = src.actor, src.critic
    torch.nn.init.normal_(actor.out.weight, std=0.3)  # outputs away from 0 so they compare
    ckpt = tmp_path / "paper.pt"
    save_checkpoint(ckpt, policy_payload(src, TrainConfig(net=paper), {}), "policy")
    agent = DDPG(near, DDPGConfig(), seed=0)
    load_init_weights(agent, str(ckpt))
    scan, goal = _scan(8, seed=1), torch.tensor([[4.0, 0.5, 1.0, -0.2]]).repeat(8, 1)
    action = torch.rand(8, 2) * 3.0 - 1.5
    with torch.no_grad():
        assert torch.allclose(agent.actor(scan, goal), actor(scan, goal), atol=1e-6)
        assert torch.allclose(
            agent.critic(scan, goal, action), critic(scan, goal, action), atol=1e-5
        )
        assert torch.allclose(agent.actor_target(scan, goal), actor(scan, goal), atol=1e-6)
    w = agent.critic.fc.weight
    assert w.shape == (128, 128 + 24 + 5 + 2)
    assert torch.count_nonzero(w[:, 128:152]) == 0
    agent.critic(scan, goal, action).sum().backward()
    assert w.grad[:, 128:152].abs().sum() > 0  # the zero columns get a gradient
    # Expanding is a no-op for a network without near inputs.
    sd = actor.state_dict()
    assert expand_near_weights(sd, paper) is sd


def test_near_policy_save_load_gives_identical_actions(tmp_path):
    near = NetConfig(near_sectors=12)
    src = DDPG(near, DDPGConfig(), seed=5)
    actor = src.actor
    torch.nn.init.normal_(actor.out.weight, std=0.3)
    path = tmp_path / "near.pt"
    save_checkpoint(path, policy_payload(src, TrainConfig(net=near), {}), "policy")
    pol = DDPGPolicy.load(path)
    assert pol.net_cfg.near_sectors == 12
    scan = _scan(1, seed=2)[0].numpy()
    obs = {"scan": scan, "goal": np.array([3.0, -0.4, 0.5, 0.0], dtype=np.float32)}
    with torch.no_grad():
        ref = actor(torch.from_numpy(scan)[None], torch.from_numpy(obs["goal"])[None])[0].numpy()
    np.testing.assert_array_equal(pol.paper_action(obs), ref)
