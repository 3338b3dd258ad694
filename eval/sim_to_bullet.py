"""The same scenes in the 2D simulator and in PyBullet, side by side (eval/reports/2d-vs-bullet/).

Three scenes per group by default (PyBullet is slower); extra arguments go to ``ssw eval``.

    python eval/sim_to_bullet.py --episodes 10
"""

from __future__ import annotations

import sys

from ssw.cli import main

if __name__ == "__main__":
    args = [
        "eval",
        "--backend",
        "2d,bullet",
        "--episodes",
        "3",
        "--out",
        "eval/reports/2d-vs-bullet",
    ]
    sys.exit(main([*args, *sys.argv[1:]]))
