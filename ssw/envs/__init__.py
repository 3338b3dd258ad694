"""Gymnasium environments of the paper's tasks (DESIGN.md §1, contracts.md).

Importing this module registers:

=================  ==========  ====================================================
id                 generator   task
=================  ==========  ====================================================
ssw/Empty-v0       empty       open floor, goal only (sanity checks)
ssw/Mapless-v0     mapless     (1) mapless path planning among static obstacles
ssw/Crowd-v0       crowd       (2) navigation among dynamic crowds
ssw/Combined-v0    combined    (3) both combined
ssw/Train-v0       train       the training distribution
=================  ==========  ====================================================

Keyword arguments (``gymnasium.make(id, **kwargs)``): ``reward="ego"|"social"``,
``action_mode="paper"|"vw"``, ``generator_cfg=...``, ``n_beams=216``, ``split="train"``,
``backend="2d"|"bullet"``, ``render_mode="rgb_array"`` and the rest of ``NavEnv``'s arguments.
Neither torch nor pybullet is imported here (``backend="bullet"`` imports it on demand).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from ssw.envs.nav_env import BackendUnavailableError, NavEnv, make_world

#: Registered env id -> scenario generator name.
ENV_IDS: dict[str, str] = {
    "ssw/Empty-v0": "empty",
    "ssw/Mapless-v0": "mapless",
    "ssw/Crowd-v0": "crowd",
    "ssw/Combined-v0": "combined",
    "ssw/Train-v0": "train",
}

for _env_id, _generator in ENV_IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="ssw.envs.nav_env:NavEnv",
            kwargs={"generator": _generator},
        )

__all__ = ["ENV_IDS", "BackendUnavailableError", "NavEnv", "make_world"]
