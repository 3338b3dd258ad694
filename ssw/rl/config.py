"""The typed training config (frozen dataclasses), loaded strictly from TOML/JSON + overrides.

``load_train_config(path, overrides)`` reads a file (unknown or missing keys fail with a
message naming the key and the file, via ``ssw.config``) and applies ``--set key=value``
overrides with dotted keys (``ddpg.actor_lr=3e-4``, ``env.id="ssw/Empty-v0"``); values are
parsed as TOML literals (so ``3e-4``, ``true``, ``[4, 16]``), anything else as a string.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import tomllib

from ssw.config import ConfigError, config_from_dict, config_to_dict
from ssw.rl.ddpg import DDPGConfig
from ssw.rl.networks import NetConfig
from ssw.rl.noise import NoiseConfig

#: The robot fields ``EnvConfig.robot_cfg`` may change (the others shape the observation).
ROBOT_CFG_KEYS = ("max_acc_v", "max_acc_w")


@dataclass(frozen=True)
class EnvConfig:
    """The training env."""

    id: str = "ssw/Train-v0"
    """gymnasium id (ssw.envs)."""
    reward: Literal["ego", "social"] = "ego"
    """ego: R_e + R_g; social: R_e + R_s + R_g."""
    generator_cfg: dict[str, Any] = field(default_factory=dict)
    """Fields of the scenario generator's config that differ from its defaults."""
    perturb: str = ""
    """Domain randomisation of the training env (``ssw.envs.perturb``): a preset name
    ("train_dr", "real", ...) or "key=value,..." text with "key=lo:hi" ranges drawn per
    episode; empty: none. Only the training env is perturbed: the periodic evaluation stays on
    the unperturbed validation envs, so runs with and without it compare on the same scale."""
    reward_cfg: dict[str, Any] = field(default_factory=dict)
    """Fields of the reward constants (``ssw.task.reward.RewardConfig``) that differ from the
    paper's, e.g. {social_scale = 1.0}: the training env only, like ``perturb``; the periodic
    evaluation (and ``ssw eval``) count violations with the paper's constants."""

    robot_cfg: dict[str, float] = field(default_factory=dict)
    """Controller limits of the training env's Jackal that differ from its defaults
    (``ssw.robot.RobotModel``: only ``max_acc_v`` [m/s^2] and ``max_acc_w`` [rad/s^2]), e.g.
    {max_acc_v = 4.9, max_acc_w = 10.0}, what the PyBullet Jackal achieves on mu = 0.5 tyres
    where the 2D default is the ROS controller's 20 / 25. The training env only."""

    def __post_init__(self) -> None:
        for key, val in self.robot_cfg.items():
            if key not in ROBOT_CFG_KEYS:
                raise ValueError(
                    f"env.robot_cfg: unknown key {key!r}; known: {list(ROBOT_CFG_KEYS)}"
                )
            if isinstance(val, bool) or not isinstance(val, int | float) or not val > 0:
                raise ValueError(f"env.robot_cfg.{key} must be a number > 0, got {val!r}")
        if self.reward_cfg:
            from ssw.task.reward import RewardConfig

            known = sorted(f.name for f in fields(RewardConfig))
            bad = sorted(set(self.reward_cfg) - set(known))
            if bad:
                raise ValueError(f"env.reward_cfg: unknown key(s) {bad}; known: {known}")
            try:  # RewardConfig's own checks (a non-number fails its comparisons: TypeError)
                RewardConfig(**self.reward_cfg)
            except (TypeError, ValueError) as e:
                raise ValueError(f"env.reward_cfg: {e}") from None
        if self.perturb:
            from ssw.envs.perturb import parse_perturb

            try:
                parse_perturb(self.perturb)
            except ValueError as e:
                raise ValueError(f"env.perturb: {e}") from None


@dataclass(frozen=True)
class EvalConfig:
    """Periodic evaluation of the deterministic actor on validation scenes."""

    every_steps: int = 25_000
    """Evaluate at the first episode end after every this many env steps (0: never)."""
    episodes: int = 50
    """Episodes per evaluated env: the validation scene seeds split_seed("val", 0..n-1)."""
    env_ids: tuple[str, ...] = ()
    """Envs to evaluate on; empty: the training env. policy_best.pt is the evaluation with the
    best success rate averaged over these envs."""


@dataclass(frozen=True)
class TrainConfig:
    """One DDPG training run (ego or social policy)."""

    policy: Literal["ego", "social"] = "ego"
    """Which of the paper's policies this run trains (names the run; env.reward sets R)."""
    seed: int = 0
    """Seeds the networks' init, the env's scene stream, the noise and the replay sampling."""
    total_steps: int = 500_000
    """Env steps to train for."""
    max_wall_s: float = 0.0
    """Also stop at the first episode end after this much wall-clock, summed over the run's
    sessions [s] (0: no limit); the run then ends as at total_steps (final evaluation and
    checkpoint) and --resume with a larger max_wall_s or total_steps continues it."""
    env: EnvConfig = field(default_factory=EnvConfig)
    net: NetConfig = field(default_factory=NetConfig)
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    buffer_size: int = 1_000_000
    """Replay capacity [transitions]."""
    batch_size: int = 128
    """Minibatch size."""
    n_step: int = 1
    """n-step returns (1: the textbook one-step target)."""
    warmup_steps: int = 5_000
    """Env steps collected with the warm-up policy before the actor acts and learning starts."""
    warmup_policy: Literal["random", "goal", "mixed", "actor"] = "mixed"
    """random: uniform actions; goal: steer at the goal bearing with noise; mixed: per episode,
    half and half (collisions and arrivals both appear in the buffer early); actor: the actor
    + exploration noise (for a run initialised from a trained policy)."""
    min_buffer: int = 1_000
    """Transitions needed in the buffer before updates (matters after a resume without the
    buffer file)."""
    update_every: int = 1
    """Env steps between update rounds."""
    updates_per_round: int = 1
    """Updates per round: the update-to-data ratio is updates_per_round / update_every."""
    terminal_oversample: float = 0.0
    """Fraction of each batch drawn from the last ``terminal_window`` steps before episode ends
    by termination (goal, collision) instead of uniformly (``ReplayBuffer.sample``; 0: the
    textbook uniform replay). Not in the paper: a re-weighting of the rare -10 / +10 events."""
    terminal_window: int = 10
    """Steps before a terminated transition that ``terminal_oversample`` draws from."""
    actor_warmup_updates: int = 0
    """Updates at the start that train only the critic, the actor held fixed. For a run
    initialised from another policy (the social policy from ego): its critic first learns the
    new reward and the fresh replay data, and only then steers the actor, instead of pulling an
    already good actor around with a critic that is still adapting."""
    num_threads: int = 2
    """torch.set_num_threads for the learner."""
    checkpoint_every: int = 10_000
    """Write checkpoint.pt (+ the replay file) at the first episode end after every this many
    env steps; checkpointing at episode ends makes a resumed run continue exactly."""
    save_buffer: bool = True
    """Also write the replay buffer (replay.npz) with each checkpoint, for --resume."""
    log_every: int = 1_000
    """Env steps between TensorBoard / progress.json scalar writes."""
    init: str = ""
    """Checkpoint to initialise actor and critic from (the social policy: the ego policy)."""

    def __post_init__(self) -> None:
        for name in ("total_steps", "buffer_size", "batch_size", "n_step", "update_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"TrainConfig.{name} must be >= 1, got {getattr(self, name)}")
        for name in (
            "warmup_steps",
            "min_buffer",
            "updates_per_round",
            "checkpoint_every",
            "actor_warmup_updates",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"TrainConfig.{name} must be >= 0, got {getattr(self, name)}")
        if self.num_threads < 1:
            raise ValueError(f"TrainConfig.num_threads must be >= 1, got {self.num_threads}")
        if not 0.0 <= self.terminal_oversample < 1.0:
            raise ValueError(
                f"TrainConfig.terminal_oversample must be in [0, 1), got {self.terminal_oversample}"
            )
        if self.terminal_window < 1:
            raise ValueError(
                f"TrainConfig.terminal_window must be >= 1, got {self.terminal_window}"
            )


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict[str, Any], overrides: list[str], source: str) -> dict[str, Any]:
    """Apply ``key=value`` overrides (dotted keys) to a nested config dict (a copy)."""
    out = copy.deepcopy(data)
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"{source}: --set {item!r}: expected key=value")
        key, text = item.split("=", 1)
        parts = key.strip().split(".")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"{source}: --set {key}: {p} is not a table")
        node[parts[-1]] = _parse_value(text.strip())
    return out


def load_train_config(
    path: str | os.PathLike[str] | None = None, overrides: list[str] | None = None
) -> TrainConfig:
    """Config from a .toml/.json file (or the defaults) with ``--set`` overrides applied."""
    data: dict[str, Any] = {}
    source = "<defaults>"
    if path is not None:
        source = str(path)
        try:
            raw = open(path, "rb").read()
        except FileNotFoundError:
            raise ConfigError(f"{source}: no such file") from None
        try:
            if str(path).endswith(".toml"):
                data = tomllib.loads(raw.decode("utf-8"))
            else:
                import json

                data = json.loads(raw.decode("utf-8"))
        except (ValueError, UnicodeDecodeError) as e:
            raise ConfigError(f"{source}: cannot parse: {e}") from None
    if overrides:
        data = apply_overrides(data, overrides, source if path else "--set")
    try:
        return config_from_dict(TrainConfig, data, source)
    except ConfigError:
        raise
    except (ValueError, TypeError) as e:  # __post_init__ checks
        raise ConfigError(f"{source}: {e}") from None


def train_config_to_dict(cfg: TrainConfig) -> dict[str, Any]:
    """Plain nested dict of ``cfg`` (for the run directory's config.json and checkpoints)."""
    return config_to_dict(cfg)


def train_config_from_dict(data: dict[str, Any], source: str) -> TrainConfig:
    """Rebuild a TrainConfig from ``train_config_to_dict`` output (e.g. a checkpoint's)."""
    return config_from_dict(TrainConfig, data, source)


def replace(cfg: Any, **changes: Any) -> Any:
    """dataclasses.replace (re-exported for the train entry points)."""
    return dataclasses.replace(cfg, **changes)
