"""``ssw render``: draw an episode as a trajectory plot (PNG) or an animation (GIF / MP4).

  ssw render RUN_DIR [--episode K | --method M --suite S [--group G] --index I
                      [--backend B] [--perturbation NAME]] [-o FILE.png|.gif|.mp4]
  ssw render --scene FILE.json --policy NAME [--backend 2d|bullet] [--perturb SPEC]
             [-o FILE.png|.gif|.mp4]

From an ``ssw eval`` run directory (or its ``records.jsonl``) it replays one stored episode
(``ssw.eval.runner.replay``: the scene from its generator and seed, the same policy, backend
and perturbation; an episode is a pure function of those) and draws every state of it; a replay
that no longer matches the stored metrics (the code changed since the run) is drawn with a
warning. ``--episode K`` is the K-th record of the file (0-based, as ``ssw eval`` wrote them);
otherwise the record is picked by method, suite, index and, where needed, group, backend and
perturbation. With ``--scene`` it runs the policy on a scene file once (env reset with the
scene's seed) and draws that.

Output by suffix: ``.png`` a Fig. 10-style trajectory plot (pedestrians blue, robot orange,
goal red), ``.gif`` an animation (always available), ``.mp4`` one through ffmpeg. Default: a PNG
named after the episode, under ``RUN_DIR/renders/`` or in the working directory (``--scene``).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Any

#: Output suffixes: a still trajectory plot, or an animation.
STILL = (".png",)
MOVING = (".gif", ".mp4")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "run_dir", nargs="?", metavar="RUN_DIR", help="an ssw eval run directory (or records.jsonl)"
    )
    pick = p.add_argument_group("choosing an episode of RUN_DIR")
    pick.add_argument("--episode", type=int, metavar="K", help="the K-th record (0-based)")
    pick.add_argument("--method", metavar="M", help="method of the episode")
    pick.add_argument("--suite", metavar="S", help="suite of the episode")
    pick.add_argument("--group", metavar="G", help="group within the suite (e.g. crossing-8)")
    pick.add_argument("--index", type=int, metavar="I", help="episode index within its group")
    pick.add_argument("--perturbation", metavar="NAME", help="perturbation the episode ran under")
    scene = p.add_argument_group("running a scene file")
    scene.add_argument("--scene", metavar="FILE.json", help="a Scene file to run and render")
    scene.add_argument("--policy", metavar="NAME", help="policy name or DDPG checkpoint path")
    scene.add_argument(
        "--perturb", metavar="SPEC", help="run under a perturbation (as ssw eval --perturb)"
    )
    p.add_argument(
        "--backend",
        default=None,
        metavar="2d|bullet",
        help="simulator (--scene: default 2d; RUN_DIR: picks among the records' backends)",
    )
    p.add_argument(
        "-o",
        "--out",
        default=None,
        metavar="FILE",
        help="output .png (trajectory), .gif or .mp4 (animation); default: a PNG named after "
        "the episode",
    )
    p.add_argument("--fps", type=float, default=10.0, help="animation frames per second (10)")


def run(args: argparse.Namespace) -> int:
    if args.scene is not None:
        if args.run_dir is not None:
            raise ValueError("give either RUN_DIR or --scene FILE.json, not both")
        _no_selection(args, "--scene")
        return _render_scene(args)
    if args.run_dir is None:
        raise ValueError("give RUN_DIR (an ssw eval run directory) or --scene FILE.json")
    if args.policy is not None or args.perturb is not None:
        raise ValueError("--policy and --perturb go with --scene; a run's episode keeps its own")
    return _render_run(args)


# --------------------------------------------------------------------------- RUN_DIR


def _records_path(run_dir: str) -> Path:
    p = Path(run_dir)
    path = p if p.suffix == ".jsonl" else p / "records.jsonl"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file (is {run_dir} an ssw eval run?)")
    return path


def _no_selection(args: argparse.Namespace, why: str) -> None:
    given = [
        f"--{k}"
        for k in ("episode", "method", "suite", "group", "index", "perturbation")
        if getattr(args, k) is not None
    ]
    if given:
        raise ValueError(f"{', '.join(given)} choose an episode of RUN_DIR; not with {why}")


def select_result(results: list[Any], args: argparse.Namespace) -> Any:
    """The one stored result that the selection options name; ValueError otherwise."""
    if args.episode is not None:
        picks = ("method", "suite", "group", "index", "perturbation")
        others = [k for k in picks if getattr(args, k) is not None]
        if others:
            raise ValueError(f"--episode picks a record by number; drop --{others[0]}")
        if not 0 <= args.episode < len(results):
            raise ValueError(f"--episode {args.episode}: the run has records 0..{len(results) - 1}")
        return results[args.episode]
    if args.method is None or args.suite is None or args.index is None:
        raise ValueError("choose the episode: --episode K, or --method M --suite S --index I")
    want = {
        "method": args.method,
        "suite": args.suite,
        "group": args.group,
        "index": args.index,
        "backend": args.backend,
        "perturbation": args.perturbation,
    }
    found = results
    for attr, value in want.items():
        if value is None:
            continue
        left = [r for r in found if getattr(r, attr) == value]
        if not left:
            have = sorted({str(getattr(r, attr)) for r in found})
            raise ValueError(f"no episode with {attr} {value!r}; the run has: {', '.join(have)}")
        found = left
    if len(found) > 1:
        for attr, opt in (("group", "--group"), ("backend", "--backend")):
            vals = list(dict.fromkeys(getattr(r, attr) for r in found))
            if len(vals) > 1:
                raise ValueError(
                    f"{len(found)} episodes match; add {opt} (one of {', '.join(vals)})"
                )
        vals = list(dict.fromkeys(r.perturbation for r in found))
        raise ValueError(
            f"{len(found)} episodes match; add --perturbation (one of {', '.join(vals)})"
        )
    return found[0]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "-", text).strip("-") or "x"


def _render_run(args: argparse.Namespace) -> int:
    from ssw.eval.records import read_results
    from ssw.eval.runner import close_cached, replay
    from ssw.metrics import episode_metrics

    path = _records_path(args.run_dir)
    res = select_result(read_results(path), args)
    method = Path(res.method).stem if res.method.endswith((".pt", ".pth")) else res.method
    tag = f"{res.suite}/{res.group} #{res.index}: {method} ({res.backend})"
    if res.perturbation != "none":
        tag += f" under {res.perturbation}"
    try:
        record = replay(res)
    finally:
        close_cached()
    if episode_metrics(record) != res.metrics:
        print(
            f"ssw render: warning: the replay of {tag} differs from the stored record "
            f"({episode_metrics(record).outcome} vs {res.metrics.outcome}); the code changed "
            "since the run?",
            file=sys.stderr,
        )
    name = f"{res.suite}_{res.group}_{res.index}_{method}_{res.backend}"
    if res.perturbation != "none":
        name += f"_{res.perturbation}"
    out = Path(args.out) if args.out else path.parent / "renders" / f"{_slug(name)}.png"
    _write(record, out, tag, args.fps)
    return 0


# --------------------------------------------------------------------------- --scene


def _render_scene(args: argparse.Namespace) -> int:
    from ssw.eval.conditions import parse_condition
    from ssw.eval.pipeline import check_backend
    from ssw.eval.runner import ENV_IDS, close_cached, fresh_policy, make_env, run_episode
    from ssw.scene import Scene

    if args.policy is None:
        raise ValueError("--scene needs --policy NAME (a policy name or a checkpoint path)")
    backend = args.backend or "2d"
    check_backend(backend)
    cond = parse_condition(args.perturb)
    scene = cond.apply_to_scene(Scene.load(args.scene))
    policy = fresh_policy(args.policy)
    # Any env replays a given scene; the generator's own one when it has one.
    env = make_env(scene.generator if scene.generator in ENV_IDS else "empty", backend)
    try:
        record = run_episode(env, policy, scene, args.policy, backend, cond.perturb)
    finally:
        env.close()
        close_cached()
    method = Path(args.policy).stem if args.policy.endswith((".pt", ".pth")) else args.policy
    tag = f"{scene.name or Path(args.scene).stem}: {method} ({backend})"
    if cond.active:
        tag += f" under {cond.name}"
    out = Path(args.out) if args.out else Path(f"{_slug(Path(args.scene).stem + '_' + method)}.png")
    _write(record, out, tag, args.fps)
    return 0


# --------------------------------------------------------------------------- output


def _write(record: Any, out: Path, title: str, fps: float) -> None:
    from ssw.eval.records import Trajectory
    from ssw.metrics import episode_metrics
    from ssw.render import episode_video, save_figure, trajectory_figure

    suffix = out.suffix.lower()
    if suffix not in STILL + MOVING:
        raise ValueError(f"output {out.name!r}: use .png (trajectory), .gif or .mp4 (animation)")
    if not fps > 0:
        raise ValueError(f"--fps must be > 0, got {fps}")
    scene = record.scene
    m = episode_metrics(record)
    if suffix in STILL:
        traj = Trajectory.from_record(record, ped_stride=4)
        panel = f"{title}\n{m.outcome}, {m.duration_s:.2f} s"
        save_figure(trajectory_figure([(traj, scene, panel)], ncols=1), out)
    else:
        # Pedestrians every 2 steps (0.1 s): at 10 fps the animation plays in real time.
        episode_video(Trajectory.from_record(record, ped_stride=2), scene, out, fps, title)
    print(
        f"{title}: {m.outcome} after {m.duration_s:.2f} s ({m.steps} steps), "
        f"ego score {m.ego_score:.1f}, social score {m.social_score:.1f} -> {out}"
    )
