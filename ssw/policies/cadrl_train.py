"""Training of the CADRL value network: imitation of an ORCA robot, then RL (Chen et al. 2017).

1. **Imitation**: ``demo_episodes`` crowd scenes (train split) are replayed with the robot added
   to the ORCA crowd as one more agent (start, goal, the robot's radius, ``v_pref``) in an
   ``ssw.crowd.Crowd``; ORCA's velocity for it is tracked by the unicycle (turn toward it, then
   drive; see ``orca_demonstration``), so turning time is part of the demonstration. Every
   ``demo_stride``-th state of a run that reaches the goal at t_g gets the value target
   ``gamma^((t_g - t) * v_pref)`` (the pair with the closest pedestrian). The value network is
   fit by MSE, and the demonstrations stay in the replay memory as fixed targets.
2. **RL**: episodes in the 2D world (``ssw.sim2d.World``, the eval backend) driven by the
   one-step lookahead policy with epsilon-greedy exploration (``eps_start`` -> ``eps_end``
   linearly over ``eps_decay_episodes``). Each step t gives a transition to the state
   K = ``lookahead_s / dt`` steps later: ``y = sum_i gamma^((i-t) dt v_pref) r_i +
   gamma^((j-t) dt v_pref) * (R_terminal | min over pairs V_target(s_j))`` where r_i is the
   discomfort penalty (``discomfort_factor * (d_i - discomfort_dist) * dt`` when the clearance
   d_i < discomfort_dist), R_terminal = +1 (goal) or -0.25 (collision); a timeout bootstraps.
   Bootstrapped values are capped at the goal reward. Minibatch Adam updates after every
   episode, on the RL transitions and the demonstrations (kept in a protected block of the
   memory); the target network is copied every ``target_update_episodes`` episodes.
3. **Selection** (``select_every`` > 0): every ``select_every`` RL episodes the greedy policy
   is validated on ``select_episodes`` val-split scenes per crowd size (a seed block of its
   own) and the network with the best mean success is the one returned and saved (the RL value
   keeps fluctuating: on the shipped run, 0.90 after imitation, 0.70-0.90 during RL).

Scenes: the ``crowd`` generator, crowd sizes cycled over ``crowd_sizes`` (0 = no pedestrian:
the far dummy agent, so the value also knows the empty floor), half of the cycles with a
uniformly random start heading (``wide_heading_fraction``; the crowd generator's own noise is
+-0.5 rad), train-split seeds in blocks disjoint from every evaluation seed.

``torch.set_num_threads(threads)`` (default 1): the machine is shared.
"""

from __future__ import annotations

import argparse
import copy
import json
import logging
import math
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ssw import scenarios
from ssw.policies.cadrl import (
    N_FEATURES,
    CADRLConfig,
    CADRLPolicy,
    ValueNetwork,
    joint_features,
    select_pedestrians,
)
from ssw.robot import RobotModel, jackal
from ssw.scene import PedestrianSpec, Scene
from ssw.seeding import split_seed
from ssw.task.observation import goal_feature
from ssw.task.outcome import episode_outcome
from ssw.types import Outcome

log = logging.getLogger(__name__)

#: Disjoint train-split index blocks: demonstrations, RL episodes.
DEMO_SEED_BASE = 7_000_000
RL_SEED_BASE = 7_500_000


@dataclass(frozen=True)
class TrainConfig:
    """CADRL training schedule."""

    seed: int = 0  # torch init, exploration and scene order
    crowd_sizes: tuple[int, ...] = (0, 4)  # crowd generator n_pedestrians, cycled per episode
    wide_heading_fraction: float = 0.5  # share of scenes with a uniform start heading
    scenario: str = "any"  # crowd generator scenario
    demo_episodes: int = 150  # ORCA demonstrations
    demo_stride: int = 2  # keep every this-many-th demo state
    imitation_epochs: int = 20
    imitation_lr: float = 1e-3
    rl_episodes: int = 300
    rl_lr: float = 3e-4
    eps_start: float = 0.5
    eps_end: float = 0.1
    eps_decay_episodes: int = 150
    batch_size: int = 128
    updates_per_episode: int = 30
    target_update_episodes: int = 10
    memory_size: int = 50_000
    transition_stride: int = 1  # keep every this-many-th RL step as a transition
    max_seconds: float = 0.0  # wall-clock cap on the whole run (0: none); RL stops there
    eval_episodes: int = 0  # validation episodes per crowd size at the end (0: none)
    select_every: int = 0  # every this many RL episodes, validate and keep the best (0: off)
    select_episodes: int = 10  # validation episodes per crowd size for the selection
    threads: int = 1  # torch threads
    policy: CADRLConfig = field(default_factory=CADRLConfig)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"TrainConfig: unknown key {unknown[0]!r}")
        kw = dict(d)
        if "policy" in kw and isinstance(kw["policy"], dict):
            kw["policy"] = CADRLConfig.from_dict(kw["policy"])
        if "crowd_sizes" in kw:
            kw["crowd_sizes"] = tuple(kw["crowd_sizes"])
        return cls(**kw)


def crowd_scene(
    n_pedestrians: int, scenario: str, seed: int, heading_noise_rad: float | None = None
) -> Scene:
    """The crowd generator's scene ``seed`` with ``n_pedestrians`` pedestrians (and, if given,
    that start-heading noise)."""
    cfg: dict[str, Any] = {"n_pedestrians": int(n_pedestrians), "scenario": scenario}
    if heading_noise_rad is not None:
        cfg["heading_noise_rad"] = float(heading_noise_rad)
    return scenarios.generate("crowd", seed, cfg)


def training_scene(cfg: TrainConfig, i: int, seed: int) -> Scene:
    """The i-th training scene: crowd sizes cycled; in a ``wide_heading_fraction`` share of the
    cycles every scene starts with a uniformly random heading (so the value learns turning)."""
    n = cfg.crowd_sizes[i % len(cfg.crowd_sizes)]
    j, f = i // len(cfg.crowd_sizes), cfg.wide_heading_fraction
    wide = f > 0 and int((j + 1) * f) > int(j * f)
    return crowd_scene(n, cfg.scenario, seed, math.pi if wide else None)


# --------------------------------------------------------------------------- replay memory


class Memory:
    """Ring buffer of value targets: y = disc + g * (term if done else min_j V'(next_j)).

    The demonstrations (``push_fixed``) sit in a protected block at the front that the RL
    transitions never overwrite: without them the value drifts once the ring has turned over
    (the RL policy then freezes among pedestrians and its timeouts feed on themselves).
    """

    def __init__(self, capacity: int, max_agents: int, v_max: float = 1.0):
        self.capacity, self.m, self.v_max = capacity, max_agents, v_max
        self.x = np.zeros((capacity, N_FEATURES), np.float32)
        self.disc = np.zeros(capacity, np.float32)
        self.g = np.zeros(capacity, np.float32)
        self.done = np.zeros(capacity, bool)
        self.term = np.zeros(capacity, np.float32)
        self.nx = np.zeros((capacity, max_agents, N_FEATURES), np.float32)
        self.nmask = np.zeros((capacity, max_agents), bool)
        self.size = 0
        self.head = 0
        self.n_fixed = 0  # protected demonstration slots at the front

    def push(
        self,
        x: np.ndarray,
        disc: float,
        g: float,
        done: bool,
        term: float,
        nx: np.ndarray | None = None,
    ) -> None:
        i = self.head
        self.x[i], self.disc[i], self.g[i], self.done[i], self.term[i] = x, disc, g, done, term
        self.nmask[i] = False
        if nx is not None:
            k = min(len(nx), self.m)
            self.nx[i, :k] = nx[:k]
            self.nmask[i, :k] = True
        self.head = i + 1 if i + 1 < self.capacity else self.n_fixed
        self.size = min(self.size + 1, self.capacity)

    def push_fixed(self, x: np.ndarray, y: np.ndarray) -> None:
        """Supervised targets (the demonstrations): done with term = y, g = 1; protected."""
        if self.size != self.n_fixed or len(x) >= self.capacity:
            raise ValueError("demonstrations go first and must leave room for RL transitions")
        for xi, yi in zip(x, y, strict=True):
            self.push(xi, 0.0, 1.0, True, float(yi))
        self.n_fixed = self.size

    def targets(self, idx: np.ndarray, target_net: ValueNetwork) -> torch.Tensor:
        with torch.no_grad():
            v = target_net(torch.from_numpy(self.nx[idx]))  # (B, M)
            v = v.masked_fill(~torch.from_numpy(self.nmask[idx]), math.inf).min(dim=1).values
            v = v.clamp(max=self.v_max)  # no value exceeds the goal reward
            done = torch.from_numpy(self.done[idx])
            boot = torch.where(done, torch.from_numpy(self.term[idx]), v)
            return torch.from_numpy(self.disc[idx]) + torch.from_numpy(self.g[idx]) * boot


# --------------------------------------------------------------------------- imitation


def orca_demonstration(
    scene: Scene, cfg: CADRLConfig, robot: RobotModel, stride: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """States (n, 14) and value targets (n,) of one ORCA-robot run; None if it fails.

    The robot is one more agent of the ORCA crowd, but a unicycle: each step ORCA gives its
    (holonomic) new velocity, the robot turns toward it (omega = 4 * heading error, v = |v_orca|
    * cos(error), 0 beyond 60 degrees) under its own limits (ssw.sim2d.kinematics), and its
    actual position and velocity are written back into the crowd. So the demonstrations, and
    the values learnt from them, include the time the robot needs to turn."""
    from ssw.crowd import Crowd
    from ssw.sim2d.kinematics import integrate_arc, limit_velocity

    sx, sy, theta = scene.robot.start
    goal = np.asarray(scene.robot.goal, dtype=float)
    me = PedestrianSpec(
        start=(sx, sy), waypoints=(tuple(goal),), radius=robot.radius_m, pref_speed=cfg.v_pref_mps
    )
    crowd = Crowd(scene.replace(pedestrians=scene.pedestrians + (me,)))
    n, dt = len(scene.pedestrians), scene.dt
    x, y, v, w = sx, sy, 0.0, 0.0
    feats, times = [], []
    for k in range(int(math.ceil(scene.time_limit_s / dt))):
        pos = np.array([x, y])
        others = crowd.positions[:n], crowd.velocities[:n], crowd.radii[:n], crowd.active[:n]
        if n and np.any(others[3] & (np.hypot(*(others[0] - pos).T) < others[2] + robot.radius_m)):
            return None  # the robot touched someone: no clean demonstration
        if math.hypot(*(pos - goal)) <= scene.goal_tolerance_m:
            y_t = cfg.gamma ** ((k * dt - np.asarray(times)) * cfg.v_pref_mps)
            return np.asarray(feats, np.float32), y_t.astype(np.float32)
        if k % stride == 0:
            p, pv, pr = select_pedestrians(pos, goal, *others, cfg.sensing_range_m, 1)
            f = joint_features(pos, theta, v, w, goal, cfg.v_pref_mps, robot.radius_m, p, pv, pr)
            feats.append(f[0])
            times.append(k * dt)
        crowd.step(dt)
        v_orca = crowd.velocities[n].copy()
        speed = math.hypot(*v_orca)
        err = 0.0 if speed < 1e-6 else math.atan2(v_orca[1], v_orca[0]) - theta
        err = (err + math.pi) % (2 * math.pi) - math.pi
        v_cmd = speed * math.cos(err) if abs(err) < math.pi / 3 else 0.0
        v, w = limit_velocity(v, w, min(v_cmd, cfg.v_pref_mps), 4.0 * err, robot, dt)
        x, y, theta = integrate_arc(x, y, theta, v, w, dt)
        crowd.positions[n] = (x, y)
        crowd.velocities[n] = (v * math.cos(theta), v * math.sin(theta))
    return None


def fit(
    net: ValueNetwork,
    x: np.ndarray,
    y: np.ndarray,
    epochs: int,
    lr: float,
    batch: int,
    rng: np.random.Generator,
    deadline: float,
) -> float:
    """Supervised MSE fit; returns the last epoch's mean loss."""
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    loss_mean = float("nan")
    net.train()
    for _ in range(epochs):
        perm = rng.permutation(len(x))
        total = 0.0
        for i in range(0, len(x), batch):
            j = torch.from_numpy(perm[i : i + batch])
            loss = torch.nn.functional.mse_loss(net(xt[j]), yt[j])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(j)
        loss_mean = total / max(1, len(x))
        if time.monotonic() > deadline:
            break
    net.eval()
    return loss_mean


# --------------------------------------------------------------------------- episodes


def run_episode(
    policy: Any, world: Any, scene: Scene, rng: np.random.Generator
) -> tuple[Outcome, list[Any]]:
    """One episode of any Policy in ``world``; returns the outcome and the states (t = 0..T).

    Observations carry "goal", "raw_scan" and, for privileged policies, "state"."""
    robot = world.robot
    state = world.load(scene, rng)
    policy.reset({"scene": scene, "robot": robot, "dt": scene.dt})
    goal = scene.robot.goal
    states = [state]
    while True:
        obs = {
            "goal": goal_feature(state.pose, state.velocity, goal, robot.max_v, robot.max_w),
            "raw_scan": world.scans()[-1],
        }
        if getattr(policy, "privileged", False):
            obs["state"] = state
        state = world.step(np.asarray(policy.act(obs), dtype=float))
        states.append(state)
        outcome = episode_outcome(state, goal, scene.goal_tolerance_m, scene.time_limit_s)
        if outcome is not Outcome.RUNNING:
            return outcome, states


def evaluate(
    policy: Any,
    sizes: tuple[int, ...],
    episodes: int,
    split: str = "val",
    scenario: str = "any",
    seed_base: int = 0,
) -> dict[str, Any]:
    """Success / collision / timeout rates and mean arrival time of ``policy`` on crowd scenes
    ``split_seed(split, seed_base + i)``, i < episodes, for each crowd size."""
    from ssw.sim2d import World

    world = World(robot=getattr(policy, "robot", None) or jackal())
    out: dict[str, Any] = {}
    for n in sizes:
        counts = {o.value: 0 for o in Outcome}
        times = []
        for i in range(episodes):
            scene = crowd_scene(n, scenario, split_seed(split, seed_base + i))
            outcome, states = run_episode(policy, world, scene, np.random.default_rng(i))
            counts[outcome.value] += 1
            if outcome is Outcome.REACHED:
                times.append(states[-1].t)
        out[str(n)] = {
            "episodes": episodes,
            "success": counts["reached"] / episodes,
            "collision": counts["collision"] / episodes,
            "timeout": counts["timeout"] / episodes,
            "time_s": float(np.mean(times)) if times else float("nan"),
        }
    world.close()
    return out


def _transitions(
    policy: CADRLPolicy,
    states: list[Any],
    goal: np.ndarray,
    outcome: Outcome,
    mem: Memory,
    stride: int,
) -> None:
    """Push the value transitions of one RL episode (see the module docstring)."""
    c, dt = policy.cfg, policy.dt
    k = policy.lookahead_steps
    T = len(states) - 1
    feats = [policy.state_features(s, goal) for s in states]
    disc_r = np.array(
        [
            c.discomfort_factor * (s.nearest_pedestrian_m - c.discomfort_dist_m) * dt
            if s.nearest_pedestrian_m < c.discomfort_dist_m
            else 0.0
            for s in states
        ]
    )
    terminal = {Outcome.REACHED: c.goal_reward, Outcome.COLLISION: c.collision_reward}
    for t in range(0, T, stride):
        j = min(t + k, T)
        steps = np.arange(t + 1, j + 1)
        w = c.gamma ** ((steps - t) * dt * c.v_pref_mps)
        disc = float((w * disc_r[steps]).sum())
        g = c.gamma ** ((j - t) * dt * c.v_pref_mps)
        if j == T and outcome in terminal:
            mem.push(feats[t][0], disc, g, True, terminal[outcome])
        else:
            mem.push(feats[t][0], disc, g, False, 0.0, feats[j])


# --------------------------------------------------------------------------- training


def train(cfg: TrainConfig, out: str | Path | None = None) -> tuple[CADRLPolicy, dict[str, Any]]:
    """Train a CADRL policy; with ``out`` save it there (``policy.pt`` + ``model_card.json``)."""
    from ssw.sim2d import World

    t_start = time.monotonic()
    deadline = t_start + cfg.max_seconds if cfg.max_seconds > 0 else math.inf
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    robot = jackal()
    pc = cfg.policy
    net = ValueNetwork(pc.hidden)
    policy = CADRLPolicy(cfg=pc, net=net, robot=robot, rng=np.random.default_rng(cfg.seed + 1))
    mem = Memory(cfg.memory_size, pc.max_agents, pc.goal_reward)
    stats: dict[str, Any] = {"config": asdict(cfg)}

    # 1. imitation of the ORCA robot
    xs, ys, ok, tried = [], [], 0, 0
    for i in range(cfg.demo_episodes):
        scene = training_scene(cfg, i, split_seed("train", DEMO_SEED_BASE + cfg.seed * 10_000 + i))
        demo = orca_demonstration(scene, pc, robot, cfg.demo_stride)
        tried += 1
        if demo is not None:
            xs.append(demo[0])
            ys.append(demo[1])
            ok += 1
        if time.monotonic() > deadline:
            break
    loss = float("nan")
    n_samples = 0
    if xs:
        x, y = np.concatenate(xs), np.concatenate(ys)
        loss = fit(net, x, y, cfg.imitation_epochs, cfg.imitation_lr, cfg.batch_size, rng, deadline)
        mem.push_fixed(x, y)
        n_samples = len(x)
    stats["imitation"] = {
        "demos_ok": ok,
        "demos": tried,
        "samples": n_samples,
        "mse": loss,
        "seconds": time.monotonic() - t_start,
    }
    log.info("imitation: %d/%d demos, %d samples, mse %.4g", ok, tried, n_samples, loss)

    # 2. RL with one-step lookahead and epsilon-greedy exploration
    target = copy.deepcopy(net)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.rl_lr)
    world = World(robot=robot)
    results: list[str] = []
    selection: list[dict[str, Any]] = []
    best: tuple[float, dict[str, torch.Tensor], int] = (-1.0, {}, 0)
    if cfg.select_every > 0:
        best = _select(policy, cfg, 0, best, selection)
    for ep in range(cfg.rl_episodes):
        if time.monotonic() > deadline:
            break
        frac = min(1.0, ep / max(1, cfg.eps_decay_episodes))
        policy.epsilon = cfg.eps_start + frac * (cfg.eps_end - cfg.eps_start)
        scene = training_scene(cfg, ep, split_seed("train", RL_SEED_BASE + cfg.seed * 100_000 + ep))
        outcome, states = run_episode(policy, world, scene, rng)
        results.append(outcome.value)
        _transitions(
            policy, states, np.asarray(scene.robot.goal, float), outcome, mem, cfg.transition_stride
        )
        net.train()
        for _ in range(cfg.updates_per_episode if mem.size else 0):
            idx = rng.integers(0, mem.size, cfg.batch_size)
            yb = mem.targets(idx, target)
            loss = torch.nn.functional.mse_loss(net(torch.from_numpy(mem.x[idx])), yb)
            opt.zero_grad()
            loss.backward()
            opt.step()
        net.eval()
        if (ep + 1) % cfg.target_update_episodes == 0:
            target.load_state_dict(net.state_dict())
        if cfg.select_every > 0 and (ep + 1) % cfg.select_every == 0:
            best = _select(policy, cfg, ep + 1, best, selection)
        if (ep + 1) % 50 == 0:
            last = results[-50:]
            log.info(
                "RL episode %d: success %.2f collision %.2f (last 50), eps %.2f",
                ep + 1,
                last.count("reached") / len(last),
                last.count("collision") / len(last),
                policy.epsilon,
            )
    world.close()
    policy.epsilon = 0.0
    if cfg.select_every > 0:
        if selection[-1]["rl_episodes"] != len(results):
            best = _select(policy, cfg, len(results), best, selection)
        net.load_state_dict(best[1])
        stats["selection"] = {"history": selection, "best_after_episodes": best[2]}
        log.info("selected the network after %d RL episodes (val success %.3f)", best[2], best[0])
    stats["rl"] = {
        "episodes": len(results),
        "success_last_50": results[-50:].count("reached") / max(1, len(results[-50:])),
        "collision_last_50": results[-50:].count("collision") / max(1, len(results[-50:])),
        "transitions": mem.size,
        "seconds": time.monotonic() - t_start,
    }
    if cfg.eval_episodes > 0:
        stats["eval_val"] = evaluate(policy, cfg.crowd_sizes, cfg.eval_episodes, "val")
    stats["seconds"] = time.monotonic() - t_start
    if out is not None:
        policy.save(Path(out) / "policy.pt", card=model_card(cfg, stats))
    return policy, stats


def _select(
    policy: CADRLPolicy,
    cfg: TrainConfig,
    episodes: int,
    best: tuple[float, dict[str, torch.Tensor], int],
    history: list[dict[str, Any]],
) -> tuple[float, dict[str, torch.Tensor], int]:
    """Validate the greedy policy (val split, ``select_episodes`` per crowd size); keep the
    network with the best mean success (ties: the later one)."""
    eps, policy.epsilon = policy.epsilon, 0.0
    res = evaluate(policy, cfg.crowd_sizes, cfg.select_episodes, "val", cfg.scenario, 900_000)
    policy.epsilon = eps
    score = float(np.mean([r["success"] for r in res.values()]))
    history.append({"rl_episodes": episodes, "val_success": score})
    log.info("selection after %d RL episodes: val success %.3f", episodes, score)
    if score >= best[0]:
        return score, copy.deepcopy(policy.net.state_dict()), episodes
    return best


def model_card(cfg: TrainConfig, stats: dict[str, Any]) -> dict[str, Any]:
    return {
        "name": "cadrl",
        "method": "CADRL (Chen, Liu, Everett, How 2017): value network over the rotated joint "
        "state, imitation of an ORCA robot then RL with one-step lookahead; unicycle actions",
        "privileged": True,
        "task": "navigation among dynamic crowds (ssw crowd generator); no static obstacles",
        "multi_agent": "min over pairwise values of the active pedestrians within "
        f"{cfg.policy.sensing_range_m} m; training targets on the closest pair",
        "robot": "jackal (ssw.robot.jackal): 2 m/s, 4 rad/s, 20 m/s^2, 25 rad/s^2",
        "training": stats,
        "torch": torch.__version__,
    }


# --------------------------------------------------------------------------- entry point


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="train_cadrl", description="Train the CADRL baseline.")
    p.add_argument("--out", default="runs/cadrl", help="output folder (policy.pt, model_card.json)")
    p.add_argument("--config", help="JSON file of TrainConfig fields (unknown keys rejected)")
    p.add_argument("--seed", type=int)
    p.add_argument("--max-seconds", type=float, help="wall-clock cap [s]")
    p.add_argument("--rl-episodes", type=int)
    p.add_argument("--demo-episodes", type=int)
    p.add_argument("--crowd-sizes", type=int, nargs="+")
    p.add_argument("--eval-episodes", type=int)
    return p


def main(args: list[str] | None = None) -> int:
    """``train_cadrl [--out DIR] [--config FILE] [--seed N] [--max-seconds S] ...``."""
    ns = build_parser().parse_args(args)
    d: dict[str, Any] = {}
    if ns.config:
        try:
            d = json.loads(Path(ns.config).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"{ns.config}: cannot read the config: {e}") from None
    for key, val in (
        ("seed", ns.seed),
        ("max_seconds", ns.max_seconds),
        ("rl_episodes", ns.rl_episodes),
        ("demo_episodes", ns.demo_episodes),
        ("crowd_sizes", ns.crowd_sizes),
        ("eval_episodes", ns.eval_episodes),
    ):
        if val is not None:
            d[key] = val
    cfg = TrainConfig.from_dict(d)
    out = Path(ns.out)
    out.mkdir(parents=True, exist_ok=True)
    from ssw.scene import atomic_write_text

    atomic_write_text(out / "train_config.json", json.dumps(asdict(cfg), indent=1) + "\n")
    _, stats = train(cfg, out)
    log.info("done: %s", json.dumps(stats.get("rl", {})))
    return 0
