"""Critic calibration (ssw.eval.critic_check) and its report (eval/critic_report.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ssw.eval.critic_check import (
    auc,
    calibration_table,
    collect,
    critic_q,
    discounted_returns,
    front_min_range,
    imminent,
)
from ssw.rl.checkpoint import CheckpointError

ROOT = Path(__file__).resolve().parents[2]
# The paper-mode ego: its actions are in the paper's box and its R_e is the paper's (-10).
EGO = ROOT / "assets" / "policies" / "ego_paper" / "policy.pt"


def test_discounted_returns():
    g = discounted_returns(np.array([1.0, 0.0, -10.0]), 0.5)
    assert g.tolist() == pytest.approx([1.0 + 0.25 * -10.0, -5.0, -10.0])
    assert discounted_returns(np.zeros(0), 0.9).shape == (0,)


def test_auc_counts_pairs_and_ties():
    assert auc(np.array([3.0, 2.0, 1.0, 0.0]), np.array([1, 1, 0, 0], bool)) == 1.0
    assert auc(np.array([0.0, 1.0, 2.0, 3.0]), np.array([1, 1, 0, 0], bool)) == 0.0
    assert auc(np.ones(4), np.array([1, 0, 1, 0], bool)) == 0.5
    assert np.isnan(auc(np.arange(3.0), np.zeros(3, bool)))
    rng = np.random.default_rng(0)
    s = rng.integers(0, 5, 200).astype(float)  # many ties
    y = rng.random(200) < 0.3
    pairs = (s[y][:, None] > s[~y][None, :]).mean() + 0.5 * (s[y][:, None] == s[~y][None, :]).mean()
    assert auc(s, y) == pytest.approx(pairs, abs=1e-12)


@pytest.fixture(scope="module")
def traj():
    return collect(EGO, "crowd-val", 1)  # 12 episodes, one per group


def test_trajectories_of_the_shipped_ego(traj):
    n_ep = int(traj.episode.max()) + 1
    assert n_ep == 12
    ends = traj.steps_to_end == 0
    assert ends.sum() == n_ep
    assert traj.scan.shape == (len(traj), 40, 216) and traj.action.shape == (len(traj), 2)
    assert np.abs(traj.action).max() <= 1.5
    # per episode: steps_to_end counts down to 0, the collided flag is constant
    for e in range(n_ep):
        m = traj.episode == e
        assert traj.steps_to_end[m].tolist() == list(range(m.sum() - 1, -1, -1))
        assert len(set(traj.collided[m].tolist())) == 1
    # a collision's last step carries the -10 (plus at most the shaping terms, >= -0.26)
    last_coll = traj.ret[ends & traj.collided]
    assert len(last_coll) >= 1
    assert ((last_coll <= -10.0) & (last_coll >= -10.27)).all()
    # a goal's last step carries the +10 minus at most the distance term
    last_goal = traj.ret[ends & ~traj.collided]
    assert ((last_goal > 9.7) & (last_goal <= 10.0)).all()
    assert imminent(traj, 10).sum() == sum(
        min(10, int((traj.episode == e).sum())) for e in set(traj.episode[traj.collided].tolist())
    )
    rng = front_min_range(traj)
    assert ((rng >= 0.0) & (rng <= 10.0)).all()


def test_critic_reads_the_same_q_as_its_network(traj):
    import torch

    from ssw.rl.checkpoint import load_checkpoint
    from ssw.rl.networks import Critic, NetConfig

    q = critic_q(EGO, traj)
    assert q.shape == (len(traj),) and np.isfinite(q).all()
    data = load_checkpoint(EGO)
    net = NetConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in data["net"].items()})
    critic = Critic(net)
    critic.load_state_dict(data["critic"])
    i = [0, len(traj) // 2, len(traj) - 1]
    with torch.no_grad():
        ref = critic(
            torch.from_numpy(traj.scan[i].astype(np.float32)),
            torch.from_numpy(traj.goal[i]),
            torch.from_numpy(traj.action[i]),
        ).numpy()
    np.testing.assert_allclose(q[i], ref, rtol=1e-5, atol=1e-5)
    table = calibration_table(traj, {"ego": q})
    rows = table.splitlines()
    assert len(rows) == 4 and rows[2].startswith("| ego | 0.") and "no learning" in rows[3]


def test_a_checkpoint_without_a_critic_is_a_clear_error(traj, tmp_path):
    from ssw.rl.checkpoint import load_checkpoint, save_checkpoint

    with pytest.raises(CheckpointError, match="cadrl.*not an ssw DDPG checkpoint"):
        critic_q(ROOT / "assets" / "policies" / "cadrl" / "policy.pt", traj)
    data = load_checkpoint(EGO)
    payload = {k: v for k, v in data.items() if k not in ("format", "version", "kind", "critic")}
    save_checkpoint(tmp_path / "actor_only.pt", payload, "policy")
    with pytest.raises(CheckpointError, match="actor_only.pt: holds no DDPG critic"):
        critic_q(tmp_path / "actor_only.pt", traj)
    with pytest.raises(ValueError, match="per_group"):
        collect(EGO, "crowd-val", 0)


def test_report_cli_errors_in_one_line(tmp_path, capsys, eval_script):
    mod = eval_script("critic_report")
    assert mod.main([str(tmp_path / "missing.pt"), "--per-group", "1"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "missing.pt" in err
