"""How the collisions of an ``ssw eval`` run happened (``ssw.eval.collisions``), as a table.

Replays every collision episode of the run (episodes are pure functions of their task, so the
replay is the episode) and reads the contact from its last state: hit from the laser's blind
sector or the side, the robot's speed at contact, whether the pedestrian closed faster.

    python eval/collision_report.py RUN_DIR [--methods ego,social] [--by suite|group]
        [--stop-before 10,20]

--stop-before K,...: for each K, how many collisions a stop K control steps (K x 0.05 s)
before the contact would have avoided (the episode's commands replayed up to then, then
(0, 0) held for 2 s): whether the brake was within reach.

RUN_DIR is an ``ssw eval --out`` directory (its records.jsonl). Prints Markdown.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ssw.eval.collisions import collision_table
from ssw.eval.suites import parse_list


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="collision_report", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--methods", help="only these methods (comma-separated)")
    ap.add_argument("--by", choices=("suite", "group"), default="suite")
    ap.add_argument("--stop-before", help="control-step counts K (comma-separated)")
    a = ap.parse_args(argv)
    try:
        stop = [int(k) for k in parse_list(a.stop_before)]
        print(collision_table(a.run_dir, parse_list(a.methods), a.by, stop))
    except (OSError, ValueError) as e:
        print(f"collision_report: error: {str(e).splitlines()[0]}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
