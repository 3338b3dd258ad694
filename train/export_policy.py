"""Export a training run's policy + model card into assets/policies/<name>/.

    python -m train.export_policy runs/ego assets/policies/ego [--which best|last]
                                  [--eval-dir EVAL_RUN] [--robustness-dir SWEEP_RUN]
                                  [--checkpoint RUN_SNAPSHOT.pt]

Copies RUN/policy_{best,last}.pt to OUT/policy.pt (actor + critic weights + configs) and writes
OUT/model_card.json and OUT/learning_curve.png. ``--eval-dir`` embeds the summary of an
``ssw eval`` run on the test seeds (e.g. ``ssw eval --methods OUT/policy.pt ...``) in the card.
"""

from __future__ import annotations

import argparse
import sys

from ssw.rl.model_card import export_policy

if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="export_policy", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("out_dir")
    ap.add_argument("--which", choices=("best", "last"), default="best")
    ap.add_argument("--name", help="policy name in the card (default: OUT's folder name)")
    ap.add_argument("--eval-dir", help="an ssw eval run directory to embed (summary.csv)")
    ap.add_argument(
        "--robustness-dir", help="an ssw eval --perturb-sweep run to embed, per perturbation"
    )
    ap.add_argument(
        "--method", help="the policy's method name in those eval runs (default: --name)"
    )
    ap.add_argument(
        "--checkpoint",
        help="export this policy file of the run instead of policy_{best,last}.pt "
        "(e.g. a mid-run copy of policy_last.pt)",
    )
    a = ap.parse_args()
    try:
        print(
            export_policy(
                a.run_dir,
                a.out_dir,
                a.which,
                a.name,
                a.eval_dir,
                a.robustness_dir,
                a.method,
                a.checkpoint,
            )
        )
    except (ValueError, OSError) as e:
        print(f"export_policy: error: {str(e).splitlines()[0]}", file=sys.stderr)
        sys.exit(1)
