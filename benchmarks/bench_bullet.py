"""Speed of the PyBullet world: ms per 1081-beam scan and real-time factor (issue 6).

The scene: 20 static obstacles (circles, boxes, convex polygons, walls) in a 12 x 12 m map
and 12 ORCA pedestrians crossing a 5 x 5 m area in front of the robot, which drives a fixed
command sequence. Headless (DIRECT), single-threaded rays, the full 1081-beam 40 Hz laser.
Run it pinned to one core for the one-core figure:

    taskset -c 0 python benchmarks/bench_bullet.py

``--no-raw`` reads the ray results from ``rayTestBatch``'s tuples instead of Bullet's C API
(``BulletConfig.raw_rays``, ``ssw.bullet.raw_rays``). ``--no-predict`` casts every beam at
full length (the rays are otherwise shortened from the previous frame,
``BulletConfig.ray_predict``). The separately timed scan repeats the step's last frame, so
with prediction it is the best case; the control step is the honest figure.

Printed: ms per scan (the ray batch + reading its results), ms per control step (0.05 s:
2 scans, 12 physics substeps at 240 Hz, crowd, contacts, noise, state) and the real-time factor
0.05 s / step time, as the median and the best of --chunks timed chunks, in wall time and in
this process's CPU time. On a shared machine the median counts time the core spent on other
processes (the wall time) or in caches they evicted (CPU time); the best chunk is the figure
for a core of our own. Also ms per load (a full rebuild of the client).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # idle BLAS threads would spin on core 2

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from host import host_line  # noqa: E402  (benchmarks/host.py, beside this script)

from ssw.bullet import World  # noqa: E402
from ssw.bullet.config import WHEEL_CONTACTS, BulletConfig  # noqa: E402
from ssw.scene import Box, Circle, PedestrianSpec, Polygon, RobotSpec, Scene, Wall  # noqa: E402


def bench_scene(n_obstacles: int = 20, n_peds: int = 12, seed: int = 0) -> Scene:
    """A fixed random scene: obstacles away from the robot's lane, a crossing crowd."""
    rng = np.random.default_rng(seed)
    obstacles = []
    while len(obstacles) < n_obstacles:
        cx, cy = rng.uniform(-6.0, 6.0, 2)
        if abs(cy) < 1.5 and cx > -4.0:  # keep the robot's lane (y ~ 0) free
            continue
        k = len(obstacles) % 4
        h = float(rng.uniform(0.5, 2.0))
        if k == 0:
            obstacles.append(Circle((cx, cy), float(rng.uniform(0.15, 0.6)), h))
        elif k == 1:
            size = (float(rng.uniform(0.3, 1.2)), float(rng.uniform(0.3, 1.2)))
            obstacles.append(Box((cx, cy), size, float(rng.uniform(0, math.pi)), h))
        elif k == 2:
            a = np.sort(rng.uniform(0, 2 * math.pi, 5))
            rad = rng.uniform(0.3, 0.6)
            verts = tuple((cx + rad * math.cos(t), cy + rad * math.sin(t)) for t in a)
            obstacles.append(Polygon(verts, h))
        else:
            t = rng.uniform(0, math.pi)
            d = 0.5 * rng.uniform(1.0, 3.0) * np.array([math.cos(t), math.sin(t)])
            obstacles.append(Wall(tuple(np.r_[cx, cy] - d), tuple(np.r_[cx, cy] + d), 0.1, h))
    peds = []
    for i in range(n_peds):
        y0 = -2.5 + 5.0 * (i + 0.5) / n_peds
        side = 1.0 if i % 2 else -1.0
        start = (2.0 + side * 2.5 + rng.uniform(-0.2, 0.2), y0)
        goal = (2.0 - side * 2.5, float(rng.uniform(-2.5, 2.5)))
        peds.append(
            PedestrianSpec(
                start=start,
                waypoints=(goal, start),
                radius=float(rng.uniform(0.2, 0.35)),
                pref_speed=float(rng.uniform(0.5, 1.5)),
                shape=("circle", "ellipse", "box", "legs")[i % 4],
                height=float(rng.uniform(1.5, 1.8)),
                loop=True,
            )
        )
    return Scene(
        robot=RobotSpec((-5.0, 0.0, 0.0), (6.0, 0.0)),
        obstacles=tuple(obstacles),
        pedestrians=tuple(peds),
        bounds=(-7.0, -7.0, 7.0, 7.0),
        name="bench_bullet",
    )


def _timed(fn, n: int) -> tuple[float, float]:
    """(wall, CPU) seconds per call of ``fn`` over ``n`` calls."""
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n, (time.process_time() - c0) / n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chunks", type=int, default=40, help="timed chunks of control steps")
    ap.add_argument("--chunk", type=int, default=20, help="control steps per chunk")
    ap.add_argument("--threads", type=int, default=1, help="threads of each ray batch")
    ap.add_argument(
        "--tile-m",
        type=float,
        default=BulletConfig.static_tile_m,
        help="static mesh tile side [m] (BulletConfig.static_tile_m; 0: one body)",
    )
    ap.add_argument(
        "--no-predict", action="store_true", help="full-length rays only (BulletConfig.ray_predict)"
    )
    ap.add_argument(
        "--no-raw",
        action="store_true",
        help="results through rayTestBatch's tuples, not Bullet's C API (BulletConfig.raw_rays)",
    )
    ap.add_argument(
        "--wheel-contact",
        default="sphere",
        choices=WHEEL_CONTACTS,
        help="tyre contacts (BulletConfig.wheel_contact)",
    )
    args = ap.parse_args()

    scene = bench_scene()
    cfg = BulletConfig(
        ray_threads=args.threads,
        ray_predict=not args.no_predict,
        wheel_contact=args.wheel_contact,
        static_tile_m=args.tile_m,
        raw_rays=not args.no_raw,
    )
    world = World(config=cfg)
    rng = np.random.default_rng(0)
    world.load(scene, rng)  # warm-up: numba caches, first BVH builds
    loads = []
    for _ in range(5):
        world._key = None  # force the full rebuild, as a new scene does
        loads.append(_timed(lambda: world.load(scene, rng), 1)[0])
    k = [0]

    def step() -> None:
        world.step((0.8, 0.3 * math.sin(0.05 * k[0])))
        k[0] += 1

    out = np.empty(world.laser_cfg.n_beams)
    steps, scans = [], []
    for _ in range(args.chunks):
        if world.state().t > 9.0:  # keep the robot among the obstacles
            world.load(scene, rng)
        steps.append(_timed(step, args.chunk))
        _, _, pos, rot = world.body.read()
        scans.append(_timed(lambda p=pos, r=rot: world.lidar.cast(out, p, r), args.chunk))
    steps_a, scans_a = np.array(steps), np.array(scans)  # (chunks, [wall, cpu])
    print(
        f"bodies: {world.body_count()} (floor, robot, {len(world.static.bodies)} static mesh "
        f"tile(s) of {args.tile_m:g} m, {world.static.n_triangles} triangles, "
        f"{len(scene.pedestrians)} pedestrians); "
        f"{len(scene.obstacles)} obstacles"
    )
    print(host_line())
    print(f"timed chunks of {args.chunk} steps: median and best chunk (best ~ an idle core)")
    for what, a in (("wall", 0), ("CPU ", 1)):
        sc, st = scans_a[:, a], steps_a[:, a]
        print(
            f"  {what}: scan (1081 beams, numThreads={args.threads}) median "
            f"{np.median(sc) * 1e3:.3f} ms, best {sc.min() * 1e3:.3f} ms | control step "
            f"(2 scans + {2 * world._substeps} substeps @ 240 Hz + crowd) median "
            f"{np.median(st) * 1e3:.3f} ms, best {st.min() * 1e3:.3f} ms | real-time factor "
            f"median {scene.dt / np.median(st):.1f}x, best {scene.dt / st.min():.1f}x"
        )
    frames = 2 * args.chunks * args.chunk
    print(
        f"rays shortened from the previous frame: {'off' if args.no_predict else 'on'}"
        f" ({world.lidar.recast_beams / frames:.1f} beams per frame cast twice);"
        f" tyre contacts: {args.wheel_contact}; ray results: {world.lidar.ray_path}"
    )
    print(f"target: >= 20x real time; load (full rebuild): {np.median(loads) * 1e3:.1f} ms")
    world.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
