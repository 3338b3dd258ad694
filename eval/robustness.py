"""Robustness sweep: the paper's crowd suite under every perturbation preset, side by side.

Every preset of ``ssw.envs.perturb.PERTURBATIONS`` (laser noise, bias and dropout, scan latency,
odometry drift, actuation noise and delay, a larger robot, their combination "real" and the
training randomisation "train_dr"; "none" first) and a crowd 1.5x faster, on the same scenes,
into one run directory, eval/reports/robustness/: its report.md has the robustness section
(success, ego and social score per method and perturbation). Extra arguments go to ``ssw eval``
(e.g. ``--methods social,dwa --episodes 5``).

    python eval/robustness.py
"""

from __future__ import annotations

import sys

from ssw.cli import main

#: Conditions beyond the presets (ssw.eval.conditions).
EXTRA = "ped_speed=1.5"

if __name__ == "__main__":
    args = ["eval", "--suite", "crowd", "--perturb-sweep", "--perturb", EXTRA]
    sys.exit(main([*args, "--out", "eval/reports/robustness", *sys.argv[1:]]))
