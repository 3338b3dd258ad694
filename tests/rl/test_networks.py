"""Actor / critic: the im2col convolution is nn.Conv2d's, outputs are bounded, shapes hold."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch
import torch.nn.functional as F

from ssw.rl.networks import Actor, Critic, NetConfig, ScanTrunk, goal_features, scan_patches


def _reference_trunk(trunk: ScanTrunk, scan: torch.Tensor) -> torch.Tensor:
    """The trunk written with nn.functional's conv2d / max_pool2d in the textbook order."""
    cfg = trunk.cfg
    x = (scan / cfg.range_max_m)[:, None]
    y = F.conv2d(x, trunk.conv_weight, trunk.conv_bias, stride=cfg.conv_stride)
    h = F.max_pool2d(F.relu(y), cfg.pool)  # (B, C, T'', N'')
    h = h.permute(0, 2, 3, 1).flatten(1)  # the trunk's (time, beam, channel) feature order
    return F.relu(trunk.fc(h))


@pytest.mark.parametrize(
    "kernel,stride,pool",
    [((4, 16), (4, 8), (2, 2)), ((3, 15), (1, 5), (2, 3)), ((5, 24), (5, 12), (1, 2))],
)
def test_trunk_equals_conv2d_maxpool(kernel, stride, pool):
    torch.manual_seed(0)
    cfg = NetConfig(conv_kernel=kernel, conv_stride=stride, pool=pool, conv_channels=6)
    trunk = ScanTrunk(cfg)
    scan = torch.rand(5, 40, 216) * 10
    torch.testing.assert_close(trunk(scan), _reference_trunk(trunk, scan), rtol=1e-5, atol=1e-5)


def test_pooled_feature_count():
    cfg = NetConfig()
    assert cfg.conv_out_shape() == (10, 26)  # (40 - 4) / 4 + 1, (216 - 16) / 8 + 1
    assert cfg.pooled_features() == 16 * 5 * 13
    assert scan_patches(torch.zeros(2, 40, 216), cfg).shape == (2, 10, 26, 64)


def test_bad_shapes_are_rejected():
    with pytest.raises(ValueError, match="conv_kernel"):
        NetConfig(conv_kernel=(41, 16))
    with pytest.raises(ValueError, match="pool"):
        NetConfig(pool=(20, 2))


def test_actor_output_is_in_the_paper_box_and_critic_is_scalar():
    torch.manual_seed(1)
    cfg = NetConfig()
    actor, critic = Actor(cfg), Critic(cfg)
    # Drive the output layer to saturation: a must stay within [-1.5, 1.5].
    with torch.no_grad():
        actor.out.weight.mul_(1e4)
    scan = torch.rand(64, 40, 216) * 10
    goal = torch.rand(64, 4) * 4
    a = actor(scan, goal)
    assert a.shape == (64, 2)
    assert a.abs().max() <= 1.5
    assert a.abs().max() > 1.49
    assert critic(scan, goal, a).shape == (64,)


def test_goal_features():
    cfg = NetConfig()
    g = torch.tensor([[5.0, math.pi, 1.0, -2.0], [0.0, 0.0, 0.0, 0.0]])
    f = goal_features(g, cfg)
    torch.testing.assert_close(
        f, torch.tensor([[0.5, -1.0, 0.0, 0.5, -0.5], [0.0, 1.0, 0.0, 0.0, 0.0]]), atol=1e-6, rtol=0
    )


def test_actor_and_critic_share_nothing():
    cfg = NetConfig()
    a, c = Actor(cfg), Critic(cfg)
    ids = {id(p) for p in a.parameters()}
    assert not ids & {id(p) for p in c.parameters()}
    assert dataclasses.asdict(a.cfg) == dataclasses.asdict(c.cfg)
