"""The DDPG training loop (one env, one learner, one readable function: ``train``).

Per env step: act (warm-up controller, then actor + exploration noise), step the env, store
the step's two new laser frames in the replay buffer, and every ``update_every`` steps run
``updates_per_round`` DDPG updates on minibatches of 128. The env steps in the learner's
process: on 2 cores an env step of ``ssw/Train-v0`` costs a fraction of an update, and the
learner's 2 torch threads use both cores (a subprocess env would leave the learner 1).

At episode ends, when due: evaluation of the deterministic actor on validation scenes
(``ssw.seeding`` split "val"), then the checkpoint. Checkpointing only at episode ends means
the env's RNG state is all that describes its position in the scene stream, so ``--resume``
continues exactly as the unbroken run would have (with the replay file; without it the run
continues with an empty buffer).

Run directory::

    config.json         the resolved config
    checkpoint.pt       latest "train" checkpoint (networks, optimisers, noise, RNGs, counters)
    replay.npz          the replay buffer at that checkpoint (if save_buffer)
    policy_last.pt      "policy" checkpoint (actor + critic + config) of the latest state
    policy_best.pt      "policy" checkpoint with the best validation success rate so far
    progress.json       counters, learning curve, evaluation history (for the model card)
    tb/                 TensorBoard scalars
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import platform
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ssw.rl.buffer import ReplayBuffer
from ssw.rl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from ssw.rl.config import TrainConfig, train_config_from_dict, train_config_to_dict
from ssw.rl.ddpg import DDPG, Batch
from ssw.rl.networks import expand_near_weights, uses_blocks
from ssw.rl.noise import ExplorationNoise
from ssw.rl.rollout import (
    EpisodeStats,
    evaluate_policy,
    goal_seeking_action,
    noise_scale,
    random_action,
    scan_geometry,
    step_frames,
)
from ssw.scene import atomic_write_text

log = logging.getLogger(__name__)

CHECKPOINT = "checkpoint.pt"
REPLAY = "replay.npz"
POLICY_LAST = "policy_last.pt"
POLICY_BEST = "policy_best.pt"
PROGRESS = "progress.json"
CONFIG = "config.json"


def make_env(cfg: TrainConfig, split: str, env_id: str | None = None) -> Any:
    import gymnasium as gym

    import ssw.envs  # noqa: F401  (registers the ids)

    kwargs: dict[str, Any] = {
        "reward": cfg.env.reward,
        "split": split,
        "n_beams": cfg.net.n_beams,
        "n_frames": cfg.net.n_frames,
        "action_mode": cfg.net.action_mode,
    }
    eid = env_id or cfg.env.id
    if cfg.env.generator_cfg and eid == cfg.env.id:
        kwargs["generator_cfg"] = dict(cfg.env.generator_cfg)
    if cfg.env.perturb and split == "train":  # domain randomisation: the training env only
        kwargs["perturb"] = cfg.env.perturb
    if cfg.env.reward_cfg and split == "train":  # reward shaping: the training env only
        from ssw.task.reward import RewardConfig

        kwargs["reward_cfg"] = RewardConfig(**cfg.env.reward_cfg)
    if cfg.env.robot_cfg and split == "train":
        from ssw.robot import jackal

        limits = {k: float(v) for k, v in cfg.env.robot_cfg.items()}
        kwargs["robot"] = dataclasses.replace(jackal(), **limits)
    return gym.make(eid, **kwargs)


def policy_payload(agent: DDPG, cfg: TrainConfig, meta: dict[str, Any]) -> dict[str, Any]:
    """What a shipped policy checkpoint holds (see ssw.rl.checkpoint)."""
    return {
        "net": dataclasses.asdict(agent.net_cfg),
        "actor": agent.actor.state_dict(),
        "critic": agent.critic.state_dict(),
        "config": train_config_to_dict(cfg),
        "meta": meta,
    }


def load_init_weights(agent: DDPG, path: str) -> None:
    """Initialise actor, critic and targets from a policy or train checkpoint (--init)."""
    data = load_checkpoint(path)
    if data["kind"] == "policy":
        actor, critic = data["actor"], data["critic"]
        init_net = data.get("net", {})
    else:
        actor, critic = data["ddpg"]["actor"], data["ddpg"]["critic"]
        init_net = data.get("config", {}).get("net", {})
    net = agent.net_cfg
    init_mode = init_net.get("action_mode", "paper")
    if init_mode != net.action_mode:
        # Same shapes, another function: the actor's outputs and the critic's action input
        # would mean other commands.
        raise CheckpointError(
            f"checkpoint {path}: its action_mode {init_mode!r} is not this run's "
            f"net.action_mode {net.action_mode!r}"
        )
    if net.near_sectors and not init_net.get("near_sectors", 0):
        # A checkpoint of the paper's network into one with near-range inputs: zero columns
        # for the new inputs, so the run starts from exactly the checkpoint's policy and Q.
        actor, critic = expand_near_weights(actor, net), expand_near_weights(critic, net)
    try:
        agent.load_weights(actor, critic)
    except RuntimeError as e:
        raise CheckpointError(
            f"checkpoint {path}: networks do not match this run's net config ({str(e)[:100]})"
        ) from None


@dataclasses.dataclass
class Counters:
    step: int = 0  # env steps
    episodes: int = 0
    updates: int = 0
    wall_s: float = 0.0  # wall-clock of all sessions of the run [s]
    best_success: float = -1.0
    next_eval: int = 0
    next_ckpt: int = 0


def _rng_state(rng: np.random.Generator) -> dict[str, Any]:
    return rng.bit_generator.state


def train(
    cfg: TrainConfig,
    run_dir: str | Path,
    resume: bool = False,
    progress: bool = True,
    stop_at: int | None = None,
) -> dict[str, Any]:
    """Train (or, with ``resume``, continue) a DDPG run in ``run_dir``; returns progress.json's
    content. ``stop_at`` (tests): return without a final checkpoint once ``stop_at`` env steps
    are done, as if the process were killed there."""
    run_dir = Path(run_dir)
    ckpt_path = run_dir / CHECKPOINT
    resumed: dict[str, Any] | None = None
    if resume:
        resumed = load_checkpoint(ckpt_path, kind="train")
        saved = train_config_from_dict(resumed["config"], str(ckpt_path))
        # The run's config is the checkpoint's; only the length may be extended, and the
        # learner's thread count follows the machine it resumes on (a hardware setting).
        cfg = dataclasses.replace(
            saved,
            total_steps=cfg.total_steps,
            max_wall_s=cfg.max_wall_s,
            num_threads=cfg.num_threads,
        )
        if resumed.get("complete") and resumed["counters"]["step"] >= cfg.total_steps:
            log.info("%s: the run is complete (%d steps)", run_dir, resumed["counters"]["step"])
            return {**resumed["history"], "counters": resumed["counters"]}
    elif ckpt_path.exists():
        raise ValueError(f"{run_dir}: holds a run already ({CHECKPOINT}); use --resume")
    if resumed is None and cfg.init:
        load_checkpoint(cfg.init)  # fail on a missing / corrupt --init before anything runs
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(run_dir / CONFIG, json.dumps(train_config_to_dict(cfg), indent=2) + "\n")
    torch.set_num_threads(cfg.num_threads)

    env = make_env(cfg, "train")
    geom = scan_geometry(env)
    if (geom.n_frames, geom.n_beams) != (cfg.net.n_frames, cfg.net.n_beams):
        raise ValueError(
            f"env {cfg.env.id}: o_m is {geom.n_frames} x {geom.n_beams}, the net config "
            f"expects {cfg.net.n_frames} x {cfg.net.n_beams}"
        )
    agent = DDPG(cfg.net, cfg.ddpg, seed=cfg.seed)
    # Minibatches come as the conv's patches, built by the buffer's kernel (no im2col copy),
    # as the non-overlapping blocks they are cut from where the conv allows (half the bytes).
    conv = (cfg.net.conv_kernel, cfg.net.conv_stride)
    blocks = uses_blocks(cfg.net)
    buffer = ReplayBuffer(
        cfg.buffer_size,
        geom.n_frames,
        geom.n_beams,
        geom.frames_per_step,
        geom.fov_rad,
        geom.max_range,
        seed=cfg.seed + 1,
    )
    noise = ExplorationNoise(cfg.noise, 2, seed=cfg.seed + 2)
    # The action box per axis, and the noise's factor per axis (exactly 1 for the paper's box).
    box = cfg.net.action_box()
    a_lo, a_hi = np.array(box[0]), np.array(box[1])
    sigma_scale = noise_scale(box)
    rng = np.random.default_rng(cfg.seed + 3)  # warm-up actions
    c = Counters(next_eval=cfg.eval.every_steps, next_ckpt=cfg.checkpoint_every)
    hist: dict[str, Any] = {"train_curve": [], "eval": []}

    if resumed is not None:
        agent.load_state_dict(resumed["ddpg"])
        noise.load_state_dict(resumed["noise"])
        rng.bit_generator.state = resumed["rng"]["warmup"]
        buffer.rng.bit_generator.state = resumed["rng"]["buffer"]
        torch.set_rng_state(resumed["rng"]["torch"])
        c = Counters(**resumed["counters"])
        hist = resumed["history"]
        replay = run_dir / REPLAY
        if cfg.save_buffer and replay.exists():
            buffer.load(replay)
            if buffer.written != resumed["buffer_written"]:
                log.warning(
                    "%s does not match %s; continuing with an empty buffer", replay, ckpt_path
                )
                buffer = ReplayBuffer(
                    cfg.buffer_size,
                    geom.n_frames,
                    geom.n_beams,
                    geom.frames_per_step,
                    geom.fov_rad,
                    geom.max_range,
                    seed=cfg.seed + 1,
                )
            else:
                buffer.rng.bit_generator.state = resumed["rng"]["buffer"]
        buffer.end_episode()
        env.unwrapped.np_random = np.random.Generator(np.random.PCG64())
        env.unwrapped.np_random.bit_generator.state = resumed["rng"]["env"]
        obs, info = env.reset()
        log.info("resumed %s at step %d", run_dir, c.step)
    else:
        if cfg.init:
            load_init_weights(agent, cfg.init)
            log.info("initialised actor and critic from %s", cfg.init)
        obs, info = env.reset(seed=cfg.seed)
    frames, heads = step_frames(env, geom)
    buffer.add_reset(frames, heads, obs["goal"])
    noise.reset()
    # A run given several torch threads has the machine to itself: sample on several too.
    buffer.parallel = cfg.num_threads > 1

    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    writer = SummaryWriter(str(run_dir / "tb"), purge_step=c.step if resumed else None)
    eval_envs: dict[str, Any] = {}
    recent: deque[dict[str, float]] = deque(maxlen=100)
    losses: dict[str, list[float]] = {
        "critic_loss": [],
        "actor_loss": [],
        "q_mean": [],
        "actor_preact_abs": [],
    }
    ep = EpisodeStats()
    ep_goal_seeking = (
        bool(rng.random() < 0.5) if cfg.warmup_policy == "mixed" else cfg.warmup_policy == "goal"
    )
    t_session = time.perf_counter()
    wall0 = c.wall_s
    hw = {
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "platform": platform.platform(),
    }
    t_log, step_log, upd_log = time.perf_counter(), c.step, c.updates

    def save_all(final: bool = False) -> None:
        c.wall_s = wall0 + time.perf_counter() - t_session
        meta = {
            "policy": cfg.policy,
            "env_steps": c.step,
            "updates": c.updates,
            "episodes": c.episodes,
            "wall_clock_s": c.wall_s,
            "last_eval": hist["eval"][-len(cfg.eval.env_ids or (cfg.env.id,)) :],
        }
        save_checkpoint(run_dir / POLICY_LAST, policy_payload(agent, cfg, meta), "policy")
        if cfg.save_buffer and not final:
            buffer.save(run_dir / REPLAY)
        save_checkpoint(
            ckpt_path,
            {
                "config": train_config_to_dict(cfg),
                "ddpg": agent.state_dict(),
                "noise": noise.state_dict(),
                "rng": {
                    "warmup": _rng_state(rng),
                    "buffer": _rng_state(buffer.rng),
                    "env": _rng_state(env.unwrapped.np_random),
                    "torch": torch.get_rng_state(),
                },
                "counters": dataclasses.asdict(c),
                "history": hist,
                "buffer_written": buffer.written,
                "complete": final,
            },
            "train",
        )
        write_progress()

    def write_progress() -> None:
        doc = {
            "config": train_config_to_dict(cfg),
            "counters": dataclasses.asdict(c),
            "hardware": hw,
            **hist,
        }
        atomic_write_text(run_dir / PROGRESS, json.dumps(doc, indent=1) + "\n")

    def run_eval() -> None:
        ids = cfg.eval.env_ids or (cfg.env.id,)
        for eid in ids:
            if eid not in eval_envs:
                eval_envs[eid] = make_env(cfg, "val", eid)
            agent.actor.eval()
            m = evaluate_policy(
                lambda o: agent.act(o["scan"], o["goal"]), eval_envs[eid], cfg.eval.episodes
            )
            hist["eval"].append({"step": c.step, "env_id": eid, **m})
            for k, v in m.items():
                if v is not None:
                    writer.add_scalar(f"eval/{eid.split('/')[-1]}/{k}", v, c.step)
            log.info("eval %s at %d: success %.2f", eid, c.step, m["success_rate"])
        rows = hist["eval"][-len(ids) :]
        mean_success = float(np.mean([r["success_rate"] for r in rows]))
        writer.add_scalar("eval/mean_success_rate", mean_success, c.step)
        if mean_success > c.best_success:
            c.best_success = mean_success
            meta = {
                "policy": cfg.policy,
                "env_steps": c.step,
                "updates": c.updates,
                "episodes": c.episodes,
                "wall_clock_s": wall0 + time.perf_counter() - t_session,
                "best_eval": rows,
                "mean_success_rate": mean_success,
            }
            save_checkpoint(run_dir / POLICY_BEST, policy_payload(agent, cfg, meta), "policy")

    bar = tqdm(
        total=cfg.total_steps,
        initial=c.step,
        disable=not progress,
        dynamic_ncols=True,
        desc=f"ddpg {cfg.policy}",
        unit="step",
    )
    try:
        while c.step < cfg.total_steps:
            if stop_at is not None and c.step >= stop_at:
                return hist
            # -------------------------------------------------------- act
            if c.step < cfg.warmup_steps and cfg.warmup_policy != "actor":
                if ep_goal_seeking:
                    action = goal_seeking_action(obs["goal"], rng, 0.3, cfg.net.action_mode)
                else:
                    action = random_action(rng, box)
            else:
                a = agent.act(obs["scan"], obs["goal"]) + sigma_scale * noise.sample(c.step)
                action = np.clip(a, a_lo, a_hi)
            action = action.astype(np.float32)
            # -------------------------------------------------------- step + store
            obs, reward, terminated, truncated, info = env.step(action)
            frames, heads = step_frames(env, geom)
            buffer.add_step(action, reward, terminated, truncated, frames, heads, obs["goal"])
            ep.add(reward, info)
            c.step += 1
            bar.update(1)
            # -------------------------------------------------------- learn
            if (
                c.step >= cfg.warmup_steps
                and len(buffer) >= max(cfg.min_buffer, cfg.batch_size)
                and c.step % cfg.update_every == 0
            ):
                for _ in range(cfg.updates_per_round):
                    batch = buffer.sample(
                        cfg.batch_size,
                        cfg.ddpg.gamma,
                        cfg.n_step,
                        conv,
                        terminal_frac=cfg.terminal_oversample,
                        terminal_window=cfg.terminal_window,
                        blocks=blocks,
                    )
                    out = agent.update(
                        Batch.from_numpy(batch),
                        update_actor=c.updates >= cfg.actor_warmup_updates,
                    )
                    c.updates += 1
                    for k, v in out.items():
                        losses[k].append(v)
            # -------------------------------------------------------- episode end
            if terminated or truncated:
                c.episodes += 1
                outcome = info["outcome"]
                recent.append(
                    {
                        "success": float(outcome == "reached"),
                        "collision": float(outcome == "collision"),
                        "return": ep.ret,
                        "length": ep.steps,
                        "r_ego": ep.r_ego,
                        "r_social": ep.r_social,
                        "r_goal": ep.r_goal,
                    }
                )
                out_of_time = cfg.max_wall_s > 0 and (
                    wall0 + time.perf_counter() - t_session >= cfg.max_wall_s
                )
                if out_of_time:
                    log.info("max_wall_s reached at step %d", c.step)
                    break
                if cfg.eval.every_steps and c.step >= c.next_eval:
                    run_eval()
                    c.next_eval = (c.step // cfg.eval.every_steps + 1) * cfg.eval.every_steps
                if cfg.checkpoint_every and c.step >= c.next_ckpt:
                    c.next_ckpt = (c.step // cfg.checkpoint_every + 1) * cfg.checkpoint_every
                    save_all()
                obs, info = env.reset()
                frames, heads = step_frames(env, geom)
                buffer.add_reset(frames, heads, obs["goal"])
                noise.reset()
                ep = EpisodeStats()
                if cfg.warmup_policy == "mixed":
                    ep_goal_seeking = bool(rng.random() < 0.5)
            # -------------------------------------------------------- log
            if c.step % cfg.log_every == 0:
                now = time.perf_counter()
                sps = (c.step - step_log) / max(now - t_log, 1e-9)
                ups = (c.updates - upd_log) / max(now - t_log, 1e-9)
                t_log, step_log, upd_log = now, c.step, c.updates
                row: dict[str, float] = {"step": c.step, "steps_per_s": sps, "updates_per_s": ups}
                if recent:
                    for k in recent[0]:
                        row[k] = float(np.mean([e[k] for e in recent]))
                for k, v in losses.items():
                    if v:
                        row[k] = float(np.mean(v))
                        v.clear()
                row["noise_sigma"] = noise.sigma(c.step)
                row["buffer"] = len(buffer)
                for k, v in row.items():
                    if k != "step":
                        writer.add_scalar(f"train/{k}", v, c.step)
                hist["train_curve"].append(row)
                log.info(
                    "step %d: %.1f steps/s, %.1f updates/s, success %.2f, return %.2f, "
                    "critic loss %.4f, Q %.2f, mean |u| %.2f",
                    c.step,
                    sps,
                    ups,
                    row.get("success", float("nan")),
                    row.get("return", float("nan")),
                    row.get("critic_loss", float("nan")),
                    row.get("q_mean", float("nan")),
                    row.get("actor_preact_abs", float("nan")),
                )
                bar.set_postfix(
                    succ=f"{row.get('success', 0):.2f}",
                    ret=f"{row.get('return', 0):.1f}",
                    sps=f"{sps:.0f}",
                )
        if cfg.eval.every_steps:
            run_eval()
        save_all(final=c.step >= cfg.total_steps)
        c.wall_s = wall0 + time.perf_counter() - t_session
        write_progress()
        return hist
    finally:
        bar.close()
        writer.close()
        env.close()
        for e in eval_envs.values():
            e.close()
