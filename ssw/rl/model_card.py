"""Model cards and policy export: assets/policies/<name>/{policy.pt, model_card.json,
learning_curve.png}.

``export_policy(run_dir, out_dir)`` copies a run's best (or last) "policy" checkpoint to
``out_dir/policy.pt`` (actor + critic weights + configs: a few hundred kB) and writes the model
card: the training config, env steps, updates, wall-clock, hardware, torch version, git commit,
the validation history, and, if given, the test-seed evaluation of ``ssw eval`` (its
summary.csv rows). The learning curve (training success / return over env steps, validation
success) is drawn with matplotlib (Agg backend).
"""

from __future__ import annotations

import csv
import json
import os
import platform
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from ssw.rl.checkpoint import CheckpointError, current_umask, load_checkpoint, save_checkpoint
from ssw.scene import atomic_write_text

CARD = "model_card.json"
CURVE = "learning_curve.png"
POLICY = "policy.pt"


def git_commit(repo: str | os.PathLike[str] | None = None) -> str:
    """HEAD's commit hash (with "+dirty" if the tree has changes), or "unknown"."""
    cwd = Path(repo) if repo else Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=10
        )
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=10,
        )
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def hardware() -> dict[str, Any]:
    """The machine the card is written on (training hardware is recorded by the trainer)."""
    import torch

    return {
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
    }


def read_eval_summary(eval_dir: str | os.PathLike[str]) -> list[dict[str, str]]:
    """Rows of an ``ssw eval`` run's summary.csv."""
    path = Path(eval_dir) / "summary.csv"
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such file (is {eval_dir} an ssw eval run?)") from None


def method_rows(eval_dir: str | os.PathLike[str], method: str) -> list[dict[str, str]]:
    """The summary.csv rows of ``method`` in an ``ssw eval`` run (ValueError if it has none)."""
    rows = [r for r in read_eval_summary(eval_dir) if r.get("method") == method]
    if not rows:
        raise ValueError(f"{Path(eval_dir) / 'summary.csv'}: no rows for method {method!r}")
    return rows


def read_robustness(eval_dir: str | os.PathLike[str], method: str) -> dict[str, Any]:
    """The perturbation sweep of ``method`` in an ``ssw eval --perturb-sweep`` run, for the card:
    per perturbation, success / collision rates and ego / social scores over the whole suite
    (its ``all`` row where the suite has several groups)."""
    rows = method_rows(eval_dir, method)
    pooled = {r["perturbation"] for r in rows if r["group"] == "all"}
    out: dict[str, dict[str, float | int]] = {}
    for r in rows:
        if r["perturbation"] in pooled and r["group"] != "all":
            continue
        out[r["perturbation"]] = {
            "n_episodes": int(r["n_episodes"]),
            **{
                k: float(r[k])
                for k in ("success_rate", "collision_rate", "ego_score", "social_score")
                if r.get(k) not in (None, "")
            },
        }
    try:
        command = json.loads((Path(eval_dir) / "config.json").read_text())["command"]
    except (OSError, ValueError, KeyError):
        command = None
    return {"command": command, "suites": sorted({r["suite"] for r in rows}), "rows": out}


def _identity(meta: dict[str, Any] | None) -> tuple[Any, ...] | None:
    """What tells two checkpoints apart in a lineage; None for one without counters."""
    if not meta or meta.get("env_steps") is None:
        return None
    return tuple(meta.get(k) for k in ("policy", "env_steps", "updates", "wall_clock_s"))


def init_lineage(
    init: str | None, max_depth: int = 8, own_meta: dict[str, Any] | None = None
) -> list[dict[str, Any]]:
    """The chain of checkpoints a run was initialised from (``config.init``, then that
    checkpoint's own ``init``, ...): what each contributed in env steps, updates and wall-clock.
    A checkpoint no longer on disk ends the chain with ``"available": False``. So does a path
    that now holds a later checkpoint, one already in the chain (or ``own_meta``'s): a
    fine-tune shipped over the file it started from (assets/policies/ego_vw, session 21) would
    otherwise count its own steps twice; ``"overwritten": True`` says so."""
    chain: list[dict[str, Any]] = []
    seen: set[str] = set()
    known = {_identity(own_meta)} - {None}
    while init and init not in seen and len(chain) < max_depth:
        seen.add(init)
        try:
            data = load_checkpoint(init)
        except CheckpointError:
            chain.append({"checkpoint": init, "available": False})
            break
        meta = data.get("meta", {})
        ident = _identity(meta)
        if ident is not None and ident in known:
            chain.append({"checkpoint": init, "available": False, "overwritten": True})
            break
        known.add(ident)
        chain.append(
            {
                "checkpoint": init,
                "policy": meta.get("policy"),
                "env_steps": meta.get("env_steps"),
                "updates": meta.get("updates"),
                "wall_clock_s": meta.get("wall_clock_s"),
            }
        )
        init = (data.get("config") or {}).get("init") or None
    return chain


def plot_learning_curve(progress: dict[str, Any], path: str | os.PathLike[str], title: str) -> None:
    """Training success (last 100 episodes) and return vs env steps, validation success."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = progress.get("train_curve", [])
    evals = progress.get("eval", [])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    steps = [r["step"] for r in curve if "success" in r]
    ax1.plot(steps, [r["success"] for r in curve if "success" in r], label="train (last 100 ep.)")
    for eid in sorted({e["env_id"] for e in evals}):
        pts = [(e["step"], e["success_rate"]) for e in evals if e["env_id"] == eid]
        ax1.plot(*zip(*pts, strict=True), "o-", label=f"validation {eid}")
    ax1.set(xlabel="env steps", ylabel="success rate", ylim=(-0.02, 1.02), title="success")
    ax1.legend(fontsize=7)
    ax2.plot(steps, [r["return"] for r in curve if "return" in r])
    ax2.set(xlabel="env steps", ylabel="episode return", title="return (last 100 ep.)")
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_model_card(
    out_dir: str | os.PathLike[str],
    name: str,
    policy_ckpt: dict[str, Any],
    progress: dict[str, Any],
    source: str,
    evaluation: list[dict[str, str]] | None = None,
    robustness: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write out_dir/model_card.json and learning_curve.png; returns the card."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta = policy_ckpt.get("meta", {})
    counters = progress.get("counters", {})
    card = {
        "name": name,
        "algorithm": "DDPG (Lillicrap et al. 2015)",
        "paper": "Jin et al., Mapless Navigation among Dynamics with Social-safety-awareness",
        "source": source,
        "checkpoint_env_steps": meta.get("env_steps"),
        "checkpoint_updates": meta.get("updates"),
        "checkpoint_wall_clock_s": meta.get("wall_clock_s"),
        "run_env_steps": counters.get("step"),
        "run_wall_clock_s": counters.get("wall_s"),
        "run_episodes": counters.get("episodes"),
        "training_hardware": progress.get("hardware") or meta.get("hardware"),
        "card_hardware": hardware(),
        "git_commit": git_commit(),
        "config": policy_ckpt.get("config"),
        "net": policy_ckpt.get("net"),
        "validation_at_checkpoint": meta.get("best_eval") or meta.get("last_eval"),
        "validation_history": progress.get("eval", []),
        "test_evaluation": evaluation,
        "learning_curve": CURVE,
    }
    if meta.get("averaged_from"):  # a parameter average of snapshots (ssw.rl.averaging)
        card["averaged_from"] = meta["averaged_from"]
    lineage = init_lineage((policy_ckpt.get("config") or {}).get("init"), own_meta=meta)
    if lineage:
        card["initialised_from"] = lineage
        steps = [meta.get("env_steps")] + [c.get("env_steps") for c in lineage]
        walls = [meta.get("wall_clock_s")] + [c.get("wall_clock_s") for c in lineage]
        if all(isinstance(x, int | float) for x in steps + walls):
            card["lineage_env_steps"] = int(sum(steps))
            card["lineage_wall_clock_s"] = float(sum(walls))
    if robustness is not None:
        card["robustness"] = robustness
    plot_learning_curve(progress, out / CURVE, f"{name}: DDPG learning curve")
    atomic_write_text(out / CARD, json.dumps(card, indent=2, default=str) + "\n")
    return card


def export_policy(
    run_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    which: str = "best",
    name: str | None = None,
    eval_dir: str | os.PathLike[str] | None = None,
    robustness_dir: str | os.PathLike[str] | None = None,
    method: str | None = None,
    checkpoint: str | os.PathLike[str] | None = None,
) -> Path:
    """Copy the run's policy_{which}.pt to out_dir/policy.pt and write its model card.
    ``checkpoint``: export this policy file of the run instead (e.g. a copy of policy_last.pt
    taken mid-run and chosen on the validation suites); the card's curve is still the run's.
    ``eval_dir``: an ``ssw eval`` run on the test seeds to embed (its summary.csv);
    ``robustness_dir``: an ``ssw eval --perturb-sweep`` run, embedded per perturbation for
    ``method`` (the method name in that run; default: the card's name)."""
    run = Path(run_dir)
    if which not in ("best", "last"):
        raise ValueError(f"which must be 'best' or 'last', got {which!r}")
    src = Path(checkpoint) if checkpoint is not None else run / f"policy_{which}.pt"
    ckpt = load_checkpoint(src, kind="policy")
    try:
        progress = json.loads((run / "progress.json").read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"{run / 'progress.json'}: no such file") from None
    out = Path(out_dir)
    payload = {k: v for k, v in ckpt.items() if k not in ("format", "version", "kind")}
    save_checkpoint(out / POLICY, payload, "policy")
    card_method = method or name or out.name
    # the card's own rows (an eval run may hold several methods)
    evaluation = method_rows(eval_dir, card_method) if eval_dir else None
    robust = read_robustness(robustness_dir, card_method) if robustness_dir else None
    write_model_card(
        out,
        name or out.name,
        ckpt,
        progress,
        source=f"{src}",
        evaluation=evaluation,
        robustness=robust,
    )
    return out / POLICY
