"""Parity of the 2D world and the PyBullet world, side by side (issue 6's evidence).

    python eval/parity_report.py                       # everything, 3 scenes per group
    python eval/parity_report.py --episodes 10 --policies ego,social,greedy --out report.md
    python eval/parity_report.py --skip-policies       # sensors and drive only (~30 s)

Prints, as markdown tables:

1. static scans, noise off, same Scene and pose (the mixed scene and the three maps, 20 free
   poses each): median, 99th percentile and max |range difference|;
2. pedestrian bodies (every shape, walking; the robot standing): the same figures;
3. scripted 5 s drives: end-pose difference between the worlds;
4. drive tracking: steady mean achieved (v, omega) against the command, with the drive's twist
   feedback on (the default) and off;
5. for each policy (``ssw.policies.make_policy``; a policy whose checkpoint is not shipped yet
   is listed as skipped): success, collision, timeout and fault rates, arriving time, ego and
   social scores in both worlds on the same scenes and seeds - the three maps with their fixed
   target and with random targets, and the crowd and combined scenario generators on test-split
   seeds.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from ssw.bullet import BulletConfig, World
from ssw.bullet.maps import MAP_NAMES, load_map, map_scenes
from ssw.bullet.parity import EXACT, SCRIPTS, drive_parity, free_poses, scan_parity, tracking
from ssw.scene import (
    Box,
    Circle,
    PedestrianSpec,
    Polygon,
    RobotSpec,
    Scene,
    Wall,
    atomic_write_text,
)
from ssw.sim2d import World as World2D

DEFAULT_POLICIES = ("ego", "social", "greedy")
METRICS = (
    ("success_rate", "success", "{:.0%}"),
    ("collision_rate", "collision", "{:.0%}"),
    ("timeout_rate", "timeout", "{:.0%}"),
    ("arriving_time_s", "time [s]", "{:.1f}"),
    ("ego_score", "ego", "{:.1f}"),
    ("social_score", "social", "{:.1f}"),
)


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def mixed_scene() -> Scene:
    return Scene(
        robot=RobotSpec((0.0, 0.0, 0.3), (4.0, 0.0)),
        obstacles=(
            Circle((2.0, 1.0), 0.4, 1.0),
            Circle((-1.5, -2.0), 0.25, 0.6),
            Box((3.0, -1.5), (1.0, 0.5), 0.3, 1.5),
            Polygon(((5.0, 0.0), (6.0, 1.0), (5.0, 2.0)), 1.2),
            Wall((-2.0, 3.0), (4.0, 3.0), 0.1, 1.0),
            Wall((-2.0, -3.0), (4.0, -3.0), 0.0, 1.0),
            Wall((-4.0, -2.0), (-4.0, 2.5), 0.3, 0.8),
        ),
        bounds=(-8.0, -8.0, 8.0, 8.0),
        name="mixed",
    )


def _stats(d: np.ndarray) -> list[str]:
    return [
        f"{np.median(d) * 1000:.4f}",
        f"{np.percentile(d, 99) * 1000:.2f}",
        f"{d.max():.3f}",
    ]


def sensor_sections() -> str:
    w3, w2 = World(laser=EXACT), World2D(laser=EXACT)
    rows = []
    for name in ("mixed", *MAP_NAMES):
        scene = mixed_scene() if name == "mixed" else load_map(name)
        d = scan_parity(w3, w2, scene, free_poses(scene, 20, seed=len(name)))
        rows.append([name, str(len(d)), *_stats(d)])
    out = [
        "## 1. Static scans (noise off, same Scene and pose; threshold: median <= 10 mm, "
        "p99 <= 50 mm)",
        table(["scene", "beams", "median [mm]", "p99 [mm]", "max [m]"], rows),
    ]
    shapes = ("circle", "ellipse", "box", "legs")
    peds = tuple(
        PedestrianSpec(
            start=(2.5 * math.cos(a), 2.5 * math.sin(a)),
            waypoints=((2.5 * math.cos(a + 2.0), 2.5 * math.sin(a + 2.0)),),
            radius=0.2 + 0.05 * (i % 3),
            pref_speed=0.6 + 0.2 * (i % 3),
            shape=shapes[i % 4],
            height=1.6,
        )
        for i, a in enumerate(np.linspace(-2.2, 2.2, 8))
    )
    scene = Scene(robot=RobotSpec((0.0, 0.0, 0.0), (5.0, 0.0)), pedestrians=peds, name="peds")
    w3.load(scene, np.random.default_rng(0))
    w2.load(scene, np.random.default_rng(0))
    diffs = []
    for _ in range(20):
        w3.step((0.0, 0.0))
        w2.step((0.0, 0.0))
        hit = w2.exact_scans() < EXACT.range_max
        diffs.append(np.abs(w3.exact_scans() - w2.exact_scans())[hit | (w3.exact_scans() < 10)])
    d = np.concatenate(diffs)
    out += [
        "## 2. Pedestrian bodies (8 walking pedestrians of the 4 shapes, 1 s, beams that hit)",
        table(["beams", "median [mm]", "p99 [mm]", "max [m]"], [[str(len(d)), *_stats(d)]]),
    ]
    rows = []
    for name, script in SCRIPTS.items():
        r = drive_parity(w3, script)
        rows.append([name, f"{r.distance_m:.2f}", f"{r.dpos_m * 100:.1f}", f"{r.dtheta_deg:.2f}"])
    out += [
        "## 3. Scripted 5 s drives from rest (threshold for 'mixed': 5 cm / 3 deg)",
        table(["script", "2D distance [m]", "end |dp| [cm]", "end |dtheta| [deg]"], rows),
    ]
    w3.close()
    rows = []
    for label, fb in (("feedback", BulletConfig().feedback_time_s), ("open loop", 0.0)):
        with World(laser=EXACT, config=BulletConfig(feedback_time_s=fb)) as w:
            for cmd, mean, std in tracking(w):
                rows.append(
                    [
                        label,
                        f"({cmd[0]:.1f}, {cmd[1]:.1f})",
                        f"{mean[0]:.3f} +- {std[0]:.3f}",
                        f"{mean[1]:.3f} +- {std[1]:.3f}",
                        f"{mean[0] - cmd[0]:+.3f}",
                        f"{mean[1] - cmd[1]:+.3f}",
                    ]
                )
    out += [
        "## 4. Drive tracking (step-mean achieved twist over 1.5-3 s; mean +- std over steps)",
        table(["drive", "cmd (v, w)", "v [m/s]", "w [rad/s]", "v error", "w error"], rows),
    ]
    return "\n\n".join(out)


def policy_groups(n: int) -> list[tuple[str, list[Scene]]]:
    """The scene groups of section 5 (identical in both worlds)."""
    from ssw.scenarios import generate
    from ssw.seeding import split_seed

    groups = []
    for name in MAP_NAMES:
        groups.append((f"{name} fixed", map_scenes(name, 1)))
        groups.append((f"{name} random", map_scenes(name, n, seed=100, random_goal=True)))
    for gen in ("crowd", "combined"):
        groups.append((gen, [generate(gen, split_seed("test", i)) for i in range(n)]))
    return groups


def policy_section(policies: Sequence[str], n: int, log: Callable[[str], None]) -> str:
    from ssw.eval.runner import fresh_policy, make_env, run_episode
    from ssw.metrics import episode_metrics, summarize

    groups = policy_groups(n)
    envs = {b: make_env("mapless", b) for b in ("2d", "bullet")}
    header = ["policy", "scenes", "n"] + [f"{h} 2D / 3D" for _, h, _ in METRICS]
    rows, skipped = [], []
    for policy in policies:
        try:
            fresh_policy(policy)
        except Exception as e:  # a checkpoint not shipped yet, a missing extra
            skipped.append(f"- {policy}: skipped ({type(e).__name__}: {e})")
            continue
        for label, scenes in groups:
            cells = {}
            for backend, env in envs.items():
                t0 = time.perf_counter()
                ms = [
                    episode_metrics(run_episode(env, fresh_policy(policy), s, policy, backend))
                    for s in scenes
                ]
                cells[backend] = summarize(ms)
                log(f"{policy} {label} [{backend}]: {len(ms)} ep, {time.perf_counter() - t0:.0f} s")
            row = [policy, label, str(len(scenes))]
            for key, _, fmt in METRICS:
                a, b = cells["2d"][key].value, cells["bullet"][key].value
                row.append(" / ".join("-" if math.isnan(x) else fmt.format(x) for x in (a, b)))
            rows.append(row)
    for env in envs.values():
        env.close()
    text = (
        "## 5. Policies in both worlds (same scenes and seeds; 2D / 3D)\n\n" + table(header, rows)
        if rows
        else "## 5. Policies in both worlds\n\n(no policy could be loaded)"
    )
    if skipped:
        text += "\n\n" + "\n".join(skipped)
    return text


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policies", default=",".join(DEFAULT_POLICIES), help="comma-separated")
    ap.add_argument("--episodes", type=int, default=3, help="scenes per random group")
    ap.add_argument("--skip-policies", action="store_true", help="sensors and drive only")
    ap.add_argument("--out", default=None, help="also write the report to this file")
    args = ap.parse_args(argv)

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    parts = ["# 2D vs PyBullet parity", sensor_sections()]
    if not args.skip_policies:
        names = [p for p in args.policies.split(",") if p]
        parts.append(policy_section(names, args.episodes, log))
    report = "\n\n".join(parts) + "\n"
    print(report)
    if args.out:
        atomic_write_text(args.out, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
