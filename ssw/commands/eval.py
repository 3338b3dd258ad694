"""``ssw eval``: evaluate policies and baselines on the paper's suites and write a report.

With no arguments it runs the shipped ego and social policies and the greedy, DWA and CADRL
baselines on the paper-sized suites (mapless, crowd, combined) in the 2D simulator, with one
worker per CPU core, and writes ``runs/eval-<date>-<time>/report.md``.

Robustness: ``--perturb odom_drift`` runs everything under one perturbation
(``ssw.envs.perturb`` presets or ``key=value`` settings, plus ``ped_speed=FACTOR``);
``--perturb 'none;odom_drift;real'`` (or ``--perturb`` repeated) runs every episode under each
and reports them side by side; ``--perturb-sweep`` does that for every preset.
"""

from __future__ import annotations

import argparse
import os
import shlex

from ssw.envs.perturb import PERTURBATIONS
from ssw.eval.suites import DEFAULT_METHODS, DEFAULT_SUITES, SUITES, parse_list


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--suite",
        "--suites",
        dest="suites",
        action="append",
        metavar="NAME[,NAME]",
        help=f"suites to run (default: {','.join(DEFAULT_SUITES)}; all: {', '.join(SUITES)})",
    )
    p.add_argument(
        "--methods",
        "--method",
        dest="methods",
        action="append",
        metavar="NAME[,NAME]",
        help=f"policy names or DDPG checkpoint paths (default: {','.join(DEFAULT_METHODS)})",
    )
    p.add_argument(
        "--backend",
        default="2d",
        metavar="2d|bullet",
        help="simulator: 2d (default), bullet, or 2d,bullet for both on the same scenes",
    )
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        metavar="N",
        help="scenes per group (default: the suite's)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="K",
        help="local worker processes (default: the number of CPU cores; 1: serial)",
    )
    p.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help="spread episodes over a Ray cluster: 'local' starts one with K CPUs, "
        "'auto' or 'ray://host:10001' joins one (needs the ssw[ray] extra)",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="run directory (default: runs/eval-<date>-<time>)",
    )
    p.add_argument(
        "--perturb",
        action="append",
        metavar="SPEC[;SPEC]",
        help="run under perturbations (ssw.envs.perturb): each SPEC is a preset "
        f"({', '.join(PERTURBATIONS)}) or key=value[,key=lo:hi] items (presets and keys "
        "combine left to right; ped_speed=FACTOR scales the pedestrians' speeds); several "
        "SPECs (';' or repeated --perturb) are evaluated side by side; --list shows the presets",
    )
    p.add_argument(
        "--perturb-sweep",
        action="store_true",
        help="evaluate under every perturbation preset ('none' first), then any --perturb SPECs",
    )
    p.add_argument(
        "--trajectories",
        type=int,
        default=None,
        metavar="N",
        help="episodes per group kept for trajectory plots",
    )
    p.add_argument(
        "--videos",
        type=int,
        default=0,
        metavar="N",
        help="episode videos per suite and method (default 0)",
    )
    p.add_argument(
        "--video-format",
        default="gif",
        choices=("gif", "mp4"),
        help="gif (default) or mp4 (needs ffmpeg)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--list",
        action="store_true",
        help="list the suites, methods and perturbation presets, then exit",
    )


def run(args: argparse.Namespace) -> int:
    from ssw.eval.conditions import parse_conditions
    from ssw.eval.pipeline import EvalConfig, check_method_name, evaluate
    from ssw.eval.suites import get_suite

    if args.list:
        _print_lists()
        return 0
    suites = tuple(parse_list(args.suites)) or DEFAULT_SUITES
    for s in suites:
        get_suite(s)  # unknown name -> ValueError with the valid ones
    methods = tuple(parse_list(args.methods)) or DEFAULT_METHODS
    for m in methods:
        check_method_name(m)
    backends = tuple(parse_list(args.backend)) or ("2d",)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    cfg = EvalConfig(
        suites=suites,
        methods=methods,
        backends=backends,
        episodes=args.episodes,
        workers=workers,
        ray=args.ray,
        perturbations=parse_conditions(args.perturb, sweep=args.perturb_sweep),
        trajectories=args.trajectories,
        videos=args.videos,
        video_format=args.video_format,
        figures=not args.no_figures,
    )
    command = _canonical_command(cfg, args)
    result = evaluate(cfg, args.out, progress=not args.no_progress, command=command)
    # Skipped methods were logged as warnings before the run; the report repeats them.
    print(
        f"{len(result.results)} episodes in {result.wall_s:.0f} s -> {result.out_dir / 'report.md'}"
    )
    _print_overview(result.rows)
    return 0


def _print_lists() -> None:
    import ssw.policies as pol

    # Which registry entries load a shipped checkpoint (None: a baseline without one).
    ckpt_of = {k: v[2] for k, v in getattr(pol, "_REGISTRY", {}).items()}
    print("suites:")
    for name, s in SUITES.items():
        mark = "*" if name in DEFAULT_SUITES else " "
        print(f" {mark} {name:<15} {s.episodes:>4} scenes  {s.description}")
    print("methods (or a DDPG checkpoint path):")
    for name in pol.POLICY_NAMES:
        mark = "*" if name in DEFAULT_METHODS else " "
        note = ""
        if ckpt_of.get(name):
            ck = pol.shipped_checkpoint(name)
            note = f"  (checkpoint {'present' if ck.exists() else 'missing'}: {ck})"
        print(f" {mark} {name}{note}")
    print("* = run by default")
    print("perturbation presets (--perturb NAME; --perturb-sweep runs them all):")
    for name, cfg in PERTURBATIONS.items():
        print(f"   {name:<15} {cfg.label()}")


def _canonical_command(cfg, args: argparse.Namespace) -> str:
    """The command line that reproduces this run (every choice spelled out)."""
    parts = ["ssw", "eval", "--suite", ",".join(cfg.suites), "--methods", ",".join(cfg.methods)]
    parts += ["--backend", ",".join(cfg.backends), "--workers", str(cfg.workers)]
    if cfg.episodes is not None:
        parts += ["--episodes", str(cfg.episodes)]
    if cfg.ray:
        parts += ["--ray", cfg.ray]
    conds = list(cfg.perturbations)
    if args.perturb_sweep:
        parts.append("--perturb-sweep")
        conds = conds[len(PERTURBATIONS) :]
    if conds and [c.name for c in conds] != ["none"]:
        parts += ["--perturb", ";".join(c.name for c in conds)]
    if cfg.videos:
        parts += ["--videos", str(cfg.videos), "--video-format", cfg.video_format]
    return " ".join(shlex.quote(p) for p in parts)


def _print_overview(rows) -> None:
    from ssw.eval.report import ALL, format_cell, perturbations_of

    multi = {r.suite for r in rows if r.group == ALL}
    perts = perturbations_of(rows)
    width = max(len(p) for p in perts) if len(perts) > 1 else -1
    for r in rows:
        if r.suite in multi and r.group != ALL:
            continue
        e = r.estimates
        pert = f"{r.perturbation:<{width}} " if width > 0 else ""
        print(
            f"  {r.suite:<14} {r.method:<10} {r.backend:<6} {pert}n={r.n_episodes:<4} "
            f"success {format_cell('success_rate', e['success_rate']):<16} "
            f"time {format_cell('arriving_time_s', e['arriving_time_s']):<24} "
            f"(straight {e['straight_time_s'].value:3.1f} s) "
            f"ego {e['ego_score'].value:5.1f}  social {e['social_score'].value:5.1f}"
        )
