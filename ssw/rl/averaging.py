"""Parameter averaging of policy snapshots (actor and critic weights) of one run, or of
fine-tunes of one policy.

DDPG's policy moves a lot between nearby checkpoints (validation success of snapshots 70k
steps apart differs by up to 8 points); the element-wise mean of several snapshots of the same
run (the same lineage, so the weights lie in one basin) is a steadier policy, as in stochastic
weight averaging (Izmailov et al. 2018). Measured here (session 5, ego run at reduced learning
rates, 6 snapshots 1.415M-1.725M env steps): validation mapless / crowd / combined 90 / 65 / 51 %
against 86-90 / 61-64 / 41-49 % for the snapshots themselves.

Snapshots of several fine-tunes of one initial policy also share that basin (a "model soup",
Wortsman et al. 2022): the ego_vw shipped in session 21 averaged 6 late snapshots of each of two
fine-tunes of the earlier ego_vw; validation mapless / crowd / combined 95 / 83 / 81 % against
95 / 82 / 80 % and 94 / 84 / 73 % for each run's own 6-snapshot average (its model card).

    python -m train.average_policies OUT.pt SNAP1.pt SNAP2.pt ...
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ssw.rl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint

#: The weight sets that are averaged; everything else comes from the last snapshot.
AVERAGED = ("actor", "critic")


def average_policies(
    out: str | os.PathLike[str], snapshots: list[str | os.PathLike[str]]
) -> dict[str, Any]:
    """Write the parameter average of ``snapshots`` (policy files) to ``out``; returns it.

    The snapshots must share the network config; the result keeps the last snapshot's config
    and meta, with ``meta["averaged_from"] = [[path, env_steps], ...]``."""
    if len(snapshots) < 2:
        raise ValueError("average_policies: need at least two snapshots")
    ckpts = [load_checkpoint(p, kind="policy") for p in snapshots]
    first = ckpts[0]
    for path, c in zip(snapshots, ckpts, strict=True):
        if c.get("net") != first.get("net"):
            raise CheckpointError(f"{path}: network config differs from {snapshots[0]}")
    res = {k: v for k, v in ckpts[-1].items() if k not in ("format", "version", "kind")}
    for key in AVERAGED:
        avg = {}
        for name, t in ckpts[-1][key].items():
            if t.is_floating_point():
                avg[name] = sum(c[key][name] for c in ckpts) / len(ckpts)
            else:
                avg[name] = t.clone()
        res[key] = avg
    meta = dict(res.get("meta", {}))
    meta["averaged_from"] = [
        [str(p), c.get("meta", {}).get("env_steps")] for p, c in zip(snapshots, ckpts, strict=True)
    ]
    res["meta"] = meta
    save_checkpoint(Path(out), res, "policy")
    return res
