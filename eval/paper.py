"""Reproduce the paper's simulator evaluation into eval/reports/paper/.

Table 1 (mapless, fixed target, 10 maps), Figs. 6 and 8 (crowd: 4 scenarios x 3 sizes x 10
runs; combined) and Fig. 10-style trajectories, for the shipped ego and social policies and the
greedy, DWA and CADRL baselines. Extra arguments go to ``ssw eval`` (e.g. ``--workers 4``).

    python eval/paper.py
"""

from __future__ import annotations

import sys

from ssw.cli import main

if __name__ == "__main__":
    sys.exit(main(["eval", "--out", "eval/reports/paper", *sys.argv[1:]]))
