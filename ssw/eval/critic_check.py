"""Does a DDPG critic see collisions coming? Q(o, a) against the return the episode realised.

The shipped policies drive at full speed into pedestrians at their side (``ssw.eval.collisions``);
a deterministic actor only brakes if its critic prices the crash. This module runs a behaviour
policy (a DDPG checkpoint) on an eval suite, keeps every step's observation, action and
realised discounted return G_t = sum_k gamma^k r_{t+k} (the reward the critic was trained on:
R_e + R_g, + R_s for a social checkpoint; G stops at the episode's end, which is exact for a
goal or a collision and leaves out what follows a timeout), and reads one or more critics on
those same (o_t, a_t):

- calibration by steps to the episode's end: mean Q and mean G over the last 0-4, 5-9 and
  10-19 steps before a collision and the last 10 before reaching the goal;
- ranking: the AUC of -Q for "a collision within ``horizon`` steps" (1.0: every such step
  scores below every other; 0.5: chance), beside a one-feature reference, the minimum range
  of the newest laser frame within +-90 deg of the heading, which needs no learning.

Q(o, a) estimates the return of a then the critic's own actor; on the behaviour policy's
trajectories that is the behaviour policy's return only when the two actors agree (the
checkpoint's own critic, or a fine-tune of it).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: Bins of the calibration table: (label, collided episode?, first, last step before the end).
BINS = (
    ("collision, last 0-4 steps", True, 0, 4),
    ("collision, 5-9 steps before", True, 5, 9),
    ("collision, 10-19 steps before", True, 10, 19),
    ("goal, last 0-9 steps", False, 0, 9),
)


@dataclass(frozen=True)
class Trajectories:
    """Every step of a behaviour policy's episodes (N steps in all)."""

    scan: np.ndarray  # (N, n_frames, n_beams) float16 [m]: o_m as the actor saw it
    goal: np.ndarray  # (N, 4) float32: o_g
    action: np.ndarray  # (N, 2) float32: the actor's a = [a_x, a_y]
    ret: np.ndarray  # (N,) float64: realised discounted return from the step on
    steps_to_end: np.ndarray  # (N,) int64: 0 for an episode's last step
    collided: np.ndarray  # (N,) bool: the step's episode ended in a collision
    episode: np.ndarray  # (N,) int64: episode number, in suite order
    gamma: float

    def __len__(self) -> int:
        return len(self.ret)


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = r_t + gamma G_{t+1}, with G after the last step = 0."""
    out = np.zeros(len(rewards), dtype=np.float64)
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = float(rewards[t]) + gamma * acc
        out[t] = acc
    return out


def auc(score: np.ndarray, positive: np.ndarray) -> float:
    """Probability that a positive scores above a negative (ties count half); NaN if a class
    is empty (the Mann-Whitney U statistic over n_pos * n_neg)."""
    score = np.asarray(score, dtype=np.float64)
    positive = np.asarray(positive, dtype=bool)
    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    order = np.argsort(score, kind="mergesort")
    ranks = np.empty(len(score))
    s = score[order]
    i = 0
    while i < len(s):  # average ranks over ties
        j = i
        while j + 1 < len(s) and s[j + 1] == s[i]:
            j += 1
        ranks[order[i : j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def _checkpoint_nets(path: str | os.PathLike[str]) -> tuple[Any, Any, str]:
    """(NetConfig, critic state dict, reward mode) of a DDPG policy or train checkpoint."""
    from ssw.rl.checkpoint import CheckpointError, load_checkpoint
    from ssw.rl.networks import NetConfig

    data = load_checkpoint(path)
    if data["kind"] == "policy":
        net, critic, cfg = data.get("net"), data.get("critic"), data.get("config") or {}
    else:
        cfg = data.get("config") or {}
        net, critic = cfg.get("net"), (data.get("ddpg") or {}).get("critic")
    if net is None or critic is None:
        raise CheckpointError(f"checkpoint {path}: holds no DDPG critic")
    net_cfg = NetConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in net.items()})
    reward = str((cfg.get("env") or {}).get("reward", "ego"))
    return net_cfg, critic, reward


def collect(
    policy_path: str | os.PathLike[str],
    suite: str,
    per_group: int,
    gamma: float = 0.99,
    reward: str | None = None,
) -> Trajectories:
    """Run the DDPG checkpoint ``policy_path`` (no exploration noise) on the first
    ``per_group`` scenes of each group of eval suite ``suite``; ``reward`` ("ego" / "social",
    default: the checkpoint's training reward) sets which terms G sums."""
    from ssw.eval.runner import EpisodeTask, make_env, run_episode, task_scene
    from ssw.eval.suites import episode_specs, get_suite, resize
    from ssw.policies.ddpg import DDPGPolicy

    if per_group < 1:
        raise ValueError(f"per_group must be >= 1, got {per_group}")
    mode = reward if reward is not None else _checkpoint_nets(policy_path)[2]
    if mode not in ("ego", "social"):
        raise ValueError(f"reward must be 'ego' or 'social', got {mode!r}")
    policy = DDPGPolicy.load(policy_path)
    steps: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    class Recorder:
        privileged = False

        def reset(self, info: dict[str, Any]) -> None:
            policy.reset(info)

        def act(self, obs: dict[str, Any]) -> np.ndarray:
            a = policy.actor_action(obs)
            steps.append((np.asarray(obs["scan"], np.float16), np.asarray(obs["goal"]), a))
            return policy.to_cmd(a)  # = policy.act(obs), one forward

    envs: dict[str, Any] = {}
    ret, left, coll, ep = [], [], [], []
    for e, spec in enumerate(episode_specs(resize(get_suite(suite), per_group))):
        env = envs.get(spec.generator) or envs.setdefault(spec.generator, make_env(spec.generator))
        rec = run_episode(env, Recorder(), task_scene(EpisodeTask(spec, "critic_check")))
        terms = rec.reward_terms
        r = terms["r_ego"] + terms["r_goal"] + (terms["r_social"] if mode == "social" else 0.0)
        n = len(r)
        ret.append(discounted_returns(r, gamma))
        left.append(np.arange(n - 1, -1, -1))
        coll.append(np.full(n, rec.outcome.value == "collision"))
        ep.append(np.full(n, e))
    for env in envs.values():
        env.close()
    return Trajectories(
        scan=np.stack([s[0] for s in steps]),
        goal=np.stack([s[1] for s in steps]).astype(np.float32),
        action=np.stack([s[2] for s in steps]).astype(np.float32),
        ret=np.concatenate(ret),
        steps_to_end=np.concatenate(left).astype(np.int64),
        collided=np.concatenate(coll),
        episode=np.concatenate(ep).astype(np.int64),
        gamma=float(gamma),
    )


def critic_q(
    checkpoint: str | os.PathLike[str], traj: Trajectories, batch: int = 512
) -> np.ndarray:
    """Q(o_t, a_t) (N,) of the critic in ``checkpoint`` on ``traj``'s steps."""
    import torch

    from ssw.rl.networks import Critic

    net, weights, _ = _checkpoint_nets(checkpoint)
    critic = Critic(net)
    critic.load_state_dict(weights)
    critic.eval()
    if traj.scan.shape[1:] != (net.n_frames, net.n_beams):
        raise ValueError(
            f"checkpoint {checkpoint}: critic takes scans {(net.n_frames, net.n_beams)}, "
            f"the trajectories hold {traj.scan.shape[1:]}"
        )
    out = []
    with torch.no_grad():
        for i in range(0, len(traj), batch):
            scan = torch.from_numpy(traj.scan[i : i + batch].astype(np.float32))
            goal = torch.from_numpy(traj.goal[i : i + batch])
            act = torch.from_numpy(traj.action[i : i + batch])
            out.append(critic(scan, goal, act).numpy())
    return np.concatenate(out).astype(np.float64)


def imminent(traj: Trajectories, horizon: int = 10) -> np.ndarray:
    """Steps within ``horizon`` steps of their episode's collision (N,) bool."""
    return traj.collided & (traj.steps_to_end < horizon)


def front_min_range(traj: Trajectories, half_width_deg: float = 90.0) -> np.ndarray:
    """Minimum range [m] of the newest frame within +-``half_width_deg`` of the heading (N,)."""
    from ssw.sim2d.laser import LaserConfig

    nb = traj.scan.shape[2]
    fov_deg = math.degrees(LaserConfig.fov_rad)
    lo = int(round((fov_deg / 2 - half_width_deg) / fov_deg * nb))
    return traj.scan[:, -1, lo : nb - lo].astype(np.float32).min(axis=1)


def calibration_table(traj: Trajectories, critics: dict[str, np.ndarray], horizon: int = 10) -> str:
    """Markdown: per critic, the AUC of -Q for a collision within ``horizon`` steps and mean
    Q / mean G per bin of ``BINS``; a last row for the front-min-range reference."""
    pos = imminent(traj, horizon)
    masks = [
        (label, (traj.collided == c) & (traj.steps_to_end >= lo) & (traj.steps_to_end <= hi))
        for label, c, lo, hi in BINS
    ]
    head = ["critic", f"AUC, collision within {horizon} steps"]
    head += [f"{label}: Q / G" for label, _ in masks] + ["all steps: Q / G"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, q in critics.items():
        cells = [name, f"{auc(-q, pos):.3f}"]
        for _, m in masks + [("all", np.ones(len(traj), dtype=bool))]:
            cells.append(f"{q[m].mean():.2f} / {traj.ret[m].mean():.2f}" if m.any() else "-")
        lines.append("| " + " | ".join(cells) + " |")
    ref = ["min range within +-90 deg (no learning)", f"{auc(-front_min_range(traj), pos):.3f}"]
    lines.append("| " + " | ".join(ref + ["-"] * (len(head) - 2)) + " |")
    return "\n".join(lines)


def critic_report(
    policy: str,
    suite: str,
    per_group: int,
    critics: Sequence[str] = (),
    horizon: int = 10,
    gamma: float = 0.99,
) -> str:
    """The whole report: trajectories of ``policy``, its own critic and ``critics`` on them."""
    traj = collect(policy, suite, per_group, gamma)
    pos = imminent(traj, horizon)
    n_ep = int(traj.episode.max()) + 1 if len(traj) else 0
    n_coll = int((traj.collided & (traj.steps_to_end == 0)).sum())
    qs = {p: critic_q(p, traj) for p in (policy, *critics)}
    return (
        f"{policy} on {suite} ({per_group} per group): {n_ep} episodes, {len(traj)} steps, "
        f"{n_coll} collisions, {int(pos.sum())} steps within {horizon} of one; gamma {gamma}\n\n"
        + calibration_table(traj, qs, horizon)
    )
