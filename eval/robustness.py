"""Robustness sweep: the paper's crowd suite under laser noise, localisation error and delay.

One run directory per perturbation under eval/reports/robustness/; extra arguments go to
``ssw eval`` (e.g. ``--methods social,dwa --episodes 5``).

    python eval/robustness.py
"""

from __future__ import annotations

import sys

from ssw.cli import main

PERTURBATIONS = (
    "scan_noise=0.05",
    "scan_noise=0.2",
    "scan_dropout=0.1",
    "goal_noise=0.2",
    "cmd_delay=2",
    "ped_speed=1.5",
)

if __name__ == "__main__":
    for p in PERTURBATIONS:
        out = f"eval/reports/robustness/{p.replace('=', '-')}"
        rc = main(["eval", "--suite", "crowd", "--perturb", p, "--out", out, *sys.argv[1:]])
        if rc:
            sys.exit(rc)
