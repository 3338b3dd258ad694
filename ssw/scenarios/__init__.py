"""Scenario generators: an explicit registry of pure ``generate(cfg, rng) -> Scene`` functions.

``generate(name, seed, cfg)`` is the entry point: it resolves the config (a dataclass, a dict
loaded strictly with ``ssw.config``, or None for the defaults), draws the scene from
``ssw.seeding.scene_rng(seed)``, records ``seed`` and ``generator`` in it and validates it, so
the same (name, seed, cfg) always gives the identical Scene. Scene seeds for the train / val /
test splits come from ``ssw.seeding.split_seed``.

=========  ==========================================================================
empty      an empty room, random heading, goal 3-6 m away            (ssw.scenarios.empty)
mapless    random static maps with a reachable goal (task 1)          (ssw.scenarios.mapless)
crowd      crossing / towards / ahead / random crowds (task 2)       (ssw.scenarios.crowd)
combined   static obstacles + a crowd (task 3)                        (ssw.scenarios.combined)
train      the domain-randomised training mixture of all of the above (ssw.scenarios.train)
=========  ==========================================================================
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ssw.config import config_from_dict, config_to_dict
from ssw.scenarios import combined, crowd, empty, mapless, train
from ssw.scenarios.common import GeneratorError
from ssw.scene import Scene, validate_scene
from ssw.seeding import scene_rng

__all__ = [
    "GeneratorError",
    "config_class",
    "generate",
    "generate_with",
    "merge_config_dict",
    "names",
    "resolve_config",
]

#: name -> (config dataclass, generate(cfg, rng) -> Scene)
_REGISTRY: dict[str, tuple[type, Callable[[Any, np.random.Generator], Scene]]] = {
    "empty": (empty.EmptyConfig, empty.generate),
    "mapless": (mapless.MaplessConfig, mapless.generate),
    "crowd": (crowd.CrowdConfig, crowd.generate),
    "combined": (combined.CombinedConfig, combined.generate),
    "train": (train.TrainConfig, train.generate),
}


def names() -> list[str]:
    """The registered generator names."""
    return list(_REGISTRY)


def _entry(name: str) -> tuple[type, Callable[[Any, np.random.Generator], Scene]]:
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown scenario {name!r}; valid: {', '.join(_REGISTRY)}") from None


def config_class(name: str) -> type:
    """The frozen config dataclass of generator ``name``."""
    return _entry(name)[0]


def merge_config_dict(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` on top of ``base``, recursing into nested tables (neither is modified)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = (
            merge_config_dict(base[k], v)
            if isinstance(v, dict) and isinstance(base.get(k), dict)
            else v
        )
    return out


def resolve_config(name: str, cfg: Any = None, source: str | None = None) -> Any:
    """``cfg`` as an instance of ``config_class(name)``: None -> defaults; a dict -> its keys
    on top of the defaults (nested tables too), loaded strictly with ``ssw.config`` (unknown
    keys, wrong types, NaN rejected with a message naming the key); an instance -> itself."""
    cls = config_class(name)
    if cfg is None:
        return cls()
    if isinstance(cfg, cls):
        return cfg
    if isinstance(cfg, dict):
        return config_from_dict(
            cls, merge_config_dict(config_to_dict(cls()), cfg), source or f"<{name} config>"
        )
    raise ValueError(
        f"config for {name!r} must be a {cls.__name__}, a dict or None, got {type(cfg).__name__}"
    )


def generate_with(name: str, rng: np.random.Generator, cfg: Any = None) -> Scene:
    """Generator ``name`` on a caller's rng (seed left 0); validated."""
    _, fn = _entry(name)
    scene = fn(resolve_config(name, cfg), rng).replace(generator=name)
    validate_scene(scene, f"<{name}>")
    return scene


def generate(name: str, seed: int, cfg: Any = None) -> Scene:
    """Scene ``seed`` of generator ``name``: pure, validated, with seed and generator recorded."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"scene seed must be an integer >= 0, got {seed!r}")
    _, fn = _entry(name)
    scene = fn(resolve_config(name, cfg), scene_rng(int(seed)))
    scene = scene.replace(seed=int(seed), generator=name)
    validate_scene(scene, f"<{name} seed {int(seed)}>")
    return scene
