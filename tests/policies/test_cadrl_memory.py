"""The CADRL replay memory: protected demonstrations and the TD targets it builds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ssw.policies.cadrl import ValueNetwork
from ssw.policies.cadrl_train import Memory


def constant_net(value: float) -> ValueNetwork:
    net = ValueNetwork()
    with torch.no_grad():
        net.mlp[-1].weight.zero_()
        net.mlp[-1].bias.fill_(value)
    return net


def test_demonstrations_are_never_overwritten():
    m = Memory(10, 2)
    m.push_fixed(np.ones((3, 14)), np.array([0.1, 0.2, 0.3]))
    for _ in range(25):
        m.push(np.zeros(14), 0.0, 1.0, True, 9.0)
    assert m.size == 10 and m.n_fixed == 3
    assert m.term[:3] == pytest.approx([0.1, 0.2, 0.3])
    assert np.all(m.term[3:] == 9.0)
    with pytest.raises(ValueError):
        m.push_fixed(np.ones((1, 14)), np.array([0.5]))  # demonstrations go first


def test_targets():
    m = Memory(8, 3, v_max=1.0)
    nx = np.zeros((2, 14), np.float32)
    m.push(np.zeros(14), -0.01, 0.9, False, 0.0, nx)  # bootstrap: -0.01 + 0.9 * V'
    m.push(np.zeros(14), -0.02, 0.8, True, -0.25)  # terminal: -0.02 + 0.8 * (-0.25)
    y = m.targets(np.array([0, 1]), constant_net(0.5)).numpy()
    assert y == pytest.approx([-0.01 + 0.9 * 0.5, -0.02 + 0.8 * -0.25], abs=1e-6)
    # Bootstrapped values are capped at the goal reward.
    y = m.targets(np.array([0]), constant_net(3.0)).numpy()
    assert y == pytest.approx([-0.01 + 0.9 * 1.0], abs=1e-6)
