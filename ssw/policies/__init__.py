"""Policies behind one protocol (``ssw.policies.base.Policy``) and a registry by name.

``make_policy("ego")`` loads the shipped ego checkpoint; ``make_policy("path/to/ckpt.pt")`` loads
any DDPG checkpoint; baselines by name. Heavy imports (torch) happen only for learned policies.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from ssw.assets import asset_path
from ssw.policies.base import Policy

#: name -> (module, class, shipped checkpoint folder under assets/policies or None)
_REGISTRY: dict[str, tuple[str, str, str | None]] = {
    "ego": ("ssw.policies.ddpg", "DDPGPolicy", "ego"),
    "social": ("ssw.policies.ddpg", "DDPGPolicy", "social"),
    # A departure from the paper: the actor outputs (v, omega) (NetConfig.action_mode "vw").
    "ego-vw": ("ssw.policies.ddpg", "DDPGPolicy", "ego_vw"),
    # ... and its social fine-tune, with R_s at 5x the paper's scale (env.reward_cfg).
    "social-vw": ("ssw.policies.ddpg", "DDPGPolicy", "social_vw"),
    "greedy": ("ssw.policies.greedy", "GreedyPolicy", None),
    "dwa": ("ssw.policies.dwa", "DWAPolicy", None),
    "cadrl": ("ssw.policies.cadrl", "CADRLPolicy", "cadrl"),
    "straight": ("ssw.policies.straight", "StraightPolicy", None),
    "oracle": ("ssw.policies.oracle", "ClairvoyantPolicy", None),
    "oracle-paper": ("ssw.policies.oracle", "PaperActionClairvoyantPolicy", None),
}
POLICY_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def shipped_checkpoint(name: str) -> Path:
    """Path of a shipped policy's checkpoint (assets/policies/<name>/policy.pt)."""
    return asset_path("policies", name, "policy.pt")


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
            policy = cls.load(shipped_checkpoint(ckpt), **kwargs)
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
