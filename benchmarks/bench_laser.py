"""Laser and 2D-world speed: µs per 1081-beam scan (10/20/40 objects) and µs per World.step.

    python benchmarks/bench_laser.py [--scans 3000] [--steps 3000] [--seed 0]

Objects are a mix of discs, oriented boxes, thin and thick walls and pedestrians of every
shape, scattered within 6 m of the laser (so most beams have a return). Scans are cast from a
moving pose through ``ssw.sim2d.Laser.cast`` (the World's hot path, exact ranges), and the
noise model is timed separately. World.step runs a scene with 12 pedestrians and 10 obstacles
driven back and forth through them (each step = 2 crowd sub-steps + 2 scans + noise + clearances).
Single-threaded; numba compilation happens before timing.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from ssw.geometry.raycast import PED_SHAPE_CODES, PackedObstacles
from ssw.geometry.shapes import StaticMap
from ssw.scene import Box, Circle, PedestrianSpec, RobotSpec, Scene, Wall
from ssw.sim2d import Laser, LaserConfig, World

SHAPES = ("circle", "ellipse", "box", "legs")


def random_static(rng: np.random.Generator, n: int) -> list:
    """n obstacles cycling disc, box, thin wall, thick wall, 1.5-6 m from the origin."""
    out = []
    for i in range(n):
        rho, phi = rng.uniform(1.5, 6.0), rng.uniform(-math.pi, math.pi)
        c = (rho * math.cos(phi), rho * math.sin(phi))
        kind = i % 4
        if kind == 0:
            out.append(Circle(c, float(rng.uniform(0.15, 0.5))))
        elif kind == 1:
            out.append(Box(c, tuple(rng.uniform(0.3, 1.2, 2)), float(rng.uniform(-3, 3))))
        else:
            a = rng.uniform(-math.pi, math.pi)
            half = rng.uniform(0.5, 1.5)
            d = (half * math.cos(a), half * math.sin(a))
            out.append(
                Wall(
                    (c[0] - d[0], c[1] - d[1]),
                    (c[0] + d[0], c[1] + d[1]),
                    0.0 if kind == 2 else 0.2,
                )
            )
    return out


def random_peds(rng: np.random.Generator, n: int):
    rho = rng.uniform(1.5, 6.0, n)
    phi = rng.uniform(-math.pi, math.pi, n)
    pos = np.c_[rho * np.cos(phi), rho * np.sin(phi)]
    return (
        pos,
        rng.uniform(-math.pi, math.pi, n),
        rng.uniform(0.2, 0.35, n),
        np.array([PED_SHAPE_CODES[SHAPES[i % 4]] for i in range(n)], dtype=np.int64),
        np.ones(n, dtype=bool),
    )


def bench_scan(n_objects: int, n_scans: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    n_peds = n_objects * 3 // 10  # 30 % pedestrians, the rest static
    statics = random_static(rng, n_objects - n_peds)
    pk = PackedObstacles.from_static_map(StaticMap.from_obstacles(statics))
    peds = random_peds(rng, n_peds)
    laser = Laser(LaserConfig())
    out = np.empty(laser.cfg.n_beams)
    poses = np.c_[rng.uniform(-0.3, 0.3, (n_scans, 2)), rng.uniform(-math.pi, math.pi, n_scans)]
    poses = [tuple(p) for p in poses]
    laser.cast(out, poses[0], pk, *peds)  # compile / load the cache
    t0 = time.perf_counter()
    for p in poses:
        laser.cast(out, p, pk, *peds)
    return (time.perf_counter() - t0) / n_scans * 1e6


def bench_noise(n_calls: int, seed: int) -> float:
    cfg = LaserConfig()
    laser = Laser(cfg)
    rng = np.random.default_rng(seed)
    exact = rng.uniform(0.5, 12.0, (cfg.frames_per_step, cfg.n_beams))
    out = np.empty(exact.shape, dtype=np.float32)
    laser.add_noise(exact, out, rng)
    t0 = time.perf_counter()
    for _ in range(n_calls):
        laser.add_noise(exact, out, rng)
    return (time.perf_counter() - t0) / n_calls * 1e6


def bench_scene(seed: int, n_peds: int = 12, n_obstacles: int = 10) -> Scene:
    rng = np.random.default_rng(seed)
    peds = []
    for i in range(n_peds):
        a = 2 * math.pi * i / n_peds + rng.uniform(-0.2, 0.2)
        start = (4.0 * math.cos(a), 4.0 * math.sin(a))
        peds.append(
            PedestrianSpec(
                start=start,
                waypoints=((-start[0], -start[1]), start),
                radius=float(rng.uniform(0.2, 0.35)),
                pref_speed=float(rng.uniform(0.8, 1.4)),
                shape=SHAPES[i % 4],
                loop=True,
            )
        )
    return Scene(
        robot=RobotSpec(start=(0.0, -5.5, math.pi / 2), goal=(0.0, 5.5)),
        obstacles=tuple(random_static(rng, n_obstacles)),
        pedestrians=tuple(peds),
    )


def bench_world(n_steps: int, seed: int) -> tuple[float, int]:
    """µs per World.step while a noisy pursuit controller shuttles the robot through the crowd."""
    scene = bench_scene(seed)
    world = World()
    world.load(scene, np.random.default_rng(seed))
    world.step(np.array([0.5, 0.0]))  # compile / load the cache
    state = world.load(scene, np.random.default_rng(seed))
    noise = np.random.default_rng(seed + 1).normal(0.0, 1.0, (n_steps, 2))
    goals = ((0.0, 5.5), (0.0, -5.5))
    goal, collisions, elapsed = 0, 0, 0.0
    cmd = np.zeros(2)
    for k in range(n_steps):
        x, y, th = state.pose
        gx, gy = goals[goal]
        if math.hypot(gx - x, gy - y) < 0.5:
            goal = 1 - goal
        err = math.remainder(math.atan2(gy - y, gx - x) - th, 2 * math.pi)
        cmd[0] = 1.5 * max(math.cos(err), 0.0) + 0.3 * noise[k, 0]
        cmd[1] = 3.0 * err + noise[k, 1]
        t0 = time.perf_counter()
        state = world.step(cmd)
        elapsed += time.perf_counter() - t0
        collisions += state.collision
    return elapsed / n_steps * 1e6, collisions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=3000)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    for n in (10, 20, 40):
        us = bench_scan(n, args.scans, args.seed)
        print(f"scan, 1081 beams, {n:2d} objects: {us:7.1f} us/scan (exact ranges)")
    print(f"noise model, 2 x 1081 beams:       {bench_noise(args.scans, args.seed):7.1f} us/step")
    us, coll = bench_world(args.steps, args.seed)
    print(
        f"World.step, 12 pedestrians + 10 obstacles: {us:7.1f} us/step "
        f"({1e6 / us:,.0f} steps/s; {coll} of {args.steps} steps in collision)"
    )


if __name__ == "__main__":
    main()
