"""Policies behind one protocol (``ssw.policies.base.Policy``) and a registry by name.

``make_policy("ego")`` loads the shipped ego checkpoint; ``make_policy("path/to/ckpt.pt")`` loads
any DDPG checkpoint; baselines by name. Heavy imports (torch) happen only for learned policies.

The shipped learned pair (session 32's choice, departures from the paper): ``ego`` and ``social``
are the policies that meet issue #4's quality targets with the light scan trunk whose from-scratch
training meets its 2-hour target (8 conv channels, a 64-wide trunk layer: train/configs/ego_2h.toml,
eval/reports/ego_2h). Their actor outputs the command itself, (v [m/s], omega [rad/s])
(``NetConfig.action_mode`` "vw"). ``ego-wide`` / ``social-wide`` are the 16-channel, 128-wide pair
that was ``ego`` / ``social`` in sessions 30-31 (``ego-vw`` / ``social-vw`` before that: names kept
as aliases of it); they meet the same targets. The paper's action mapping, a = [a_x, a_y] in
[-1.5, 1.5]^2, is ``ego-paper`` / ``social-paper``: the same method with the paper's actor output,
for reproducing it; on test it is far from the targets (combined 53 / 46 %, its model cards). Each
name's checkpoint is assets/policies/<folder>/policy.pt with the folder in ``_REGISTRY``.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from ssw.assets import asset_path
from ssw.policies.base import Policy

#: name -> (module, class, shipped checkpoint folder under assets/policies or None)
_REGISTRY: dict[str, tuple[str, str, str | None]] = {
    # Departures from the paper: the actor outputs (v, omega) (NetConfig.action_mode "vw"), the
    # light scan trunk (8 channels, trunk 64) and a stricter R_e than the paper's (its model card).
    "ego": ("ssw.policies.ddpg", "DDPGPolicy", "ego"),
    # ... and its social fine-tune, with R_s at 5x the paper's scale (env.reward_cfg).
    "social": ("ssw.policies.ddpg", "DDPGPolicy", "social"),
    # The same recipe on the 16-channel, 128-wide trunk (ego / social in sessions 30-31).
    "ego-wide": ("ssw.policies.ddpg", "DDPGPolicy", "ego_wide"),
    "social-wide": ("ssw.policies.ddpg", "DDPGPolicy", "social_wide"),
    # The paper's actor output a = [a_x, a_y] (NetConfig.action_mode "paper") and reward.
    "ego-paper": ("ssw.policies.ddpg", "DDPGPolicy", "ego_paper"),
    "social-paper": ("ssw.policies.ddpg", "DDPGPolicy", "social_paper"),
    # The names of ego-wide / social-wide until session 30 (the same checkpoints).
    "ego-vw": ("ssw.policies.ddpg", "DDPGPolicy", "ego_wide"),
    "social-vw": ("ssw.policies.ddpg", "DDPGPolicy", "social_wide"),
    "greedy": ("ssw.policies.greedy", "GreedyPolicy", None),
    "dwa": ("ssw.policies.dwa", "DWAPolicy", None),
    "cadrl": ("ssw.policies.cadrl", "CADRLPolicy", "cadrl"),
    "straight": ("ssw.policies.straight", "StraightPolicy", None),
    "oracle": ("ssw.policies.oracle", "ClairvoyantPolicy", None),
    "oracle-paper": ("ssw.policies.oracle", "PaperActionClairvoyantPolicy", None),
}
POLICY_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def shipped_checkpoint(name: str) -> Path:
    """Path of a shipped policy's checkpoint, assets/policies/<folder>/policy.pt: the folder of
    registry name ``name`` (``_REGISTRY``); a name without one (a baseline) is its own folder."""
    entry = _REGISTRY.get(name)
    folder = entry[2] if entry is not None and entry[2] is not None else name
    return asset_path("policies", folder, "policy.pt")


def make_policy(name_or_path: str, **kwargs: Any) -> Policy:
    """A Policy by registry name or by DDPG checkpoint path.

    Raises ValueError naming the valid names when ``name_or_path`` is neither, and the
    checkpoint loader's one-line error when a checkpoint is missing or corrupt.
    """
    if name_or_path in _REGISTRY:
        module, cls_name, ckpt = _REGISTRY[name_or_path]
        cls = getattr(importlib.import_module(module), cls_name)
        if ckpt is None:
            policy = cls(**kwargs)
        else:
            policy = cls.load(shipped_checkpoint(name_or_path), **kwargs)
        policy.name = name_or_path
        return policy
    p = Path(name_or_path)
    if p.suffix in (".pt", ".pth") or p.exists():
        from ssw.policies.ddpg import DDPGPolicy

        return DDPGPolicy.load(p, **kwargs)
    raise ValueError(
        f"unknown policy {name_or_path!r}; valid names: {', '.join(POLICY_NAMES)} "
        "(or a path to a .pt checkpoint)"
    )


__all__ = ["POLICY_NAMES", "Policy", "make_policy", "shipped_checkpoint"]
