"""DDPG learner speed: replay sampling + update (actor + critic + targets), batch 128.

Prints updates/s on ``--threads`` torch threads (the issue's target: >= 100 updates/s on 2
cores), split into sampling (numba, on numba's threads when --threads > 1, as the trainer:
gather + calibrate the 40-frame histories of o and o' into the non-overlapping blocks that the
conv's patches are cut from, ``ssw.rl.networks.scan_blocks``) and the update itself. Also for:
the overlapping patches written by the buffer (the trainer's path before blocks); scan batches
that the update turns into patches itself (torch's im2col); the textbook update that
recomputes the critic's trunk for the actor loss; the trainer's update with torch's max-pool
and conv gradient (without ``ssw.rl.conv_pool``); the trainer's update with the 16-channel,
128-wide scan trunk of ``NetConfig``'s defaults (``ego-wide``'s). The net timed first is the
shipped ``ego``'s (its checkpoint's NetConfig: the light trunk of ``train/configs/ego_2h.toml``,
8 channels, trunk 64, the net whose from-scratch run met the mapless target in under 2 h);
``--conv-channels`` / ``--trunk-dim`` change it.
The buffer is filled with synthetic frames (the learner's cost does not depend on their
content). Optionally (``--env``) also times env steps/s of ``ssw/Train-v0``.

    python benchmarks/bench_train.py [--threads 2] [--updates 200] [--env]
                                     [--conv-channels 8] [--trunk-dim 64]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch
from host import host_line  # benchmarks/host.py, beside this script

from ssw.policies import make_policy
from ssw.rl import conv_pool
from ssw.rl.buffer import ReplayBuffer
from ssw.rl.ddpg import DDPG, Batch, DDPGConfig
from ssw.rl.networks import NetConfig, uses_blocks


def fill(buf: ReplayBuffer, n: int, rng: np.random.Generator) -> None:
    nb = buf.n_beams
    while buf.written < n:
        h = rng.uniform(-np.pi, np.pi)
        buf.add_reset(rng.uniform(0.1, 10, (2, nb)), np.array([h, h]), rng.normal(size=4))
        steps = int(rng.integers(20, 400))
        for t in range(steps):
            h += rng.normal(0, 0.05)
            buf.add_step(
                rng.uniform(-1.5, 1.5, 2),
                -0.01,
                False,
                t == steps - 1,
                rng.uniform(0.1, 10, (2, nb)),
                np.array([h - 0.02, h]),
                rng.normal(size=4),
            )


def time_learner(
    agent: DDPG,
    buf: ReplayBuffer,
    n: int,
    batch: int,
    n_step: int,
    patches: bool = True,
    blocks: bool = False,
) -> dict:
    """Best-of-chunks timing (chunks of 10 updates): the machine is shared, and the fastest
    chunk is the closest to the learner's own cost; the mean is printed too."""
    gamma = agent.cfg.gamma
    net = agent.net_cfg
    conv = (net.conv_kernel, net.conv_stride) if patches else None
    for _ in range(10):  # warm-up (numba compile, allocator)
        agent.update(Batch.from_numpy(buf.sample(batch, gamma, n_step, conv, blocks=blocks)))
    best_s = best_u = float("inf")
    tot = 0.0
    chunks = max(1, n // 10)
    for _ in range(chunks):
        t_s = t_u = 0.0
        for _ in range(10):
            t0 = time.perf_counter()
            b = Batch.from_numpy(buf.sample(batch, gamma, n_step, conv, blocks=blocks))
            t1 = time.perf_counter()
            agent.update(b)
            t2 = time.perf_counter()
            t_s += t1 - t0
            t_u += t2 - t1
        tot += t_s + t_u
        if (t_s + t_u) / 10 < best_s + best_u:
            best_s, best_u = t_s / 10, t_u / 10
    return {
        "updates_per_s": 1.0 / (best_s + best_u),
        "mean_updates_per_s": 10 * chunks / tot,
        "sample_ms": 1e3 * best_s,
        "update_ms": 1e3 * best_u,
    }


def print_result(label: str, r: dict) -> None:
    print(
        f"DDPG {label}: {r['updates_per_s']:6.1f} updates/s best "
        f"(sample {r['sample_ms']:.2f} ms + update {r['update_ms']:.2f} ms), "
        f"{r['mean_updates_per_s']:.1f} mean"
    )


def time_env(steps: int) -> float:
    import gymnasium as gym

    import ssw.envs  # noqa: F401  (registers the ids)

    env = gym.make("ssw/Train-v0", reward="ego")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(rng.uniform(-1.5, 1.5, 2).astype(np.float32))
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--n-step", type=int, default=1)
    ap.add_argument("--env", action="store_true", help="also time env steps/s")
    ap.add_argument("--conv-channels", type=int, help="default: the shipped ego's")
    ap.add_argument("--trunk-dim", type=int, help="default: the shipped ego's")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    net = make_policy("ego").net_cfg  # the shipped ego's (assets/policies/ego/policy.pt)
    if args.conv_channels is not None:
        net = dataclasses.replace(net, conv_channels=args.conv_channels)
    if args.trunk_dim is not None:
        net = dataclasses.replace(net, trunk_dim=args.trunk_dim)
    buf = ReplayBuffer(100_000, seed=0)
    fill(buf, 20_000, np.random.default_rng(0))
    buf.parallel = args.threads > 1  # as the trainer does
    print(host_line())
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, batch {args.batch}")
    print(
        f"net: {net.conv_channels} conv channels, trunk {net.trunk_dim} (the shipped ego's unless set)"
    )
    print(
        f"replay: {buf.nbytes / buf.capacity:.0f} B per transition of capacity "
        f"-> {buf.nbytes / buf.capacity * 1e6 / 2**30:.2f} GiB per 1M transitions"
    )
    blocks = uses_blocks(net)
    variants = (
        (True, True, blocks, "trainer's (blocks from the buffer, reused critic features)"),
        (True, True, False, "overlapping patches from the buffer, reused critic features"),
        (True, False, False, "scan batches + torch im2col, reused critic features        "),
        (False, True, blocks, "textbook (critic recomputed for the actor), blocks        "),
    )
    for reuse, patches, blk, label in variants:
        agent = DDPG(net, DDPGConfig(reuse_critic_features=reuse), seed=0)
        r = time_learner(agent, buf, args.updates, args.batch, args.n_step, patches, blk)
        print_result(label, r)
    # The trainer's update with torch's max-pool + conv weight gradient instead of
    # ssw.rl.conv_pool's (what that module saves).
    supported = conv_pool.supported
    conv_pool.supported = lambda *a: False
    try:
        agent = DDPG(net, DDPGConfig(), seed=0)
        r = time_learner(agent, buf, args.updates, args.batch, args.n_step, True, blocks)
    finally:
        conv_pool.supported = supported
    print_result("trainer's, torch's max-pool + conv gradient (no conv_pool)", r)
    # NetConfig's default trunk (16 channels, trunk 128: ego-wide's), the trainer's path.
    wide = dataclasses.replace(
        net, conv_channels=NetConfig.conv_channels, trunk_dim=NetConfig.trunk_dim
    )
    agent_w = DDPG(wide, DDPGConfig(), seed=0)
    r = time_learner(agent_w, buf, args.updates, args.batch, args.n_step, True, uses_blocks(wide))
    print_result(
        f"trainer's, the default net ({wide.conv_channels} channels, trunk {wide.trunk_dim}: "
        "ego-wide's)",
        r,
    )
    n_act = sum(p.numel() for p in agent.actor.parameters())
    n_crit = sum(p.numel() for p in agent.critic.parameters())
    print(f"parameters: actor {n_act}, critic {n_crit}; net {dataclasses.asdict(net)}")
    obs_s = torch.zeros(1, net.n_frames, net.n_beams)
    obs_g = torch.zeros(1, 4)
    with torch.no_grad():
        for _ in range(20):
            agent.actor(obs_s, obs_g)
        t0 = time.perf_counter()
        for _ in range(500):
            agent.actor(obs_s, obs_g)
    print(f"actor inference (batch 1): {1e3 * (time.perf_counter() - t0) / 500:.3f} ms")
    if args.env:
        print(f"env ssw/Train-v0 random actions: {time_env(2000):.0f} steps/s")


if __name__ == "__main__":
    main()
