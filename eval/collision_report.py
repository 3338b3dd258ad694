"""How the collisions of an ``ssw eval`` run happened (``ssw.eval.collisions``), as a table.

Replays every collision episode of the run (episodes are pure functions of their task, so the
replay is the episode) and reads the contact from its last state: hit from the laser's blind
sector or the side, the robot's speed at contact, whether the pedestrian closed faster.

    python eval/collision_report.py RUN_DIR [--methods ego,social] [--by suite|group]

RUN_DIR is an ``ssw eval --out`` directory (its records.jsonl). Prints Markdown.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

from ssw.eval.collisions import HEADER, contact_of, summarize
from ssw.eval.records import read_results
from ssw.eval.runner import replay
from ssw.eval.suites import parse_list


def report(run_dir: Path, methods: list[str], by: str) -> str:
    path = run_dir / "records.jsonl"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no records.jsonl (not an ssw eval run directory)")
    results = [r for r in read_results(path) if not methods or r.method in methods]
    if not results:
        raise ValueError(f"{path}: no episodes of method(s) {', '.join(methods) or 'any'}")
    groups: dict[tuple[str, str, str], list] = defaultdict(list)
    first: dict[str, int] = {}  # the records' (canonical) order of suites / groups
    for r in results:
        contact = contact_of(replay(r)) if r.metrics.collision else None
        where = r.suite if by == "suite" else f"{r.suite}/{r.group}"
        first.setdefault(where, len(first))
        groups[(r.method, r.backend, where)].append(contact)
    lines = [
        "| method | backend | episodes of | " + " | ".join(HEADER) + " |",
        "|" + "---|" * (3 + len(HEADER)),
    ]
    for (method, backend, where), contacts in sorted(
        groups.items(), key=lambda kv: (kv[0][0], kv[0][1], first[kv[0][2]])
    ):
        row = summarize(len(contacts), contacts).row()
        lines.append(f"| {method} | {backend} | {where} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="collision_report", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--methods", help="only these methods (comma-separated)")
    ap.add_argument("--by", choices=("suite", "group"), default="suite")
    a = ap.parse_args(argv)
    try:
        print(report(a.run_dir, parse_list(a.methods), a.by))
    except (OSError, ValueError) as e:
        print(f"collision_report: error: {str(e).splitlines()[0]}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
