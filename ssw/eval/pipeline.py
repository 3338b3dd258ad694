"""``evaluate``: suites x methods x backends x perturbations -> a run directory with records,
summary, report.

Run directory::

    config.json      the resolved EvalConfig, the methods run and skipped, the ssw version
    records.jsonl    one line per episode (ssw.eval.records.EpisodeResult), in task order
    summary.csv      one row per (suite, group, method, backend) and pooled "all" rows
    report.md        tables like the paper's Table 1, figures like Figs. 6-8 and 10
    figures/*.png    grouped bars per suite, trajectory panels per suite and method
    videos/*.gif     optional episode videos (``videos > 0``)

Every file is written atomically. A method whose shipped checkpoint is missing (or whose
module is not in this checkout) is skipped with a warning, which the report repeats.

Perturbations (``EvalConfig.perturbations``, ``ssw.eval.conditions``): every episode runs once
under each condition, on the same scenes; the report puts them side by side (robustness
section and figure). Trajectories and videos are kept for the first condition only (the
reference), so the records of a sweep stay small.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ssw.eval.conditions import NONE, Condition, check_unique
from ssw.eval.records import EpisodeResult, write_results
from ssw.eval.report import (
    ALL,
    ReportInfo,
    SummaryRow,
    estimates_by,
    perturbations_of,
    relpath,
    summary_rows,
    write_report,
    write_summary_csv,
)
from ssw.eval.runner import BACKENDS, EpisodeTask, _policy_prototype
from ssw.eval.suites import (
    DEFAULT_METHODS,
    DEFAULT_SUITES,
    Suite,
    episode_specs,
    get_suite,
    resize,
)
from ssw.scene import atomic_write_text

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EvalConfig:
    """What ``ssw eval`` runs."""

    suites: tuple[str, ...] = DEFAULT_SUITES
    """Suite names (ssw.eval.suites.SUITES)."""
    methods: tuple[str, ...] = DEFAULT_METHODS
    """Policy names (ssw.policies.POLICY_NAMES) or DDPG checkpoint paths."""
    backends: tuple[str, ...] = ("2d",)
    """"2d" and/or "bullet": the same scenes in each."""
    episodes: int | None = None
    """Scenes per group (None: the suite's own number)."""
    workers: int = 1
    """Local worker processes (1: in this process); with ``ray``, the local cluster's CPUs."""
    ray: str | None = None
    """Ray address ("local" starts one; "auto", "ray://host:port" join one); None: no Ray."""
    perturbations: tuple[Condition, ...] = (NONE,)
    """Conditions to run every episode under (ssw.eval.conditions; the first is the reference)."""
    trajectories: int | None = None
    """Episodes per group whose trajectory is kept for figures (None: 4 / number of groups, >= 1)."""
    videos: int = 0
    """Episode videos per suite and method (the first kept trajectories)."""
    video_format: str = "gif"
    """"gif" (always available) or "mp4" (needs ffmpeg)."""
    figures: bool = True
    """Draw the figures."""
    bootstrap_seed: int = 0
    """Seed of the bootstrap intervals."""


@dataclass
class EvalRun:
    """What ``evaluate`` produced."""

    out_dir: Path
    results: list[EpisodeResult]
    rows: list[SummaryRow]
    methods: list[str]
    skipped: dict[str, str] = field(default_factory=dict)  # method -> reason
    warnings: list[str] = field(default_factory=list)
    wall_s: float = 0.0


# --------------------------------------------------------------------------- methods


def check_method_name(name: str) -> None:
    """ValueError (one line, with the valid names) unless ``name`` is a policy or a path."""
    from ssw.policies import POLICY_NAMES

    p = Path(name)
    if name in POLICY_NAMES or p.suffix in (".pt", ".pth") or p.exists():
        return
    raise ValueError(
        f"unknown method {name!r}; valid: {', '.join(POLICY_NAMES)} (or a checkpoint path)"
    )


def _short(p: Path) -> str:
    """``p`` relative to the working directory when it lies below it (reports travel)."""
    try:
        return Path(p).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(p)


def load_methods(names: tuple[str, ...]) -> tuple[list[str], dict[str, str]]:
    """Load each method once here (fail fast); skip shipped policies that are not available.

    Returns (methods to run, {skipped method: reason}). A missing checkpoint given by path, or
    any other load error, raises.
    """
    from ssw.policies import POLICY_NAMES, shipped_checkpoint

    for n in names:
        check_method_name(n)
    run: list[str] = []
    skipped: dict[str, str] = {}
    for n in dict.fromkeys(names):
        if n in POLICY_NAMES:
            ckpt = shipped_checkpoint(n)
            try:
                _policy_prototype(n)
            except ModuleNotFoundError as e:
                if (e.name or "").startswith("ssw."):
                    skipped[n] = f"module {e.name} is not in this checkout"
                    continue
                raise
            except (OSError, ValueError, RuntimeError) as e:
                if not ckpt.exists():
                    skipped[n] = f"shipped checkpoint {_short(ckpt)} is missing"
                    continue
                raise ValueError(f"method {n!r}: {str(e).splitlines()[0]}") from e
        else:
            _policy_prototype(n)
        run.append(n)
    return run, skipped


def check_backend(backend: str) -> None:
    """ValueError (one line) for an unknown backend or one that cannot be imported here."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if backend == "bullet":
        import importlib

        try:
            importlib.import_module("ssw.bullet")
        except ImportError as e:
            raise ValueError(f"backend 'bullet' is not available: {e}") from None


# --------------------------------------------------------------------------- tasks


def _keep_count(suite: Suite, cfg: EvalConfig) -> int:
    if cfg.trajectories is not None:
        return max(0, cfg.trajectories)
    return max(1, 4 // max(1, len(suite.groups)))


def build_tasks(
    suites: list[Suite], methods: list[str], cfg: EvalConfig
) -> tuple[list[EpisodeTask], list[str]]:
    """Tasks in canonical order (suite, group, index, method, backend, perturbation) and notes
    on methods that do not apply to a suite (CADRL outside the crowd suites)."""
    tasks: list[EpisodeTask] = []
    notes: list[str] = []
    for suite in suites:
        groups = {g.name: g for g in suite.groups}
        ms = [m for m in methods if suite.applies_to(m)]
        for m in methods:
            if m not in ms:
                notes.append(
                    f"{m} is not run on suite {suite.name} (crowd suites only, as in the paper)"
                )
        keep_n = _keep_count(suite, cfg)
        for spec in episode_specs(suite):
            g = groups[spec.group]
            for m in ms:
                for b in cfg.backends:
                    for k, cond in enumerate(cfg.perturbations):
                        keep = "path"
                        if spec.index < keep_n and k == 0:
                            keep = "trajectory"
                            rank = list(groups).index(g.name) * keep_n + spec.index
                            if rank < cfg.videos:
                                keep = "video"
                        tasks.append(EpisodeTask(spec, m, b, cond, keep, g.scenario, g.size))
    return tasks, notes


# --------------------------------------------------------------------------- figures


def _display(method: str) -> str:
    return Path(method).stem if method.endswith((".pt", ".pth")) else method


def draw_figures(
    out_dir: Path, results: list[EpisodeResult], rows: list[SummaryRow], cfg: EvalConfig
) -> dict[str, list[tuple[str, str]]]:
    """Bars per suite (and backend), trajectory panels per suite and method, for the reference
    perturbation; optional videos.

    Returns {suite: [(caption, path relative to out_dir)]} for the report.
    """
    from ssw.render import episode_video, grouped_bar_figure, save_figure, trajectory_figure

    figs: dict[str, list[tuple[str, str]]] = {}
    fig_dir = out_dir / "figures"
    ref = (perturbations_of(rows) or ["none"])[0]
    rows = [r for r in rows if r.perturbation == ref]
    for suite in dict.fromkeys(r.suite for r in rows):
        for backend in dict.fromkeys(r.backend for r in rows if r.suite == suite):
            srows = [r for r in rows if r.suite == suite and r.backend == backend]
            groups = list(dict.fromkeys(r.group for r in srows if r.group != ALL))
            if any(r.group == ALL for r in srows):
                groups.append(ALL)
            methods = list(dict.fromkeys(r.method for r in srows))
            labels = [_display(m) for m in methods]

            def vals(metric: str, srows: list[SummaryRow] = srows) -> dict:
                return {(g, _display(m)): e for (g, m), e in estimates_by(srows, metric).items()}

            tag = suite if len(cfg.backends) == 1 else f"{suite}_{backend}"
            main = grouped_bar_figure(
                groups,
                labels,
                [
                    ("success rate [%]", vals("success_rate"), 100.0, (0, 105)),
                    ("arriving time [s]", vals("arriving_time_s"), 1.0, None),
                    ("ego score", vals("ego_score"), 1.0, (0, 105)),
                    ("social score", vals("social_score"), 1.0, (0, 105)),
                ],
                title=f"{suite} ({backend})",
            )
            p = save_figure(main, fig_dir / f"{tag}_bars.png")
            figs.setdefault(suite, []).append(
                (
                    f"{suite} ({backend}): success rate, arriving time, ego and social score per group, 95 % intervals",
                    relpath(p, out_dir),
                )
            )
            safety = grouped_bar_figure(
                groups,
                labels,
                [
                    ("collision rate [%]", vals("collision_rate"), 100.0, (0, 105)),
                    ("min. ped. clearance [m]", vals("min_ped_clearance_m"), 1.0, None),
                    ("standing still [s]", vals("still_time_s"), 1.0, None),
                    ("steps within 0.45 m [%]", vals("intrusion_045"), 100.0, None),
                ],
                title=f"{suite} ({backend}): safety",
            )
            p = save_figure(safety, fig_dir / f"{tag}_safety.png")
            figs[suite].append(
                (
                    f"{suite} ({backend}): collisions, clearance, freezing, intrusions",
                    relpath(p, out_dir),
                )
            )
    kept = [r for r in results if r.trajectory is not None and r.perturbation == ref]
    for key in dict.fromkeys((r.suite, r.method, r.backend) for r in kept):
        suite, method, backend = key
        rs = [r for r in kept if (r.suite, r.method, r.backend) == key]
        panels = [(r.trajectory, r.scene, f"{r.group} #{r.index}: {r.metrics.outcome}") for r in rs]
        ncols = 3 if len(rs) == 12 else 4
        fig = trajectory_figure(
            panels, ncols=ncols, title=f"{suite}: {_display(method)} ({backend})"
        )
        tag = f"{suite}_{_display(method)}" + ("" if len(cfg.backends) == 1 else f"_{backend}")
        p = save_figure(fig, fig_dir / f"traj_{tag}.png")
        figs.setdefault(suite, []).append(
            (
                f"{suite}: trajectories of {_display(method)} ({backend}); pedestrians blue, robot orange, goal red star",
                relpath(p, out_dir),
            )
        )
        for r in rs:
            if r.extra.get("keep") == "video":
                name = (
                    f"{suite}_{r.group}_{r.index}_{_display(method)}_{backend}.{cfg.video_format}"
                )
                episode_video(
                    r.trajectory,
                    r.scene,
                    out_dir / "videos" / name,
                    title=f"{_display(method)} {r.group} #{r.index}",
                )
    return figs


def draw_robustness_figures(
    out_dir: Path, rows: list[SummaryRow], cfg: EvalConfig
) -> dict[str, list[tuple[str, str]]]:
    """Per suite (and backend): grouped bars, one group per perturbation, one bar per method
    (success rate, ego score, social score, collision rate), pooled over the suite's groups."""
    from ssw.render import grouped_bar_figure, save_figure

    figs: dict[str, list[tuple[str, str]]] = {}
    perts = perturbations_of(rows)
    for suite in dict.fromkeys(r.suite for r in rows):
        srows = [r for r in rows if r.suite == suite]
        pooled_group = ALL if any(r.group == ALL for r in srows) else srows[0].group
        for backend in dict.fromkeys(r.backend for r in srows):
            brows = [r for r in srows if r.backend == backend and r.group == pooled_group]
            methods = list(dict.fromkeys(r.method for r in brows))

            def vals(metric: str, brows: list[SummaryRow] = brows) -> dict:
                return {(r.perturbation, _display(r.method)): r.estimates[metric] for r in brows}

            fig = grouped_bar_figure(
                perts,
                [_display(m) for m in methods],
                [
                    ("success rate [%]", vals("success_rate"), 100.0, (0, 105)),
                    ("ego score", vals("ego_score"), 1.0, (0, 105)),
                    ("social score", vals("social_score"), 1.0, (0, 105)),
                    ("collision rate [%]", vals("collision_rate"), 100.0, (0, 105)),
                ],
                title=f"{suite} ({backend}): robustness",
            )
            tag = suite if len(cfg.backends) == 1 else f"{suite}_{backend}"
            p = save_figure(fig, out_dir / "figures" / f"{tag}_robustness.png")
            figs.setdefault(suite, []).append(
                (
                    f"{suite} ({backend}): success rate, ego and social score, collisions per "
                    "perturbation and method, 95 % intervals",
                    relpath(p, out_dir),
                )
            )
    return figs


# --------------------------------------------------------------------------- main entry


def default_out_dir() -> Path:
    return Path("runs") / time.strftime("eval-%Y%m%d-%H%M%S")


def evaluate(
    cfg: EvalConfig = EvalConfig(),
    out_dir: str | os.PathLike[str] | None = None,
    progress: bool = True,
    command: str = "",
) -> EvalRun:
    """Run ``cfg`` and write the run directory (see module doc). Returns what was written."""
    t0 = time.perf_counter()
    for b in cfg.backends:
        check_backend(b)
    if cfg.video_format not in ("gif", "mp4"):
        raise ValueError(f"video format must be gif or mp4, got {cfg.video_format!r}")
    suites = [get_suite(s) for s in cfg.suites]
    if cfg.episodes is not None:
        suites = [resize(s, cfg.episodes) for s in suites]
    if not suites:
        raise ValueError("no suite to run")
    if not cfg.perturbations:
        raise ValueError("no perturbation condition to run (use (NONE,) for none)")
    check_unique(cfg.perturbations)
    out = Path(out_dir) if out_dir is not None else default_out_dir()
    methods, skipped = load_methods(tuple(cfg.methods))
    warnings = [f"skipped method {m}: {why}" for m, why in skipped.items()]
    for w in warnings:
        log.warning(w)
    if not methods:
        raise ValueError("no method left to run: " + "; ".join(warnings))
    tasks, notes = build_tasks(suites, methods, cfg)
    if not tasks:
        raise ValueError("no episode to run (every method is excluded from every suite)")
    out.mkdir(parents=True, exist_ok=True)
    _write_config(out, cfg, methods, skipped, command)

    from ssw.eval.parallel import run_tasks

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(tasks), desc="ssw eval", unit="ep", dynamic_ncols=True, mininterval=1.0
        )
    try:
        results = run_tasks(tasks, cfg.workers, cfg.ray, bar.update if bar else None)
    finally:
        if bar is not None:
            bar.close()
    write_results(out / "records.jsonl", results)
    rows = summary_rows(results, cfg.bootstrap_seed)
    write_summary_csv(out / "summary.csv", rows)
    figs = draw_figures(out, results, rows, cfg) if cfg.figures else {}
    multi = len(cfg.perturbations) > 1
    rob_figs = draw_robustness_figures(out, rows, cfg) if cfg.figures and multi else {}
    wall = time.perf_counter() - t0
    splits = sorted({g.split for s in suites for g in s.groups})
    info = ReportInfo(
        command=command,
        lines=[
            f"backend(s): {', '.join(cfg.backends)}; episodes: {len(results)}; "
            f"methods: {', '.join(_display(m) for m in methods)}",
            ("perturbations: " if multi else "perturbation: ")
            + "; ".join(c.describe() for c in cfg.perturbations),
            f"scene seeds: {' and '.join(splits)} split (ssw.seeding.split_seed(split, i)); "
            "records: records.jsonl; summary: summary.csv",
            f"wall time: {wall:.0f} s with {cfg.workers} worker(s)"
            + (f" on Ray ({cfg.ray})" if cfg.ray else ""),
        ],
        warnings=warnings + notes,
        suite_descriptions={s.name: s.description for s in suites},
        figures=figs,
        perturbations={c.name: c.describe() for c in cfg.perturbations},
        robustness_figures=rob_figs,
    )
    write_report(out / "report.md", rows, info)
    return EvalRun(out, results, rows, methods, skipped, warnings + notes, wall)


def _write_config(
    out: Path, cfg: EvalConfig, methods: list[str], skipped: dict[str, str], command: str
) -> None:
    import ssw

    d: dict[str, Any] = asdict(cfg)
    d["perturbations"] = [c.to_dict() for c in cfg.perturbations]
    doc = {
        "config": d,
        "methods_run": methods,
        "methods_skipped": skipped,
        "command": command,
        "ssw_version": getattr(ssw, "__version__", "unknown"),
    }
    atomic_write_text(out / "config.json", json.dumps(doc, indent=1) + "\n")
