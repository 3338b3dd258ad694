"""ssw.scenarios registry: names, config classes, purity and determinism, config resolution."""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
import pytest

import ssw.scenarios as scenarios
from ssw.config import ConfigError, config_to_dict
from ssw.geometry.shapes import is_convex_ccw
from ssw.scenarios.combined import CombinedConfig
from ssw.scenarios.common import GeneratorError, convex_hull, field_docs
from ssw.scenarios.crowd import CrowdConfig
from ssw.scenarios.mapless import ObstacleConfig
from ssw.seeding import scene_rng


def test_names_and_config_classes():
    assert scenarios.names() == ["empty", "mapless", "crowd", "combined", "train"]
    for name in scenarios.names():
        cls = scenarios.config_class(name)
        assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen
        cls()  # every field has a default
    with pytest.raises(ValueError, match="unknown scenario 'maze'; valid: empty, mapless, crowd"):
        scenarios.generate("maze", 0)
    with pytest.raises(ValueError, match="unknown scenario"):
        scenarios.config_class("maze")


def _all_config_classes() -> list[type]:
    seen, todo = [], [scenarios.config_class(n) for n in scenarios.names()]
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.append(cls)
        hints = typing.get_type_hints(cls)
        todo += [h for h in hints.values() if dataclasses.is_dataclass(h)]
    return seen


@pytest.mark.parametrize("cls", _all_config_classes(), ids=lambda c: c.__name__)
def test_every_config_field_has_a_docstring(cls):
    docs = field_docs(cls)
    missing = [f.name for f in dataclasses.fields(cls) if not docs.get(f.name)]
    assert not missing, f"{cls.__name__}: fields without a docstring: {missing}"


@pytest.mark.parametrize("name", ["empty", "mapless", "crowd", "combined", "train"])
def test_same_name_seed_cfg_gives_the_identical_scene(name):
    for seed in (0, 1, 17, 2_000_000_005):
        a, b = scenarios.generate(name, seed), scenarios.generate(name, seed)
        assert a == b and a.to_json() == b.to_json()
        assert a.seed == seed and a.generator == name
    texts = {scenarios.generate(name, seed).to_json() for seed in range(10)}
    assert len(texts) == 10  # different seeds, different scenes


def test_generators_are_pure_functions_of_the_rng():
    from ssw.scenarios import crowd

    cfg = CrowdConfig(n_pedestrians=5)
    a = crowd.generate(cfg, scene_rng(3))
    np.random.seed(123)  # noqa: NPY002 - the global numpy state must not matter
    b = crowd.generate(cfg, scene_rng(3))
    assert a == b
    assert scenarios.generate("crowd", 3, cfg) == a.replace(seed=3, generator="crowd")
    # generate_with: same thing on a caller's rng
    assert scenarios.generate_with("crowd", scene_rng(3), cfg) == a.replace(generator="crowd")


def test_dict_config_equals_dataclass_config_and_keeps_nested_defaults():
    d = scenarios.generate("combined", 4, {"crowd": {"n_pedestrians": 3}})
    c = scenarios.generate(
        "combined",
        4,
        dataclasses.replace(CombinedConfig(), crowd=CrowdConfig(n_pedestrians=3)),
    )
    assert d == c and len(d.pedestrians) == 3
    resolved = scenarios.resolve_config("combined", {"obstacles": {"n_obstacles_max": 4}})
    # combined's own obstacle defaults survive a partial nested override
    assert resolved.obstacles.p_bound_walls == 0.0 and resolved.obstacles.n_obstacles_max == 4
    assert resolved.obstacles.n_obstacles_min == CombinedConfig().obstacles.n_obstacles_min
    # round trip through the plain-dict view
    full = config_to_dict(CombinedConfig())
    assert scenarios.resolve_config("combined", full) == CombinedConfig()


def test_bad_configs_are_rejected_with_the_key():
    with pytest.raises(ConfigError, match=r"<crowd config>: n_pedestrians: must be an integer"):
        scenarios.generate("crowd", 0, {"n_pedestrians": "many"})
    with pytest.raises(ConfigError, match=r"crowd\.nmae: unknown key"):
        scenarios.generate("combined", 0, {"crowd": {"nmae": 1}})
    with pytest.raises(ConfigError, match=r"p_walk_in: must be finite, got nan"):
        scenarios.generate("crowd", 0, {"p_walk_in": float("nan")})
    with pytest.raises(ValueError, match="config for 'crowd' must be a CrowdConfig"):
        scenarios.generate("crowd", 0, ObstacleConfig())
    with pytest.raises(ValueError, match="scene seed must be an integer >= 0"):
        scenarios.generate("crowd", -1)
    with pytest.raises(ValueError, match="scene seed must be an integer >= 0"):
        scenarios.generate("crowd", 1.5)  # type: ignore[arg-type]


def test_impossible_configs_fail_cleanly():
    with pytest.raises(ValueError, match="room_size_m 2 too small"):
        scenarios.generate("empty", 0, {"room_size_m": 2.0})
    with pytest.raises(GeneratorError, match="crowd: could not place 40 pedestrians"):
        scenarios.generate(
            "crowd",
            0,
            {"n_pedestrians": 40, "radius_min_m": 0.35, "ped_gap_m": 3.0, "max_tries": 2},
        )
    # 150 large obstacles on a 10 m map: never a connected one
    dense = {"n_obstacles_min": 150, "n_obstacles_max": 150, "size_min_m": 0.6, "size_max_m": 0.8}
    with pytest.raises(GeneratorError, match="mapless: no connected map in 3 tries"):
        scenarios.generate("mapless", 0, {"max_tries": 3, "obstacles": dense})


def test_convex_hull_is_strict_and_ccw():
    pts = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [1, 1], [0, 2], [0, 1]], dtype=float)
    hull = convex_hull(pts)
    np.testing.assert_array_equal(hull, [[0, 0], [2, 0], [2, 2], [0, 2]])
    assert is_convex_ccw(hull)
    rng = np.random.default_rng(0)
    for _ in range(100):
        h = convex_hull(rng.uniform(-1, 1, (int(rng.integers(3, 9)), 2)))
        assert len(h) < 3 or is_convex_ccw(h)


def test_scenes_do_not_depend_on_the_process():
    """Same JSON text in fresh interpreters with different hash seeds (no set-order leaks)."""
    import hashlib
    import os
    import subprocess
    import sys

    code = (
        "import hashlib, ssw.scenarios as s;"
        "print(hashlib.sha256(''.join(s.generate(n, k).to_json() for n in s.names()"
        " for k in (0, 5)).encode()).hexdigest())"
    )
    here = "".join(scenarios.generate(n, k).to_json() for n in scenarios.names() for k in (0, 5))
    want = hashlib.sha256(here.encode()).hexdigest()
    for hash_seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        p = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300
        )
        assert p.returncode == 0, p.stderr
        assert p.stdout.strip() == want
