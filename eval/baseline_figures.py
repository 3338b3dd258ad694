"""The baselines' figures (issue 5): success, arriving time, ego and social score per baseline.

Rows (2D sim, test-split seeds, 200 episodes each): mapless (greedy, DWA, straight), crowds of
4 / 8 / 12 (greedy, DWA, CADRL, straight; each size pools the four scenarios x 50), combined
(greedy, DWA, straight). Runs the ``-large`` suites through the eval harness (``ssw.eval``)
into ``eval/reports/baselines/`` (records, summary, report, figures) and prints one markdown
table per metric group, with 95 % intervals, that it also writes to ``baselines.md`` there.

    python eval/baseline_figures.py --workers 2
    python eval/baseline_figures.py --episodes 10      # a quick look (10 per group)
    python eval/baseline_figures.py --from eval/reports/baselines/records.jsonl  # re-tabulate
    python eval/baseline_figures.py --methods cadrl --suites crowd-large --out runs/cadrl-only
    python eval/baseline_figures.py --from runs/a/records.jsonl runs/b/records.jsonl  # merge
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from ssw.eval.records import EpisodeResult, read_results
from ssw.metrics import summarize
from ssw.scene import atomic_write_text

SUITES = ("mapless-large", "crowd-large", "combined-large")
METHODS = ("greedy", "dwa", "cadrl", "straight")
OUT = Path("eval/reports/baselines")


def row_label(r: EpisodeResult) -> str:
    """The table row of an episode: its suite, crowd suites split by crowd size."""
    base = r.suite.removesuffix("-large")
    size = r.extra.get("size") or r.cfg.get("n_pedestrians")
    return f"{base}-{int(size)}" if base == "crowd" and size else base


def _fmt(est, scale: float = 1.0, digits: int = 1, sd: bool = False) -> str:
    if est.n == 0 or not math.isfinite(est.value):
        return "–"
    v = est.value * scale
    if sd and math.isfinite(est.std):
        return f"{v:.{digits}f} ± {est.std * scale:.{digits}f}"
    return f"{v:.{digits}f} [{est.lo * scale:.{digits}f}, {est.hi * scale:.{digits}f}]"


def table(results: Sequence[EpisodeResult]) -> str:
    """Markdown: one line per (row, method): n, success %, arriving time, ego, social score."""
    cells: dict[tuple[str, str], list] = {}
    for r in results:
        cells.setdefault((row_label(r), r.method), []).append(r.metrics)
    order = ["mapless", "crowd-4", "crowd-8", "crowd-12", "combined"]
    rows = sorted(
        cells,
        key=lambda k: (
            order.index(k[0]) if k[0] in order else 99,
            k[0],
            METHODS.index(k[1]) if k[1] in METHODS else 99,
        ),
    )
    lines = [
        "| task | method | episodes | success % [95 % CI] | arriving time s (mean ± sd, "
        "successes) | ego score | social score | collision % | timeout % |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key in rows:
        s = summarize(cells[key])
        lines.append(
            f"| {key[0]} | {key[1]} | {s['success_rate'].n} | {_fmt(s['success_rate'], 100)} | "
            f"{_fmt(s['arriving_time_s'], sd=True)} | {_fmt(s['ego_score'], sd=True)} | "
            f"{_fmt(s['social_score'], sd=True)} | {_fmt(s['collision_rate'], 100)} | "
            f"{_fmt(s['timeout_rate'], 100)} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=str(OUT))
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--episodes", type=int, help="scenes per group (default: the suites' own)")
    p.add_argument("--methods", default=",".join(METHODS))
    p.add_argument("--suites", default=",".join(SUITES))
    p.add_argument(
        "--from", dest="records", nargs="+", help="tabulate existing records.jsonl file(s)"
    )
    a = p.parse_args(argv)
    out = Path(a.out)
    if a.records:
        results = [r for path in a.records for r in read_results(path)]
    else:
        from ssw.eval.pipeline import EvalConfig, evaluate

        cfg = EvalConfig(
            suites=tuple(x for x in a.suites.split(",") if x),
            methods=tuple(m for m in a.methods.split(",") if m),
            episodes=a.episodes,
            workers=a.workers,
        )
        run = evaluate(cfg, out, command="python eval/baseline_figures.py " + " ".join(argv or []))
        results = run.results
        for w in run.warnings:
            print(f"warning: {w}", file=sys.stderr)
    text = table(results)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "baselines.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    sys.exit(main(sys.argv[1:]))
