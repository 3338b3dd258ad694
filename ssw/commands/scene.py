"""``ssw scene``: generate, validate and summarise Scene files.

  ssw scene generate NAME (--seed S | --split train|val|test --index I)
                     [--config FILE] [--set key=value ...] [-o FILE]
  ssw scene validate FILE...
  ssw scene show FILE

``--set`` takes dotted keys for nested configs (``--set crowd.n_pedestrians=12``); the value is
read as JSON when it parses (numbers, true/false, lists) and as a string otherwise
(``--set scenario=crossing``). Overrides apply on top of ``--config`` and the defaults.
``validate`` prints ``FILE: ok`` per good file and one line per bad file on stderr, and
exits 1 if any file is bad.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from typing import Any

from ssw.scene import Scene, SceneError
from ssw.seeding import SPLIT_OFFSETS, split_seed

# --------------------------------------------------------------------------- shared options


def add_scenario_arguments(p: argparse.ArgumentParser, default_name: str | None = None) -> None:
    """--seed / --split --index / --config / --set (shared with ``ssw simulate``)."""
    p.add_argument("--seed", type=int, default=None, help="scene seed (default 0)")
    p.add_argument("--split", choices=list(SPLIT_OFFSETS), help="take the seed from a split...")
    p.add_argument("--index", type=int, default=None, help="...at this index")
    p.add_argument("--config", metavar="FILE", help="generator config (.json or .toml)")
    p.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override a config field (dotted keys for nested fields); repeatable",
    )


def resolve_seed(args: argparse.Namespace) -> int:
    if args.split is not None or args.index is not None:
        if args.seed is not None:
            raise ValueError("give either --seed or --split with --index, not both")
        if args.split is None or args.index is None:
            raise ValueError("--split and --index go together")
        return split_seed(args.split, args.index)
    seed = 0 if args.seed is None else args.seed
    if seed < 0:
        raise ValueError(f"--seed must be >= 0, got {seed}")
    return seed


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``["a.b=1", "c=x"]`` -> ``{"a": {"b": 1}, "c": "x"}`` (values as JSON if they parse)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key or any(not part for part in key.split(".")):
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        try:
            value: Any = json.loads(raw)
        except ValueError:
            value = raw
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ValueError(f"--set {item!r}: {part} is set to a value and a table")
            node = nxt
        node[parts[-1]] = value
    return out


def resolve_generator_config(name: str, args: argparse.Namespace) -> Any:
    """Defaults, then --config FILE, then --set overrides; strict (ssw.config)."""
    import ssw.scenarios as scenarios
    from ssw.config import config_to_dict, load_config

    cls = scenarios.config_class(name)
    cfg = load_config(cls, args.config) if args.config else cls()
    if not args.set:
        return cfg
    data = scenarios.merge_config_dict(config_to_dict(cfg), parse_overrides(args.set))
    return scenarios.resolve_config(name, data, source="--set")


def generate_from_args(name: str, args: argparse.Namespace) -> Scene:
    import ssw.scenarios as scenarios

    scenarios.config_class(name)  # unknown name -> the list of valid names, before the rest
    return scenarios.generate(name, resolve_seed(args), resolve_generator_config(name, args))


# --------------------------------------------------------------------------- summary


def summary_lines(scene: Scene) -> list[str]:
    """A human summary of a scene (what ``ssw scene show`` prints)."""
    r = scene.robot
    dist = math.dist(r.start[:2], r.goal)
    b = scene.bounds
    kinds = Counter(ob.type for ob in scene.obstacles)
    lines = [
        f"scene: {scene.name or '(unnamed)'}  generator={scene.generator}  seed={scene.seed}"
        f"  version={scene.version}",
        f"bounds: x [{b[0]:g}, {b[2]:g}]  y [{b[1]:g}, {b[3]:g}] m"
        f"  ({b[2] - b[0]:g} x {b[3] - b[1]:g} m)",
        f"robot: start ({r.start[0]:.3f}, {r.start[1]:.3f}) heading {math.degrees(r.start[2]):.1f} deg"
        f"  goal ({r.goal[0]:.3f}, {r.goal[1]:.3f})  distance {dist:.3f} m"
        f"  tolerance {scene.goal_tolerance_m:g} m",
        f"time: dt {scene.dt:g} s  limit {scene.time_limit_s:g} s"
        f"  ({round(scene.time_limit_s / scene.dt)} steps)",
        f"obstacles: {len(scene.obstacles)}"
        + (
            "  (" + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) + ")"
            if scene.obstacles
            else ""
        ),
    ]
    peds = scene.pedestrians
    line = f"pedestrians: {len(peds)}"
    if peds:
        radii = [p.radius for p in peds]
        speeds = [p.pref_speed for p in peds]
        shapes = Counter(p.shape for p in peds)
        line += (
            f"  walk-ins {sum(p.enter_time_s > 0 for p in peds)}"
            f"  stop-and-go {sum(bool(p.pauses) for p in peds)}"
            f"  looping {sum(p.loop for p in peds)}"
            f"  radius {min(radii):.3f}-{max(radii):.3f} m"
            f"  speed {min(speeds):.2f}-{max(speeds):.2f} m/s"
            f"  shapes " + ", ".join(f"{n} {k}" for k, n in sorted(shapes.items()))
        )
    lines.append(line)
    return lines


# --------------------------------------------------------------------------- command


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="scene_command", metavar="ACTION", required=True)
    g = sub.add_parser("generate", help="generate a scene and write it as JSON")
    g.add_argument("name", help="generator: empty, mapless, crowd, combined, train")
    add_scenario_arguments(g)
    g.add_argument("-o", "--output", metavar="FILE", help="write here (default: stdout)")
    v = sub.add_parser("validate", help="check scene files strictly")
    v.add_argument("files", nargs="+", metavar="FILE")
    s = sub.add_parser("show", help="print a summary of a scene file")
    s.add_argument("file", metavar="FILE")


def run(args: argparse.Namespace) -> int:
    if args.scene_command == "generate":
        scene = generate_from_args(args.name, args)
        if args.output:
            scene.save(args.output)
            print(f"wrote {args.output}: {scene.name} (seed {scene.seed})")
        else:
            sys.stdout.write(scene.to_json() + "\n")
        return 0
    if args.scene_command == "validate":
        bad = 0
        for path in args.files:
            try:
                scene = Scene.load(path)
            except SceneError as e:
                bad += 1
                print(f"error: {e}", file=sys.stderr)
                continue
            print(
                f"{path}: ok ({scene.generator}, {len(scene.obstacles)} obstacles, "
                f"{len(scene.pedestrians)} pedestrians)"
            )
        return 1 if bad else 0
    scene = Scene.load(args.file)
    print("\n".join(summary_lines(scene)))
    return 0
