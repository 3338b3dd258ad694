"""DDPG update: seeded reproducibility, the bootstrap target, soft updates, noise."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ssw.rl.ddpg import DDPG, Batch, DDPGConfig, soft_update
from ssw.rl.networks import NetConfig
from ssw.rl.noise import ExplorationNoise, NoiseConfig

SMALL = NetConfig(conv_channels=4, trunk_dim=16, hidden_dim=16)


def _batch(seed: int, n: int = 8) -> Batch:
    rng = np.random.default_rng(seed)
    return Batch.from_numpy(
        {
            "scan": rng.uniform(0, 10, (n, 40, 216)).astype(np.float32),
            "goal": rng.uniform(-3, 3, (n, 4)).astype(np.float32),
            "action": rng.uniform(-1.5, 1.5, (n, 2)).astype(np.float32),
            "reward": rng.normal(size=n).astype(np.float32),
            "next_scan": rng.uniform(0, 10, (n, 40, 216)).astype(np.float32),
            "next_goal": rng.uniform(-3, 3, (n, 4)).astype(np.float32),
            "discount": rng.choice([0.0, 0.99], n).astype(np.float32),
        }
    )


def _params(m: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in m.parameters()]


def test_two_seeded_runs_give_identical_first_updates():
    runs = []
    for _ in range(2):
        agent = DDPG(SMALL, DDPGConfig(), seed=3)
        out = [agent.update(_batch(0)), agent.update(_batch(1))]
        runs.append(
            (out, _params(agent.actor), _params(agent.critic), _params(agent.critic_target))
        )
    (o1, a1, c1, t1), (o2, a2, c2, t2) = runs
    assert o1 == o2
    for x, y in zip(a1 + c1 + t1, a2 + c2 + t2, strict=True):
        assert torch.equal(x, y)
    other = DDPG(SMALL, DDPGConfig(), seed=4)
    assert not torch.equal(_params(other.actor)[0], a1[0])


def test_seed_does_not_touch_the_global_rng():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    DDPG(SMALL, DDPGConfig(), seed=0)
    assert torch.equal(torch.rand(3), expected)


def test_critic_regresses_on_r_plus_discount_times_target_q():
    """With lr tiny the critic loss equals mean((Q - y)^2) for y from the target networks, and
    discount 0 (terminated) removes the bootstrap."""
    agent = DDPG(SMALL, DDPGConfig(critic_lr=1e-12, actor_lr=1e-12), seed=0)
    b = _batch(2)
    with torch.no_grad():
        q_next = agent.critic_target(
            b.next_scan, b.next_goal, agent.actor_target(b.next_scan, b.next_goal)
        )
        y = b.reward + b.discount * q_next
        q = agent.critic(b.scan, b.goal, b.action)
        expected = float(((q - y) ** 2).mean())
        expected_actor = float(-agent.critic(b.scan, b.goal, agent.actor(b.scan, b.goal)).mean())
    out = agent.update(b)
    assert out["critic_loss"] == pytest.approx(expected, rel=1e-5)
    assert out["actor_loss"] == pytest.approx(expected_actor, rel=1e-4, abs=1e-7)
    assert b.discount.min() == 0.0  # the batch holds terminated transitions


def test_update_changes_only_what_it_should():
    agent = DDPG(SMALL, DDPGConfig(tau=0.5), seed=0)
    t0 = _params(agent.actor_target)
    a0 = _params(agent.actor)
    agent.update(_batch(3))
    a1 = _params(agent.actor)
    t1 = _params(agent.actor_target)
    # target <- 0.5 new + 0.5 old target (old target == old online weights at init)
    for old_t, new_a, new_t in zip(t0, a1, t1, strict=True):
        torch.testing.assert_close(new_t, 0.5 * new_a + 0.5 * old_t)
    assert any(not torch.equal(x, y) for x, y in zip(a0, a1, strict=True))
    assert all(p.requires_grad for p in agent.critic.parameters())


def test_critic_only_update_holds_the_actor():
    agent = DDPG(SMALL, DDPGConfig(), seed=0)
    a0, t0, c0 = _params(agent.actor), _params(agent.actor_target), _params(agent.critic)
    out = agent.update(_batch(4), update_actor=False)
    assert all(torch.equal(x, y) for x, y in zip(a0, _params(agent.actor), strict=True))
    assert all(torch.equal(x, y) for x, y in zip(t0, _params(agent.actor_target), strict=True))
    assert not agent.actor_opt.state  # the actor's Adam has taken no step
    assert any(not torch.equal(x, y) for x, y in zip(c0, _params(agent.critic), strict=True))
    assert np.isfinite(out["actor_loss"]) and out["critic_loss"] > 0
    agent.update(_batch(5))  # the next full update moves the actor
    assert any(not torch.equal(x, y) for x, y in zip(a0, _params(agent.actor), strict=True))


def test_soft_update_formula():
    a, b = torch.nn.Linear(2, 2), torch.nn.Linear(2, 2)
    wa, wb = a.weight.detach().clone(), b.weight.detach().clone()
    soft_update(a, b, 0.25)
    torch.testing.assert_close(a.weight.detach(), 0.75 * wa + 0.25 * wb)


def test_textbook_variant_runs_and_differs_only_slightly():
    b = _batch(5, n=16)
    x = DDPG(SMALL, DDPGConfig(reuse_critic_features=True), seed=0)
    y = DDPG(SMALL, DDPGConfig(reuse_critic_features=False), seed=0)
    ox, oy = x.update(b), y.update(b)
    assert ox["critic_loss"] == oy["critic_loss"]  # the critic step is the same
    assert ox["actor_loss"] == pytest.approx(oy["actor_loss"], rel=0.2, abs=1e-3)


def _saturated(lam: float) -> DDPG:
    """An agent whose actor sits deep in tanh's tails (|u| ~ 8) and whose critic ignores the
    action (Q's weights on the action zeroed, and kept ~0 by a negligible critic learning
    rate): only the penalty can move the actor."""
    agent = DDPG(SMALL, DDPGConfig(actor_lr=1e-3, critic_lr=1e-12, actor_preact_l2=lam), seed=0)
    with torch.no_grad():
        agent.actor.out.weight.zero_()
        agent.actor.out.bias.copy_(torch.tensor([8.0, -8.0]))
        agent.critic.fc.weight[:, -2:] = 0.0
    return agent


def test_preact_penalty_pulls_a_saturated_actor_back():
    b = _batch(11, n=16)
    off, on = _saturated(0.0), _saturated(1e-2)
    first_off, first_on = off.update(b), on.update(b)
    # The penalty is in the reported loss: 1e-2 * mean(u^2) = 1e-2 * 64 on top of -mean Q.
    assert first_on["actor_loss"] - first_off["actor_loss"] == pytest.approx(0.64, abs=1e-4)
    for _ in range(50):
        o_off, o_on = off.update(b), on.update(b)
    # Without the penalty the actor gets no gradient at all: its outputs stay where they were.
    assert o_off["actor_preact_abs"] == pytest.approx(8.0, abs=1e-4)
    # With it, Adam steps every weight of the output layer by ~lr per update, towards u = 0.
    assert o_on["actor_preact_abs"] < 4.0


def test_preact_penalty_off_is_the_textbook_update():
    b = _batch(12, n=16)
    x = DDPG(SMALL, DDPGConfig(), seed=0)
    y = DDPG(SMALL, DDPGConfig(actor_preact_l2=0.0), seed=0)
    assert x.update(b) == y.update(b)
    with pytest.raises(ValueError, match="actor_preact_l2"):
        DDPGConfig(actor_preact_l2=-1.0)


def test_state_dict_round_trip():
    a = DDPG(SMALL, DDPGConfig(), seed=0)
    a.update(_batch(6))
    b = DDPG(SMALL, DDPGConfig(), seed=9)
    b.load_state_dict(a.state_dict())
    assert a.update(_batch(7)) == b.update(_batch(7))
    assert a.n_updates == b.n_updates == 2


def test_noise_decay_and_reproducibility():
    cfg = NoiseConfig(kind="gaussian", sigma_start=0.5, sigma_end=0.1, decay_steps=100)
    n = ExplorationNoise(cfg, seed=1)
    assert n.sigma(0) == 0.5 and n.sigma(50) == pytest.approx(0.3) and n.sigma(1000) == 0.1
    m = ExplorationNoise(cfg, seed=1)
    m.load_state_dict(n.state_dict())
    assert np.array_equal(n.sample(10), m.sample(10))
    ou = ExplorationNoise(
        NoiseConfig(kind="ou", sigma_start=0.2, sigma_end=0.2, ou_theta=0.5), seed=0
    )
    rng = np.random.default_rng(0)
    x1 = 0.2 * rng.standard_normal(2)
    x2 = x1 - 0.5 * x1 + 0.2 * rng.standard_normal(2)
    assert np.allclose(ou.sample(0), x1) and np.allclose(ou.sample(1), x2)
    ou.reset()
    assert np.array_equal(ou.x, np.zeros(2))


def test_shared_conv_product_is_the_one_trunk_at_a_time_update(monkeypatch):
    # The update runs the actor's and the critic's trunks (and the two targets') through one
    # conv product each, with the bias and ReLU in the pool's kernel. Against the update with
    # every trunk on its own through torch's max-pool, add and ReLU: the same parameters, up to
    # float32 rounding, after 20 updates (Adam's steps would amplify a real difference).
    from ssw.rl import conv_pool
    from ssw.rl import ddpg as ddpg_mod
    from ssw.rl.networks import scan_features

    def make() -> DDPG:
        agent = DDPG(NetConfig(), DDPGConfig(), seed=3)
        with torch.no_grad():  # biases that switch part of the ReLUs off
            for net in (agent.actor, agent.critic, agent.actor_target, agent.critic_target):
                net.trunk.conv_bias.copy_(torch.linspace(-0.3, 0.3, 16))
        return agent

    fast, slow, start = make(), make(), make()
    batches = [_batch(100 + i, n=32) for i in range(20)]
    for b in batches:
        fast.update(b)
    with monkeypatch.context() as m:
        m.setattr(conv_pool, "supported", lambda *a: False)
        m.setattr(ddpg_mod, "shared_scan_features", lambda ts, p: [scan_features(t, p) for t in ts])
        for b in batches:
            slow.update(b)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        f, s_, s0 = (getattr(a, name).parameters() for a in (fast, slow, start))
        for p, q, q0 in zip(f, s_, s0, strict=True):
            assert float((q - q0).abs().max()) > 0.0, name  # the updates moved it
            assert float((p - q).abs().max()) <= 1e-5 * max(1.0, float(q.abs().max())), name


def test_update_on_blocks_is_the_update_on_scans():
    # The trainer hands the update its batches as blocks (half the bytes of the patches):
    # 20 updates on them against 20 on the same scans (torch's im2col patches). The same
    # parameters up to float32 rounding (each conv value is a sum of two half products).
    from ssw.rl.networks import scan_blocks, uses_blocks

    net = NetConfig()
    assert uses_blocks(net)
    on_blocks, on_scans, start = (DDPG(net, DDPGConfig(), seed=5) for _ in range(3))
    for i in range(20):
        b = _batch(200 + i, n=32)
        on_scans.update(b)
        b.scan, b.next_scan = scan_blocks(b.scan, net), scan_blocks(b.next_scan, net)
        on_blocks.update(b)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        f, s_, s0 = (getattr(a, name).parameters() for a in (on_blocks, on_scans, start))
        for p, q, q0 in zip(f, s_, s0, strict=True):
            assert float((q - q0).abs().max()) > 0.0, name
            assert float((p - q).abs().max()) <= 1e-5 * max(1.0, float(q.abs().max())), name
