"""Speed of the ORCA crowd (ssw.crowd) on RVO2-style circle crossing, one thread.

Run: ``python benchmarks/bench_crowd.py`` (add ``--quick`` for a shorter run). Prints crowd
steps/s and agent-steps/s for N = 4, 8, 12, 50, 200, with and without four square obstacles.

Set-up (issue 2, item 6): agents of radius 0.3 m on a circle (radius 4 m, or larger so that
neighbours start >= 1 m apart), each walking to its antipode at 1 m/s; starts jittered by
+-5 cm (a seeded rng) so the symmetric circle does not deadlock; neighbor_dist 10 m,
max_neighbors 10, both horizons 5 s, dt 0.05 s. Obstacles: four squares of side 0.3 R centred
at (+-0.35 R, +-0.35 R). Each run covers the whole crossing (2 R / v + 5 s of simulated time)
and repeats (>= 3 times, >= ``--min-seconds`` of wall time in all); the table gives the best
crossing (steps/s, agent-steps/s = N * steps/s, us per step) and the median crossing. The
arrival distance is 1 µm so pedestrians keep computing ORCA velocities near their goals, as
RVO2's agents do.
Targets (issue 2): >= 60,000 steps/s at N = 12 without obstacles, >= 1,700 at N = 200.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from ssw.crowd import Crowd, OrcaParams  # noqa: E402
from ssw.geometry.shapes import StaticMap  # noqa: E402
from ssw.scene import Box  # noqa: E402

DT = 0.05
SPEED = 1.0
PARAMS = OrcaParams(
    neighbor_dist=10.0, max_neighbors=10, time_horizon=5.0, time_horizon_obst=5.0, arrival_m=1e-6
)


def circle_crossing(n: int, obstacles: bool, seed: int = 0) -> tuple[Crowd, float]:
    """The crowd and its circle radius [m]."""
    radius = max(4.0, n * 1.0 / (2.0 * math.pi))
    rng = np.random.default_rng(seed)
    ang = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    starts = np.c_[radius * np.cos(ang), radius * np.sin(ang)] + rng.uniform(-0.05, 0.05, (n, 2))
    squares = []
    if obstacles:
        c, side = 0.35 * radius, 0.3 * radius
        squares = [Box((sx * c, sy * c), (side, side)) for sx in (-1, 1) for sy in (-1, 1)]
    smap = StaticMap.from_obstacles(squares)
    crowd = Crowd.from_arrays(starts, -starts, 0.3, SPEED, static_map=smap, params=PARAMS)
    return crowd, radius


def measure(n: int, obstacles: bool, min_seconds: float) -> tuple[float, float]:
    """(best, median) steps/s over whole crossings (>= 3, until ``min_seconds`` have passed).

    The best crossing is the figure least disturbed by other processes on a shared machine.
    """
    crowd, radius = circle_crossing(n, obstacles)
    steps = int(math.ceil((2.0 * radius / SPEED + 5.0) / DT))
    crowd.step(DT)  # compile / load the numba cache outside the timing
    times: list[float] = []
    while len(times) < 3 or sum(times) < min_seconds:
        crowd.reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            crowd.step(DT)
        times.append(time.perf_counter() - t0)
    return steps / min(times), steps / statistics.median(times)


def call_overhead(min_seconds: float) -> float:
    """Seconds per ``step`` of a one-agent crowd: the Python + dispatch floor."""
    crowd = Crowd.from_arrays([[0.0, 0.0]], [[1e6, 0.0]], 0.3, SPEED, params=PARAMS)
    crowd.step(DT)
    k, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < min_seconds:
        for _ in range(10_000):
            crowd.step(DT)
        k += 10_000
    return (time.perf_counter() - t0) / k


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter timings (0.2 s per row)")
    ap.add_argument("--min-seconds", type=float, default=1.0, help="wall time per row [s]")
    args = ap.parse_args()
    min_s = 0.2 if args.quick else args.min_seconds
    print(f"NUMBA_NUM_THREADS={os.environ['NUMBA_NUM_THREADS']}, dt={DT} s, {PARAMS}")
    print(f"call overhead (1 agent): {call_overhead(min_s) * 1e6:.2f} us/step")
    print(
        f"{'N':>5} {'obstacles':>9} {'steps/s':>10} {'agent-steps/s':>14} {'us/step':>8}"
        f" {'median steps/s':>15}"
    )
    for n in (4, 8, 12, 50, 200):
        for obstacles in (False, True):
            best, median = measure(n, obstacles, min_s)
            flag = "4 squares" if obstacles else "none"
            print(
                f"{n:>5} {flag:>9} {best:>10,.0f} {best * n:>14,.0f} {1e6 / best:>8.2f}"
                f" {median:>15,.0f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
