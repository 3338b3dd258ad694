"""Parameter averaging of policy snapshots: exact element-wise means, provenance, clear errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from ssw.policies.ddpg import DDPGPolicy
from ssw.rl.averaging import average_policies
from ssw.rl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from ssw.rl.config import TrainConfig, train_config_to_dict
from ssw.rl.ddpg import DDPG, DDPGConfig
from ssw.rl.model_card import write_model_card
from ssw.rl.networks import NetConfig

NET = NetConfig(conv_channels=4, trunk_dim=16, hidden_dim=16)


def _snapshot(path, seed: int, steps: int, net: NetConfig = NET):
    agent = DDPG(net, DDPGConfig(), seed=seed)
    payload = {
        "net": dataclasses.asdict(net),
        "actor": agent.actor.state_dict(),
        "critic": agent.critic.state_dict(),
        "config": train_config_to_dict(TrainConfig()),
        "meta": {"policy": "ego", "env_steps": steps, "updates": steps // 2},
    }
    save_checkpoint(path, payload, "policy")
    return payload


def test_average_is_the_elementwise_mean_and_records_its_snapshots(tmp_path):
    snaps = [_snapshot(tmp_path / f"s{i}.pt", seed=i, steps=1000 * (i + 1)) for i in range(3)]
    out = tmp_path / "avg.pt"
    average_policies(out, [tmp_path / f"s{i}.pt" for i in range(3)])
    avg = load_checkpoint(out, kind="policy")
    for key in ("actor", "critic"):
        for name, t in avg[key].items():
            want = (snaps[0][key][name] + snaps[1][key][name] + snaps[2][key][name]) / 3
            assert torch.allclose(t, want, atol=1e-7, rtol=0), f"{key}.{name}"
    first = next(iter(avg["actor"]))
    assert not torch.equal(avg["actor"][first], snaps[2]["actor"][first])  # not just a copy
    assert avg["meta"]["env_steps"] == 3000  # the last snapshot's meta
    assert avg["meta"]["averaged_from"] == [
        [str(tmp_path / f"s{i}.pt"), 1000 * (i + 1)] for i in range(3)
    ]
    card = write_model_card(tmp_path / "card", "ego", avg, {}, source=str(out))
    assert card["averaged_from"] == avg["meta"]["averaged_from"]  # the card says so
    pol = DDPGPolicy.load(out)  # loads and acts like any policy
    obs = {
        "scan": np.full((40, 216), 5.0, np.float32),
        "goal": np.array([3, 0.5, 0, 0], np.float32),
    }
    assert pol.act(obs).shape == (2,)


def test_averaging_refuses_mixed_networks_and_single_snapshots(tmp_path):
    _snapshot(tmp_path / "a.pt", 0, 10)
    _snapshot(tmp_path / "b.pt", 1, 20, dataclasses.replace(NET, trunk_dim=32))
    with pytest.raises(CheckpointError, match="b.pt: network config differs"):
        average_policies(tmp_path / "out.pt", [tmp_path / "a.pt", tmp_path / "b.pt"])
    with pytest.raises(ValueError, match="at least two"):
        average_policies(tmp_path / "out.pt", [tmp_path / "a.pt"])
    with pytest.raises(CheckpointError, match="missing.pt: no such file"):
        average_policies(tmp_path / "out.pt", [tmp_path / "a.pt", tmp_path / "missing.pt"])
    assert not (tmp_path / "out.pt").exists()
