"""``train``: the domain-randomised training distribution over all the other generators.

Per scene, a kind is drawn with the mixture weights (defaults: 15 % ``empty``, 30 %
``mapless``, 25 % ``crowd``, 30 % ``combined``), then that generator's *config* is itself
drawn at random (ranges below), then the scene, all from the one scene rng:

- empty: room side ~ U(room_size_m).
- mapless: map side ~ U(map_size_m); with ``p_fixed_target`` the Table 1 start/goal; 0-3 ..
  4-14 obstacles of size up to U(0.4, 1.2) m, random shape weights, walls with p ~ U(0, 0.8),
  a corridor with p ~ U(0, 0.4), bound walls with p = 0.5; uniform start heading.
- crowd: scenario uniform over the four; N ~ U{n_pedestrians_min..n_pedestrians_max};
  area side ~ U(area_size_m); walk-ins with p ~ U(0, 0.5), stop-and-go with p ~ U(0, 0.6);
  lateral offset up to U(0, 1) m; uniform start heading.
- combined: the crowd draw with N ~ U{n_pedestrians_min..combined_n_pedestrians_max} and
  1 .. 2-8 obstacles of size up to U(0.3, 0.8) m.

The scene's ``name`` says what was drawn, e.g. ``train/crowd/crowd-towards-9``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssw.scenarios import combined, crowd, empty, mapless
from ssw.scenarios.common import GeneratorError, check_range, choice, integer, uniform
from ssw.scene import Scene

KINDS = ("empty", "mapless", "crowd", "combined")


@dataclass(frozen=True)
class TrainConfig:
    """Configuration of the ``train`` mixture."""

    p_empty: float = 0.15
    """Weight of empty-room scenes."""
    p_mapless: float = 0.30
    """Weight of static-map scenes."""
    p_crowd: float = 0.25
    """Weight of crowd-only scenes."""
    p_combined: float = 0.30
    """Weight of obstacles + crowd scenes."""
    n_pedestrians_min: int = 1
    """Fewest pedestrians in crowd and combined scenes."""
    n_pedestrians_max: int = 14
    """Most pedestrians in crowd scenes."""
    combined_n_pedestrians_max: int = 10
    """Most pedestrians in combined scenes."""
    p_fixed_target: float = 0.1
    """Chance that a mapless scene uses the fixed Table 1 start (0, 0, 0) and goal (5, 0)."""
    room_size_m: tuple[float, float] = (6.0, 10.0)
    """Range of the empty room's side [m]."""
    map_size_m: tuple[float, float] = (8.0, 12.0)
    """Range of the mapless map's side [m]."""
    area_size_m: tuple[float, float] = (4.0, 6.0)
    """Range of the crowd area's side [m]."""
    time_limit_s: float = 25.0
    """Episode time limit [s]."""
    dt: float = 0.05
    """Control step [s]."""


def _obstacles(rng: np.random.Generator, n_min: int, n_max: int, size_max: float, **kw):
    return mapless.ObstacleConfig(
        n_obstacles_min=n_min,
        n_obstacles_max=n_max,
        size_max_m=size_max,
        shape_weights=tuple(float(w) for w in rng.uniform(0.2, 1.0, 3)),
        **kw,
    )


def _crowd_cfg(cfg: TrainConfig, rng: np.random.Generator, n_max: int) -> crowd.CrowdConfig:
    return crowd.CrowdConfig(
        scenario="any",
        n_pedestrians=integer(rng, cfg.n_pedestrians_min, n_max),
        area_size_m=uniform(rng, *cfg.area_size_m),
        lateral_offset_m=uniform(rng, 0.0, 1.0),
        heading_noise_rad=math.pi,
        p_walk_in=uniform(rng, 0.0, 0.5),
        p_stop_and_go=uniform(rng, 0.0, 0.6),
        time_limit_s=cfg.time_limit_s,
        dt=cfg.dt,
    )


#: Draws of the mixture before a generator failure is passed on.
MAX_DRAWS = 10


def generate(cfg: TrainConfig, rng: np.random.Generator) -> Scene:
    """One scene of the training mixture (see the module doc).

    A draw that its generator cannot realise (``GeneratorError``, e.g. a crowd that does not
    fit) is replaced by the next draw from the same rng: a training run must not die of one
    unlucky scene (one did, after 3 h: an empty-room goal that did not fit). Scenes that were
    realised are unchanged by this (same rng stream)."""
    for _ in range(MAX_DRAWS - 1):
        try:
            return _draw(cfg, rng)
        except GeneratorError:
            continue
    return _draw(cfg, rng)  # the last draw's failure is passed on


def _draw(cfg: TrainConfig, rng: np.random.Generator) -> Scene:
    check_range("n_pedestrians", cfg.n_pedestrians_min, cfg.n_pedestrians_max, ge=0)
    check_range("combined_n_pedestrians", cfg.n_pedestrians_min, cfg.combined_n_pedestrians_max)
    weights = (cfg.p_empty, cfg.p_mapless, cfg.p_crowd, cfg.p_combined)
    kind = choice(rng, KINDS, weights)
    if kind == "empty":
        sub = empty.generate(
            empty.EmptyConfig(
                room_size_m=uniform(rng, *cfg.room_size_m),
                time_limit_s=cfg.time_limit_s,
                dt=cfg.dt,
            ),
            rng,
        )
    elif kind == "mapless":
        n_min = integer(rng, 0, 3)
        ob = _obstacles(
            rng,
            n_min,
            integer(rng, max(4, n_min), 14),
            uniform(rng, 0.4, 1.2),
            p_walls=uniform(rng, 0.0, 0.8),
            p_corridor=uniform(rng, 0.0, 0.4),
            p_bound_walls=0.5,
        )
        sub = mapless.generate(
            mapless.MaplessConfig(
                fixed_target=bool(rng.random() < cfg.p_fixed_target),
                map_size_m=uniform(rng, *cfg.map_size_m),
                heading_noise_rad=math.pi,
                obstacles=ob,
                time_limit_s=cfg.time_limit_s,
                dt=cfg.dt,
            ),
            rng,
        )
    elif kind == "crowd":
        sub = crowd.generate(_crowd_cfg(cfg, rng, cfg.n_pedestrians_max), rng)
    else:
        cc = _crowd_cfg(cfg, rng, cfg.combined_n_pedestrians_max)
        ob = _obstacles(
            rng,
            1,
            integer(rng, 2, 8),
            uniform(rng, 0.3, 0.8),
            p_walls=uniform(rng, 0.0, 0.5),
            n_walls_max=2,
            wall_length_max_m=3.0,
            p_corridor=0.1,
            p_bound_walls=0.0,
        )
        sub = combined.generate(combined.CombinedConfig(crowd=cc, obstacles=ob), rng)
    return sub.replace(name=f"train/{kind}/{sub.name}")
