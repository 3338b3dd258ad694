"""ssw.config: strict frozen-dataclass loading from dicts, JSON and TOML."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Literal

import pytest

from ssw.config import ConfigError, config_from_dict, config_to_dict, load_config


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0
    steps: int = 3


@dataclass(frozen=True)
class Outer:
    name: str
    rate_hz: float = 20.0
    enabled: bool = True
    mode: Literal["ego", "social"] = "ego"
    scale: float | None = None
    pair: tuple[float, float] = (1.0, 2.0)
    many: tuple[int, ...] = ()
    names: list[str] = field(default_factory=list)
    inner: Inner = field(default_factory=Inner)


def test_full_load_with_types_converted():
    cfg = config_from_dict(
        Outer,
        {
            "name": "a",
            "rate_hz": 10,
            "enabled": False,
            "mode": "social",
            "scale": 2,
            "pair": [3, 4.5],
            "many": [1, 2, 3],
            "names": ["x", "y"],
            "inner": {"gain": 0.5},
        },
    )
    assert cfg == Outer(
        name="a",
        rate_hz=10.0,
        enabled=False,
        mode="social",
        scale=2.0,
        pair=(3.0, 4.5),
        many=(1, 2, 3),
        names=["x", "y"],
        inner=Inner(gain=0.5, steps=3),
    )
    assert type(cfg.rate_hz) is float and type(cfg.pair[0]) is float
    assert config_from_dict(Outer, {"name": "b"}) == Outer(name="b")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({}, "src.json: name: missing key"),
        ({"name": "a", "nmae": 1}, "src.json: nmae: unknown key (valid: enabled, inner, many"),
        ({"name": 3}, "src.json: name: must be a string, got int"),
        ({"name": "a", "rate_hz": "fast"}, "src.json: rate_hz: must be a number, got str"),
        ({"name": "a", "rate_hz": True}, "src.json: rate_hz: must be a number, got bool"),
        ({"name": "a", "rate_hz": float("nan")}, "src.json: rate_hz: must be finite, got nan"),
        ({"name": "a", "rate_hz": float("-inf")}, "src.json: rate_hz: must be finite, got -inf"),
        ({"name": "a", "rate_hz": 10**400}, "src.json: rate_hz: must be finite"),
        ({"name": "a", "enabled": 1}, "src.json: enabled: must be true or false, got int"),
        (
            {"name": "a", "mode": "both"},
            "src.json: mode: must be one of 'ego', 'social'; got 'both'",
        ),
        ({"name": "a", "scale": "x"}, "src.json: scale: must be a number, got str"),
        ({"name": "a", "pair": [1]}, "src.json: pair: must have 2 items, got 1"),
        ({"name": "a", "pair": 1.0}, "src.json: pair: must be a list, got float"),
        ({"name": "a", "many": [1, 2.5]}, "src.json: many[1]: must be an integer, got float"),
        ({"name": "a", "names": ["x", 2]}, "src.json: names[1]: must be a string, got int"),
        ({"name": "a", "inner": {"gian": 1}}, "src.json: inner.gian: unknown key"),
        ({"name": "a", "inner": {"steps": 1.0}}, "src.json: inner.steps: must be an integer"),
        ({"name": "a", "inner": 5}, "src.json: inner: must be a table/object"),
    ],
)
def test_bad_configs_are_rejected_naming_key_and_source(data, message):
    with pytest.raises(ConfigError) as e:
        config_from_dict(Outer, data, "src.json")
    assert str(e.value).startswith(message), str(e.value)
    assert "\n" not in str(e.value)


def test_optional_accepts_none():
    assert config_from_dict(Outer, {"name": "a", "scale": None}).scale is None


def test_load_json_and_toml_files(tmp_path):
    j = tmp_path / "c.json"
    j.write_text(json.dumps({"name": "j", "inner": {"steps": 7}}))
    assert load_config(Outer, j) == Outer(name="j", inner=Inner(steps=7))
    t = tmp_path / "c.toml"
    t.write_text('name = "t"\nrate_hz = 40\npair = [0.5, 1]\n[inner]\ngain = 2.5\n')
    assert load_config(Outer, t) == Outer(
        name="t", rate_hz=40.0, pair=(0.5, 1.0), inner=Inner(gain=2.5)
    )


def test_load_errors_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match=r"nope\.json: no such file$"):
        load_config(Outer, tmp_path / "nope.json")
    with pytest.raises(ConfigError, match=r": cannot read"):
        load_config(Outer, tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ConfigError, match=r"bad\.toml: cannot parse"):
        load_config(Outer, bad)
    badj = tmp_path / "bad.json"
    badj.write_text('{"name": "a", "rate_hz": NaN}')
    with pytest.raises(ConfigError, match=r"bad\.json: rate_hz: must be finite, got nan"):
        load_config(Outer, badj)
    unknown = tmp_path / "u.json"
    unknown.write_text('{"name": "a", "extra": 1}')
    with pytest.raises(ConfigError, match=r"u\.json: extra: unknown key"):
        load_config(Outer, unknown)


def test_config_to_dict_round_trips():
    cfg = Outer(name="r", pair=(0.25, 0.5), many=(4,), inner=Inner(gain=3.0))
    d = config_to_dict(cfg)
    assert d["pair"] == [0.25, 0.5] and d["inner"] == {"gain": 3.0, "steps": 3}
    json.dumps(d)
    assert config_from_dict(Outer, d) == cfg


def test_configs_are_frozen():
    cfg = Outer(name="f")
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.name = "g"  # type: ignore[misc]
