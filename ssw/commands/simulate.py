"""``ssw simulate``: generate a scenario, simulate its crowd and print a summary.

  ssw simulate [--scenario crowd] [--seed S | --split S --index I] [--config FILE]
               [--set key=value ...] [--scene FILE] [--duration S] [--dt S]

The crowd (``ssw.crowd.Crowd``, default ORCA parameters) runs for the scene's time limit (or
``--duration``) at the scene's dt (or ``--dt``); the robot is not simulated (pedestrians
ignore it anyway). The summary: pedestrians, waypoint arrivals, the smallest distance between
two active pedestrians' bodies (centre distance - both radii; negative = overlap), the largest
obstacle penetration (radius - signed distance to the nearest obstacle, 0 if none), and crowd
steps per second of wall time (stepping only).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np

from ssw.commands.scene import add_scenario_arguments, generate_from_args, summary_lines
from ssw.scene import Scene


@dataclass(frozen=True)
class CrowdRunSummary:
    """What ``simulate_crowd`` measured."""

    n_pedestrians: int
    steps: int
    duration_s: float
    arrivals: int  # waypoints reached (centre within OrcaParams.arrival_m), all pedestrians
    min_pair_distance_m: float  # min body-to-body distance of two active pedestrians (inf: < 2)
    max_penetration_m: float  # max depth of a pedestrian disc inside an obstacle (>= 0)
    max_speed_mps: float  # fastest pedestrian speed seen [m/s]
    step_seconds: float  # wall time spent in Crowd.step [s]

    @property
    def steps_per_s(self) -> float:
        return self.steps / self.step_seconds if self.step_seconds > 0 else math.inf


def simulate_crowd(
    scene: Scene, duration_s: float | None = None, dt: float | None = None
) -> CrowdRunSummary:
    """Step the scene's crowd for ``duration_s`` (default: its time limit) and measure it."""
    from ssw.crowd import Crowd, OrcaParams
    from ssw.geometry.shapes import StaticMap

    dt = scene.dt if dt is None else float(dt)
    duration_s = scene.time_limit_s if duration_s is None else float(duration_s)
    if not (dt > 0 and math.isfinite(dt)) or not (duration_s >= 0 and math.isfinite(duration_s)):
        raise ValueError(f"need dt > 0 and duration >= 0, got dt {dt} and duration {duration_s}")
    params = OrcaParams()
    crowd = Crowd(scene, params)
    crowd.step(dt)  # warm-up: the first call loads the compiled kernels
    crowd.reset()
    smap = StaticMap.from_obstacles(scene.obstacles)
    peds = scene.pedestrians
    n = len(peds)
    routes = [np.asarray(p.waypoints, dtype=float) for p in peds]
    target = np.zeros(n, dtype=np.int64)  # our own count of the waypoint each one heads for
    done = np.zeros(n, dtype=bool)
    radii = np.asarray([p.radius for p in peds], dtype=float)
    steps = round(duration_s / dt)
    arrivals = 0
    min_pair = math.inf
    max_pen = 0.0
    max_speed = 0.0
    iu = np.triu_indices(n, k=1)
    spent = 0.0
    for _ in range(steps):
        t0 = time.perf_counter()
        crowd.step(dt)
        spent += time.perf_counter() - t0
        pos, act = crowd.positions, np.asarray(crowd.active, dtype=bool)
        for i in range(n):
            if act[i] and not done[i]:
                if math.dist(pos[i], routes[i][target[i]]) < params.arrival_m:
                    arrivals += 1
                    target[i] += 1
                    if target[i] == len(routes[i]):
                        target[i] = 0
                        done[i] = not peds[i].loop
        if n == 0 or not act.any():
            continue
        max_speed = max(max_speed, float(np.hypot(*crowd.velocities[act].T).max()))
        if n > 1:
            d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
            gap = d - radii[:, None] - radii[None, :]
            both = act[:, None] & act[None, :]
            g = gap[iu][both[iu]]
            if g.size:
                min_pair = min(min_pair, float(g.min()))
        if len(scene.obstacles):
            pen = radii[act] - smap.signed_distance(pos[act])
            max_pen = max(max_pen, float(pen.max()))
    return CrowdRunSummary(
        n_pedestrians=n,
        steps=steps,
        duration_s=steps * dt,
        arrivals=arrivals,
        min_pair_distance_m=min_pair,
        max_penetration_m=max(0.0, max_pen),
        max_speed_mps=max_speed,
        step_seconds=spent,
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="crowd", help="generator name (default: crowd)")
    add_scenario_arguments(parser)
    parser.add_argument("--scene", metavar="FILE", help="simulate this scene file instead")
    parser.add_argument("--duration", type=float, help="seconds to simulate (default: limit)")
    parser.add_argument("--dt", type=float, help="crowd step [s] (default: the scene's dt)")


def run(args: argparse.Namespace) -> int:
    if args.scene:
        scene = Scene.load(args.scene)
    else:
        scene = generate_from_args(args.scenario, args)
    s = simulate_crowd(scene, args.duration, args.dt)
    for line in summary_lines(scene):
        print(line)
    print(
        f"simulated: {s.duration_s:g} s in {s.steps} steps of {s.duration_s / max(s.steps, 1):g} s"
    )
    print(f"pedestrians: {s.n_pedestrians}  arrivals: {s.arrivals} waypoints reached")
    print(f"max pedestrian speed: {s.max_speed_mps:.3f} m/s")
    pair = "n/a" if math.isinf(s.min_pair_distance_m) else f"{s.min_pair_distance_m:.4f} m"
    print(f"min pairwise distance: {pair} (body to body; < 0 is an overlap)")
    print(f"max obstacle penetration: {s.max_penetration_m:.4f} m")
    print(f"speed: {s.steps_per_s:,.0f} steps/s ({s.step_seconds:.3f} s stepping)")
    return 0
