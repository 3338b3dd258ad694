"""``ssw export``: export a DDPG policy's actor to TorchScript or ONNX for a robot.

  ssw export POLICY [--format torchscript|onnx] -o FILE [--check]

POLICY is a shipped policy name (``ego``, ``social``) or a DDPG checkpoint path. The file holds
the actor graph and its metadata (ssw.deploy.export); run it on a robot with ``ssw-ros-node
_policy:=FILE``. ``--check`` reloads the file and prints the largest difference between its
actions and PyTorch's on random observations. Prints the written path.
"""

from __future__ import annotations

import argparse

from ssw.deploy.export import EXPORT_FORMATS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("policy", metavar="POLICY", help="policy name (ego, social) or checkpoint path")
    p.add_argument(
        "--format", choices=EXPORT_FORMATS, default="torchscript", help="default: torchscript"
    )
    p.add_argument("-o", "--output", metavar="FILE", required=True, help="file to write")
    p.add_argument(
        "--check",
        action="store_true",
        help="reload the file and compare its actions with PyTorch's on 64 random observations",
    )


def run(args: argparse.Namespace) -> int:
    import numpy as np
    import torch

    from ssw.deploy.export import ExportedActor, actor_of, export_actor

    actor = actor_of(args.policy)
    path = export_actor(actor, args.output, args.format, source=str(args.policy))
    print(path)
    if args.check:
        cfg = actor.cfg
        rng = np.random.default_rng(0)
        scan = rng.uniform(0.0, cfg.range_max_m, (64, cfg.n_frames, cfg.n_beams)).astype(np.float32)
        goal = np.column_stack(
            (
                rng.uniform(0, 10, 64),
                rng.uniform(-np.pi, np.pi, 64),
                rng.uniform(-cfg.v_max, cfg.v_max, 64),
                rng.uniform(-cfg.w_max, cfg.w_max, 64),
            )
        ).astype(np.float32)
        with torch.no_grad():
            ref = actor(torch.from_numpy(scan), torch.from_numpy(goal)).numpy()
        diff = float(np.abs(ExportedActor(path).batch(scan, goal) - ref).max())
        print(f"max |action - pytorch action| = {diff:.3g} over 64 observations")
        if not diff <= 1e-5:
            raise RuntimeError(f"exported actor differs from PyTorch by {diff:.3g} > 1e-5")
    return 0
