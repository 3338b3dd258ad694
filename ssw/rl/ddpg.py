"""DDPG (Lillicrap et al. 2015): actor, critic, their target copies, soft updates.

One ``update(batch)`` is the textbook step:

1. target  y = r + discount * Q'(o', pi'(o'))   (discount = gamma^n * (1 - terminated): a
   terminated transition does not bootstrap, a truncated one bootstraps from o'; the replay
   buffer computes it, n-step returns included);
2. critic  minimise (Q(o, a) - y)^2;
3. actor   maximise Q(o, pi(o)) (minus ``actor_preact_l2`` * mean(u^2) of its pre-tanh outputs u
   when that is set: a departure from the paper, off by default, see DDPGConfig);
4. targets theta' <- tau theta + (1 - tau) theta'.

One saving (documented, measured in benchmarks/bench_train.py): the actor loss reuses the
critic's scan-trunk features of o computed in step 2, detached, with the critic head after its
step 2 update. The textbook recomputes the whole critic after its update; the difference is
the trunk's one-step-old weights (lr 1e-3) in the actor's gradient, and it saves one trunk
forward pass per update (~15 % of an update on 2 cores). ``reuse_critic_features = False``
gives the textbook variant.

Two more savings that leave the function as it is (float32 rounding aside): the actor's and the
critic's trunks read the patches of o through one conv product, the two target trunks those
of o' through another (``ssw.rl.networks.shared_scan_features``: the 8.5 MB of patches are
read once, not twice), and the goal's features are computed once per batch for every head.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from ssw.rl.networks import (
    Actor,
    Critic,
    NetConfig,
    goal_features,
    scan_patches,
    shared_scan_features,
)


@dataclass(frozen=True)
class DDPGConfig:
    """Hyper-parameters of the DDPG update."""

    gamma: float = 0.99
    """Discount factor per control step (0.05 s)."""
    tau: float = 0.005
    """Soft target update rate."""
    actor_lr: float = 1e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic."""
    critic_weight_decay: float = 0.0
    """L2 weight decay on the critic (the DDPG paper used 1e-2; off by default)."""
    max_grad_norm: float = 0.0
    """Clip the gradient norm of each network to this value; 0 disables clipping."""
    reuse_critic_features: bool = True
    """Actor loss on the critic's detached trunk features of o (see module doc)."""
    actor_preact_l2: float = 0.0
    """Weight of mean(u^2) in the actor loss, u = the actor's pre-tanh outputs (0: off, the
    textbook loss). A saturated tanh passes no gradient (tanh'(6) = 2e-5), so an actor whose
    outputs sit in the corners of the action box stops learning; the shipped ego of session 5
    had a median |u| of 6.1 on crowd episodes. The penalty keeps u where the critic's gradient
    reaches the actor (SAC's first release used 1e-3 for the same reason)."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"DDPGConfig.gamma must be in [0, 1], got {self.gamma}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"DDPGConfig.tau must be in (0, 1], got {self.tau}")
        if not (self.actor_lr > 0 and self.critic_lr > 0):
            raise ValueError("DDPGConfig: learning rates must be > 0")
        if not self.actor_preact_l2 >= 0.0:
            raise ValueError(f"DDPGConfig.actor_preact_l2 must be >= 0, got {self.actor_preact_l2}")


@dataclass
class Batch:
    """A minibatch of transitions as float32 tensors (B = batch size).

    scan/next_scan: o_m (B, n_frames, n_beams) [m], or its conv patches (B, T', N', kt kb)
    (``ssw.rl.networks.scan_patches``), or the blocks they are cut from (B, T', NB, st, sb)
    (``scan_blocks``, the trainer's where the conv allows it); goal/next_goal (B, 4); action (B, 2); reward (B,) (n-step discounted sum);
    discount (B,) = gamma^n (1 - terminated).
    """

    scan: torch.Tensor
    goal: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_scan: torch.Tensor
    next_goal: torch.Tensor
    discount: torch.Tensor

    @classmethod
    def from_numpy(cls, arrays: dict[str, np.ndarray]) -> Batch:
        return cls(**{k: torch.from_numpy(arrays[k]) for k in cls.__dataclass_fields__})


def soft_update(target: torch.nn.Module, source: torch.nn.Module, tau: float) -> None:
    """theta_target <- tau theta_source + (1 - tau) theta_target, in place."""
    with torch.no_grad():
        # One foreach call instead of one lerp_ per tensor (the same numbers).
        torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)


class DDPG:
    """Actor-critic pair with target networks and Adam optimisers.

    ``seed`` seeds the weight initialisation only (inside a forked torch RNG, so the global RNG
    is untouched); the update itself draws no random numbers.
    """

    def __init__(self, net: NetConfig, cfg: DDPGConfig, seed: int = 0) -> None:
        self.net_cfg = net
        self.cfg = cfg
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.actor = Actor(net)
            self.critic = Critic(net)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        # fused: one kernel per optimiser step instead of ~10 per parameter tensor (CPU).
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = torch.optim.Adam(
            self.critic.parameters(),
            lr=cfg.critic_lr,
            weight_decay=cfg.critic_weight_decay,
            fused=True,
        )
        self._critic_head_params = [
            p for n, p in self.critic.named_parameters() if not n.startswith("trunk.")
        ]
        self.n_updates = 0

    # ------------------------------------------------------------------ acting
    @torch.no_grad()
    def act(self, scan_m: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Deterministic action pi(o) for one observation: scan (n_frames, n_beams), goal (4,)."""
        s = torch.from_numpy(np.ascontiguousarray(scan_m, dtype=np.float32))[None]
        g = torch.from_numpy(np.ascontiguousarray(goal, dtype=np.float32))[None]
        return self.actor(s, g)[0].numpy().astype(np.float64)

    # ------------------------------------------------------------------ learning
    def _patches(self, scan: torch.Tensor) -> torch.Tensor:
        # scans (B, T, N) -> patches; patches (B, T', N', K) or blocks (B, T', NB, st, sb) as is
        return scan_patches(scan, self.net_cfg) if scan.ndim == 3 else scan

    def update(self, b: Batch, update_actor: bool = True) -> dict[str, float]:
        """One DDPG step on minibatch ``b``; returns the losses and the mean Q. With
        ``update_actor`` False only the critic (and its target) learn: the actor, its target
        and its optimiser stay as they are (the actor loss is still reported)."""
        cfg = self.cfg
        # im2col once per observation batch, shared by the two networks that read it.
        patches = self._patches(b.scan)
        # The goal's features once per batch, shared by the heads that read them.
        goal_f = goal_features(b.goal, self.net_cfg)
        with torch.no_grad():
            next_patches = self._patches(b.next_scan)
            next_goal_f = goal_features(b.next_goal, self.net_cfg)
            f_actor_next, f_critic_next = shared_scan_features(
                [self.actor_target.trunk, self.critic_target.trunk], next_patches
            )
            a_next = self.actor_target.squash(
                self.actor_target.preact_gf(f_actor_next, next_goal_f)
            )
            q_next = self.critic_target.head_gf(f_critic_next, next_goal_f, a_next)
            y = b.reward + b.discount * q_next

        # The actor's trunk runs here, beside the critic's (one conv product for both): the
        # critic's step below does not touch the actor's weights, so its features are the same.
        f_actor, feats = shared_scan_features([self.actor.trunk, self.critic.trunk], patches)
        q = self.critic.head_gf(feats, goal_f, b.action)
        critic_loss = F.mse_loss(q, y)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        if cfg.max_grad_norm > 0:
            torch.nn.utils.clip_grad_norm_(self.critic.parameters(), cfg.max_grad_norm)
        self.critic_opt.step()

        # The actor's gradient flows through the critic head into the action only.
        for p in self._critic_head_params:
            p.requires_grad_(False)
        pre = self.actor.preact_gf(f_actor, goal_f)
        pi = self.actor.squash(pre)
        if cfg.reuse_critic_features:
            q_pi = self.critic.head_gf(feats.detach(), goal_f, pi)
        else:
            with torch.no_grad():
                feats_new = self.critic.features(patches)
            q_pi = self.critic.head_gf(feats_new, goal_f, pi)
        actor_loss = -q_pi.mean()
        if cfg.actor_preact_l2 > 0.0:
            actor_loss = actor_loss + cfg.actor_preact_l2 * pre.square().mean()
        if update_actor:
            self.actor_opt.zero_grad(set_to_none=True)
            actor_loss.backward()
            if cfg.max_grad_norm > 0:
                torch.nn.utils.clip_grad_norm_(self.actor.parameters(), cfg.max_grad_norm)
            self.actor_opt.step()
        for p in self._critic_head_params:
            p.requires_grad_(True)

        if update_actor:
            soft_update(self.actor_target, self.actor, cfg.tau)
        soft_update(self.critic_target, self.critic, cfg.tau)
        self.n_updates += 1
        return {
            "critic_loss": float(critic_loss.detach()),
            "actor_loss": float(actor_loss.detach()),
            "q_mean": float(q.detach().mean()),
            "actor_preact_abs": float(pre.detach().abs().mean()),
        }

    # ------------------------------------------------------------------ state
    def state_dict(self) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "n_updates": self.n_updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        # Copy: torch's Optimizer.load_state_dict keeps the given state tensors, so loading a
        # live agent's state would make the two agents share their Adam moments.
        state = copy.deepcopy(state)
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critic_target.load_state_dict(state["critic_target"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.n_updates = int(state["n_updates"])

    def load_weights(self, actor: dict[str, Any], critic: dict[str, Any]) -> None:
        """Initialise actor, critic and both targets from weights (the social policy's --init)."""
        self.actor.load_state_dict(actor)
        self.critic.load_state_dict(critic)
        self.actor_target.load_state_dict(actor)
        self.critic_target.load_state_dict(critic)
