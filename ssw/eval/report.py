"""Summaries of evaluated episodes: rows per (suite, group, method, backend, perturbation), CSV
and Markdown.

The Markdown report has, per suite, a table shaped like the paper's Table 1 (success rate,
arriving time, ego score, social score), a table of the further metrics, grouped bar figures
like Figs. 6-8 and trajectory figures like Fig. 10. A run under several perturbations
(``ssw eval --perturb A;B``) shows those per-suite sections for the first perturbation (the
reference) and adds a robustness section: per suite and backend, every method under every
perturbation side by side (success, arriving time, ego and social score, collisions), pooled
over the suite's groups; the CSV has every row of every perturbation. Every cell is produced by
:func:`format_cell` from the same :class:`ssw.metrics.Estimate` that the CSV holds, so the
report can be checked against the records (``records.jsonl``) exactly.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ssw.eval.records import EpisodeResult
from ssw.metrics import SUMMARY_METRICS, Estimate, summarize
from ssw.scene import atomic_write_text

#: The group name of the row that pools all groups of a suite.
ALL = "all"
#: Table 1 columns (the paper's metrics) and the further metrics.
MAIN_METRICS = ("success_rate", "arriving_time_s", "ego_score", "social_score")
MORE_METRICS = (
    "collision_rate",
    "timeout_rate",
    "path_length_m",
    "min_ped_clearance_m",
    "still_time_s",
    "intrusion_045",
    "intrusion_120",
)
HEADERS = {
    "success_rate": "Success Rate",
    "arriving_time_s": "Arriving Time",
    "ego_score": "Ego Score",
    "social_score": "Social Score",
    "collision_rate": "Collision",
    "timeout_rate": "Timeout",
    "path_length_m": "Path Length",
    "min_ped_clearance_m": "Min. Ped. Clearance",
    "still_time_s": "Standing Still",
    "intrusion_045": "Steps within 0.45 m",
    "intrusion_120": "Steps within 1.2 m",
}


@dataclass(frozen=True)
class SummaryRow:
    suite: str
    group: str  # a group name, or ALL
    scenario: str
    size: int
    method: str
    backend: str
    n_episodes: int
    estimates: dict[str, Estimate] = field(default_factory=dict)
    perturbation: str = "none"  # the evaluation condition's name (ssw.eval.conditions)


def summary_rows(results: Sequence[EpisodeResult], seed: int = 0) -> list[SummaryRow]:
    """One row per (suite, group, method, backend, perturbation) in order of first appearance,
    plus an ``all`` row per (suite, method, backend, perturbation) for suites with more than one
    group."""
    cells: dict[tuple[str, str, str, str, str], list[EpisodeResult]] = {}
    pooled: dict[tuple[str, str, str, str], list[EpisodeResult]] = {}
    groups_of: dict[str, list[str]] = {}
    for r in results:
        p = r.perturbation
        cells.setdefault((r.suite, r.group, r.method, r.backend, p), []).append(r)
        pooled.setdefault((r.suite, r.method, r.backend, p), []).append(r)
        g = groups_of.setdefault(r.suite, [])
        if r.group not in g:
            g.append(r.group)
    rows: list[SummaryRow] = []
    for suite in groups_of:
        for (su, group, method, backend, p), rs in cells.items():
            if su != suite:
                continue
            ex = rs[0].extra
            rows.append(
                SummaryRow(
                    suite,
                    group,
                    str(ex.get("scenario", "")),
                    int(ex.get("size", 0)),
                    method,
                    backend,
                    len(rs),
                    summarize([r.metrics for r in rs], seed),
                    p,
                )
            )
        if len(groups_of[suite]) > 1:
            for (su, method, backend, p), rs in pooled.items():
                if su == suite:
                    rows.append(
                        SummaryRow(
                            suite,
                            ALL,
                            "",
                            0,
                            method,
                            backend,
                            len(rs),
                            summarize([r.metrics for r in rs], seed),
                            p,
                        )
                    )
    return rows


def perturbations_of(rows: Iterable[SummaryRow]) -> list[str]:
    """The perturbation names in order of first appearance (the first is the reference)."""
    return list(dict.fromkeys(r.perturbation for r in rows))


# --------------------------------------------------------------------------- CSV


def _num(x: float) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else repr(float(x))


def csv_columns() -> list[str]:
    cols = ["suite", "group", "scenario", "size", "method", "backend", "perturbation"]
    cols.append("n_episodes")
    for name, (kind, _) in SUMMARY_METRICS.items():
        cols += [name, f"{name}_lo", f"{name}_hi", f"{name}_n"]
        if kind == "mean":
            cols.append(f"{name}_std")
    return cols


def summary_csv(rows: Iterable[SummaryRow]) -> str:
    """CSV text: rates as fractions, means in their units, NaN as an empty cell."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(csv_columns())
    for r in rows:
        line: list[Any] = [r.suite, r.group, r.scenario, r.size, r.method, r.backend]
        line += [r.perturbation, r.n_episodes]
        for name, (kind, _) in SUMMARY_METRICS.items():
            e = r.estimates[name]
            line += [_num(e.value), _num(e.lo), _num(e.hi), e.n]
            if kind == "mean":
                line.append(_num(e.std))
        w.writerow(line)
    return buf.getvalue()


def write_summary_csv(path: str | os.PathLike[str], rows: Iterable[SummaryRow]) -> None:
    atomic_write_text(path, summary_csv(rows))


# --------------------------------------------------------------------------- Markdown


def format_cell(metric: str, e: Estimate) -> str:
    """One table cell: rates in % with the Wilson interval; arriving time as mean ± std (as the
    paper) with the bootstrap interval; other means with their interval; '–' when undefined."""
    if e.n == 0 or math.isnan(e.value):
        return "–"
    kind = SUMMARY_METRICS[metric][0]
    if kind == "rate":
        return f"{100 * e.value:.0f} % [{100 * e.lo:.0f}, {100 * e.hi:.0f}]"
    if metric in ("intrusion_045", "intrusion_120"):
        return f"{100 * e.value:.1f} % [{100 * e.lo:.1f}, {100 * e.hi:.1f}]"
    if metric == "arriving_time_s":
        return f"{e.value:.1f} ± {e.std:.1f} s [{e.lo:.1f}, {e.hi:.1f}]"
    if metric in ("ego_score", "social_score"):
        return f"{e.value:.1f} [{e.lo:.1f}, {e.hi:.1f}]"
    unit = {"path_length_m": " m", "min_ped_clearance_m": " m", "still_time_s": " s"}.get(
        metric, ""
    )
    return f"{e.value:.2f}{unit} [{e.lo:.2f}, {e.hi:.2f}]"


def markdown_table(
    rows: Sequence[SummaryRow], metrics: Sequence[str], first: str = "Method"
) -> str:
    """A Markdown table, one line per row, first column the method (and group when mixed)."""
    groups = {r.group for r in rows}
    head = [first] + (["Group"] if len(groups) > 1 else []) + ["N"] + [HEADERS[m] for m in metrics]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r.method] + ([r.group] if len(groups) > 1 else []) + [str(r.n_episodes)]
        cells += [format_cell(m, r.estimates[m]) for m in metrics]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


@dataclass
class ReportInfo:
    """What the report says about the run besides the numbers."""

    title: str = "ssw evaluation"
    command: str = ""
    lines: list[str] = field(default_factory=list)  # run facts: "backend: 2d", ...
    warnings: list[str] = field(default_factory=list)  # skipped methods etc.
    suite_descriptions: dict[str, str] = field(default_factory=dict)
    figures: dict[str, list[tuple[str, str]]] = field(
        default_factory=dict
    )  # suite -> (caption, rel path)
    perturbations: dict[str, str] = field(default_factory=dict)  # name -> what it sets
    robustness_figures: dict[str, list[tuple[str, str]]] = field(
        default_factory=dict
    )  # suite -> (caption, rel path)


DEFINITIONS = """\
## Definitions

- **Success Rate**: episodes that reached the goal (within the scene's goal tolerance, 0.3 m)
  before colliding or timing out. Rates are in % with a 95 % Wilson score interval.
- **Arriving Time**: simulated time to the goal, over successful episodes only: mean ± standard
  deviation (as the paper's Table 1), then the 95 % bootstrap interval of the mean.
- **Ego Score** = (1 − k/N)·100, k = steps with an ego-safety violation (a collision, or an
  obstacle or pedestrian surface closer than r_i + 0.4 m to the robot centre), N = the steps of
  the episode. **Social Score** = (1 − m/N)·100, m = steps with at least one social-safety zone
  intersection (paper Sec. III; DESIGN.md §3). Both are averaged over all episodes.
- **Collision / Timeout**: fraction of episodes ending that way.
- **Path Length**: distance the robot travelled, over successful episodes.
- **Min. Ped. Clearance**: per episode, the smallest surface-to-surface distance between the
  robot's footprint circle and a pedestrian's bounding circle; averaged over episodes that have
  pedestrians (negative: overlap).
- **Standing Still**: per episode, the time [s] the robot's achieved speed was below 0.05 m/s
  (the "freezing robot").
- **Steps within 0.45 m / 1.2 m**: per episode, the fraction of steps at which some pedestrian's
  bounding circle is within 0.45 m (intimate) or 1.2 m (personal distance) of the robot's
  footprint circle, then averaged.
- Means carry a 95 % percentile-bootstrap interval (2000 resamples, seeded: the same records
  always give the same report). Brackets are the 95 % intervals.
"""


#: Columns of the robustness tables (a method under each perturbation, side by side).
ROBUSTNESS_METRICS = (
    "success_rate",
    "arriving_time_s",
    "ego_score",
    "social_score",
    "collision_rate",
)


def robustness_table(rows: Sequence[SummaryRow], perturbations: Sequence[str]) -> str:
    """Method | Perturbation | N | the ROBUSTNESS_METRICS: one line per (method, perturbation),
    methods in order of appearance, each method's perturbations in ``perturbations`` order."""
    head = ["Method", "Perturbation", "N"] + [HEADERS[m] for m in ROBUSTNESS_METRICS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    by = {(r.method, r.perturbation): r for r in rows}
    for method in dict.fromkeys(r.method for r in rows):
        for p in perturbations:
            r = by.get((method, p))
            if r is None:
                continue
            cells = [method, p, str(r.n_episodes)]
            cells += [format_cell(m, r.estimates[m]) for m in ROBUSTNESS_METRICS]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _scope_rows(rows: Sequence[SummaryRow]) -> tuple[str, list[SummaryRow]]:
    """('all groups', the pooled rows) for a suite with several groups, else (group, rows)."""
    groups = list(dict.fromkeys(r.group for r in rows))
    if ALL in groups:
        return "all groups", [r for r in rows if r.group == ALL]
    return groups[0], [r for r in rows if r.group == groups[0]]


def markdown_report(rows: Sequence[SummaryRow], info: ReportInfo) -> str:
    out = [f"# {info.title}", ""]
    if info.command:
        out += [f"Command: `{info.command}`", ""]
    out += [f"- {line}" for line in info.lines]
    if info.lines:
        out.append("")
    if info.warnings:
        out += ["**Warnings**", ""] + [f"- {w}" for w in info.warnings] + [""]
    perts = perturbations_of(rows)
    ref = perts[0] if perts else "none"
    multi = len(perts) > 1
    suites = list(dict.fromkeys(r.suite for r in rows))
    if multi:
        out += robustness_section(rows, perts, info, suites)
    for suite in suites:
        srows = [r for r in rows if r.suite == suite and r.perturbation == ref]
        backends = list(dict.fromkeys(r.backend for r in srows))
        out += [f"## Suite `{suite}`", ""]
        if suite in info.suite_descriptions:
            out += [info.suite_descriptions[suite], ""]
        for backend in backends:
            brows = [r for r in srows if r.backend == backend]
            groups = list(dict.fromkeys(r.group for r in brows))
            scope, overall = _scope_rows(brows)
            tag = f" ({backend} backend, perturbation {ref})" if multi else f" ({backend} backend)"
            out += [
                f"### Main metrics, {scope}{tag}",
                "",
                markdown_table(overall, MAIN_METRICS),
                "",
            ]
            out += [
                f"### Further metrics, {scope}{tag}",
                "",
                markdown_table(overall, MORE_METRICS),
                "",
            ]
            if ALL in groups:
                per = [r for r in brows if r.group != ALL]
                out += [f"### Per group{tag}", "", markdown_table(per, MAIN_METRICS), ""]
                out += [
                    f"### Per group, further metrics{tag}",
                    "",
                    markdown_table(per, MORE_METRICS),
                    "",
                ]
        for caption, rel in info.figures.get(suite, []):
            out += [f"![{caption}]({rel})", "", f"*{caption}*", ""]
    out.append(DEFINITIONS)
    return "\n".join(out)


def robustness_section(
    rows: Sequence[SummaryRow], perts: Sequence[str], info: ReportInfo, suites: Sequence[str]
) -> list[str]:
    """The report's robustness section (runs under several perturbations)."""
    out = ["## Robustness", ""]
    out += [
        "Every method on the same scenes under each perturbation (ssw.envs.perturb presets and "
        "key=value settings, ssw.eval.conditions); the first is the reference of the per-suite "
        "sections below. Pooled over each suite's groups; brackets are 95 % intervals.",
        "",
    ]
    for p in perts:
        out.append(f"- `{p}`: {info.perturbations.get(p, p)}")
    out.append("")
    for suite in suites:
        srows = [r for r in rows if r.suite == suite]
        for backend in dict.fromkeys(r.backend for r in srows):
            scope, pooled = _scope_rows([r for r in srows if r.backend == backend])
            out += [
                f"### Robustness, suite `{suite}`, {scope} ({backend} backend)",
                "",
                robustness_table(pooled, perts),
                "",
            ]
        for caption, rel in info.robustness_figures.get(suite, []):
            out += [f"![{caption}]({rel})", "", f"*{caption}*", ""]
    return out


def write_report(
    path: str | os.PathLike[str], rows: Sequence[SummaryRow], info: ReportInfo
) -> None:
    atomic_write_text(path, markdown_report(rows, info))


def parse_markdown_tables(text: str) -> list[list[list[str]]]:
    """Every Markdown table in ``text`` as rows of cells (header first, separator dropped)."""
    tables: list[list[list[str]]] = []
    cur: list[list[str]] = []
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= {"-", ":"} for c in cells):
                cur.append(cells)
        elif cur:
            tables.append(cur)
            cur = []
    if cur:
        tables.append(cur)
    return tables


def estimates_by(rows: Iterable[SummaryRow], metric: str) -> Mapping[tuple[str, str], Estimate]:
    """{(group, method): Estimate} of ``metric`` (for the bar figures)."""
    return {(r.group, r.method): r.estimates[metric] for r in rows}


def relpath(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path, start)).as_posix()
