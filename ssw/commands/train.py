"""``ssw train``: train the ego / social DDPG policies (or the CADRL baseline).

  ssw train --policy ego    [--config F] [--set k=v ...] [--run-dir D] [--resume]
  ssw train --policy social --init runs/ego/policy_best.pt [--config F] ...
  ssw train --policy cadrl [--config F] [--run-dir D] -- [cadrl_train arguments]

Without ``--config`` the policy's shipped config is used (train/configs/<policy>.toml).
``--set`` overrides config keys (dotted, TOML values: ``--set ddpg.actor_lr=3e-4``).
``--resume`` continues the run in ``--run-dir`` from its last checkpoint with the run's own
config (the checkpoint's): only ``total_steps``, ``max_wall_s`` and ``num_threads`` may be changed,
with ``--set``; ``--config`` and ``--init`` do not apply. Prints the run directory when done.
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ssw.rl.config import TrainConfig

POLICIES = ("ego", "social", "cadrl")
#: The keys ``--set`` may change on ``--resume``: the run's length and the learner's thread count
#: (a hardware setting). Everything else stays the run's own config.
RESUME_KEYS = ("total_steps", "max_wall_s", "num_threads")


def default_config(policy: str) -> Path:
    """train/configs/<policy>.toml of this checkout."""
    return Path(__file__).resolve().parents[2] / "train" / "configs" / f"{policy}.toml"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", choices=POLICIES, required=True, help="which policy to train")
    p.add_argument("--config", metavar="F", help="TOML/JSON TrainConfig (default: the policy's)")
    p.add_argument(
        "--set",
        metavar="K=V",
        action="append",
        default=[],
        help="override a config key (dotted; repeatable), e.g. --set total_steps=200000",
    )
    p.add_argument("--init", metavar="CKPT", help="initialise actor and critic from CKPT")
    p.add_argument("--run-dir", metavar="D", help="run directory (default: runs/<policy>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --run-dir")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "extra", nargs=argparse.REMAINDER, help="cadrl only: arguments for cadrl_train (after --)"
    )


def run(args: argparse.Namespace) -> int:
    extra = [a for a in (args.extra or []) if a != "--"]
    if args.policy == "cadrl":
        if importlib.util.find_spec("ssw.policies.cadrl_train") is None:
            raise ValueError("--policy cadrl: ssw.policies.cadrl_train is not in this checkout")
        from ssw.policies.cadrl_train import main as cadrl_main

        argv = list(extra)
        if args.config:
            argv = ["--config", args.config, *argv]
        if args.run_dir:
            argv = ["--out", args.run_dir, *argv]
        return int(cadrl_main(argv) or 0)
    if extra:
        raise ValueError(f"unexpected arguments for --policy {args.policy}: {' '.join(extra)}")
    return train_ddpg(
        args.policy, args.config, args.set, args.init, args.run_dir, args.resume, args.no_progress
    )


def train_ddpg(
    policy: str,
    config: str | None,
    overrides: list[str],
    init: str | None,
    run_dir: str | None,
    resume: bool,
    no_progress: bool = False,
) -> int:
    from ssw.rl.config import load_train_config
    from ssw.rl.trainer import CHECKPOINT, train

    out = Path(run_dir or f"runs/{policy}")
    if resume:
        if config or init:
            what = "--config" if config else "--init"
            raise ValueError(
                f"--resume continues {out} with the run's own config (its checkpoint); drop {what}"
            )
        cfg = resume_config(out, overrides)
        path: str | Path = out / CHECKPOINT
    else:
        sets = list(overrides)
        if init:
            sets.append(f"init={_toml_str(init)}")
        path = config or default_config(policy)
        cfg = load_train_config(path, sets)
    if cfg.policy != policy:
        raise ValueError(f"{path}: policy = {cfg.policy!r}, but --policy {policy} was asked for")
    if policy == "social" and not cfg.init and not resume:
        raise ValueError(
            "--policy social needs --init <ego checkpoint> (the paper trains it from ego)"
        )
    train(cfg, out, resume=resume, progress=not no_progress)
    print(out)
    return 0


def resume_config(run_dir: Path, overrides: list[str]) -> TrainConfig:
    """The TrainConfig a resumed run continues with: its checkpoint's, with ``--set`` applied to
    the ``RESUME_KEYS`` only. (Built from a config file instead, a resume would silently take
    that file's length and thread count: two 1-thread runs sharing 2 cores, resumed so, ran on
    2 threads each at a third of their speed.)"""
    from ssw.config import ConfigError
    from ssw.rl.checkpoint import load_checkpoint
    from ssw.rl.config import apply_overrides, train_config_from_dict
    from ssw.rl.trainer import CHECKPOINT

    ckpt = run_dir / CHECKPOINT
    for item in overrides:
        key = item.split("=", 1)[0].strip()
        if key not in RESUME_KEYS:
            raise ValueError(
                f"--resume --set {key}: only {', '.join(RESUME_KEYS)} may change; the rest is "
                f"the run's own config ({ckpt})"
            )
    saved = load_checkpoint(ckpt, kind="train")["config"]
    data = apply_overrides(saved, overrides, "--set")
    try:
        return train_config_from_dict(data, str(ckpt))
    except ConfigError:
        raise
    except (ValueError, TypeError) as e:  # __post_init__ checks, e.g. num_threads=0
        raise ConfigError(f"--set: {e}") from None


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'
