"""Does a DDPG critic see collisions coming? (``ssw.eval.critic_check``), as a table.

Runs POLICY (a DDPG checkpoint, no noise) on the first N scenes of each group of an eval
suite, then reads its own critic and any --critics on the same steps: mean Q against the
realised discounted return G in the last steps before collisions and goals, and how well -Q
ranks "a collision within --horizon steps" (AUC), beside a no-learning reference (the newest
frame's minimum range ahead).

    python eval/critic_report.py POLICY [--suite crowd-val] [--per-group 5]
        [--critics CKPT,CKPT] [--horizon 10]

Prints Markdown.
"""

from __future__ import annotations

import argparse
import sys

from ssw.eval.critic_check import critic_report
from ssw.eval.suites import parse_list


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="critic_report", description=__doc__.splitlines()[0])
    ap.add_argument("policy", help="DDPG checkpoint (policy.pt or a run's checkpoint.pt)")
    ap.add_argument("--suite", default="crowd-val")
    ap.add_argument("--per-group", type=int, default=5, help="scenes per group of the suite")
    ap.add_argument("--critics", help="more checkpoints whose critics read the same steps")
    ap.add_argument("--horizon", type=int, default=10, help="steps before a collision [steps]")
    ap.add_argument("--gamma", type=float, default=0.99)
    a = ap.parse_args(argv)
    try:
        print(
            critic_report(a.policy, a.suite, a.per_group, parse_list(a.critics), a.horizon, a.gamma)
        )
    except (OSError, ValueError, KeyError) as e:
        print(f"critic_report: error: {str(e).splitlines()[0]}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
