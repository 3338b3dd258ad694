"""Typed, frozen config dataclasses loaded strictly from dicts, JSON or TOML files.

Use ``config_from_dict(Cls, data, source)``: unknown or missing keys, wrong types and NaN/inf
are rejected with a one-line ``ConfigError`` naming the key and the source file. Fields with a
default may be omitted. Nested dataclass fields take nested tables/objects.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10 (requires-python >= 3.10)
    tomllib = None  # type: ignore[assignment]

T = TypeVar("T")


class ConfigError(ValueError):
    """A malformed config; one-line message ``<source>: <key>: <problem>``.

    Control characters from the input (e.g. a newline in an unknown key) are escaped.
    """

    def __init__(self, message: str) -> None:
        if not message.isprintable():
            message = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)
        super().__init__(message)


def _check(tp: Any, v: Any, key: str, source: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    fail = lambda msg: ConfigError(f"{source}: {key}: {msg}")  # noqa: E731
    if tp is Any:
        return v
    if origin in (typing.Union, types.UnionType):
        if v is None and type(None) in args:
            return None
        errs = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _check(a, v, key, source)
            except ConfigError as e:
                errs.append(str(e))
        if len(errs) == 1:  # Optional[X]: X's own message is the clearer one
            raise ConfigError(errs[0])
        raise fail(f"wrong type {type(v).__name__}")
    if origin is typing.Literal:
        if v not in args:
            raise fail(f"must be one of {', '.join(map(repr, args))}; got {v!r}")
        return v
    if dataclasses.is_dataclass(tp):
        return config_from_dict(tp, v, source, prefix=f"{key}.")
    if origin in (tuple, list):
        if not isinstance(v, list | tuple):
            raise fail(f"must be a list, got {type(v).__name__}")
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            return tuple(_check(args[0], x, f"{key}[{i}]", source) for i, x in enumerate(v))
        if origin is tuple and args:
            if len(v) != len(args):
                raise fail(f"must have {len(args)} items, got {len(v)}")
            return tuple(
                _check(a, x, f"{key}[{i}]", source)
                for i, (a, x) in enumerate(zip(args, v, strict=True))
            )
        items = [_check(args[0], x, f"{key}[{i}]", source) if args else x for i, x in enumerate(v)]
        return items if origin is list else tuple(items)
    if origin is dict:
        if not isinstance(v, dict):
            raise fail(f"must be a table, got {type(v).__name__}")
        return dict(v)
    if tp is bool:
        if not isinstance(v, bool):
            raise fail(f"must be true or false, got {type(v).__name__}")
        return v
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise fail(f"must be an integer, got {type(v).__name__}")
        return v
    if tp is float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise fail(f"must be a number, got {type(v).__name__}")
        try:
            f = float(v)
        except OverflowError:
            raise fail("must be finite, got an integer too large for a float") from None
        if not math.isfinite(f):
            raise fail(f"must be finite, got {f}")
        return f
    if tp is str:
        if not isinstance(v, str):
            raise fail(f"must be a string, got {type(v).__name__}")
        return v
    return v


def config_from_dict(cls: type[T], data: Any, source: str = "<config>", prefix: str = "") -> T:
    """Build dataclass ``cls`` from ``data`` strictly (see module doc)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {prefix.rstrip('.') or '<root>'}: must be a table/object")
    hints = typing.get_type_hints(cls)
    flds = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    for k in data:
        if k not in flds:
            raise ConfigError(
                f"{source}: {prefix}{k}: unknown key (valid: {', '.join(sorted(flds))})"
            )
    kwargs = {}
    for name, f in flds.items():
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{source}: {prefix}{name}: missing key")
            continue
        kwargs[name] = _check(hints[name], data[name], f"{prefix}{name}", source)
    return cls(**kwargs)


def load_config(cls: type[T], path: str | os.PathLike[str]) -> T:
    """Load ``cls`` from a .json or .toml file."""
    source = str(path)
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file") from None
    except OSError as e:
        raise ConfigError(f"{source}: cannot read: {e.strerror or e}") from None
    try:
        if p.suffix == ".toml":
            if tomllib is None:  # pragma: no cover
                raise ConfigError(f"{source}: reading TOML needs Python >= 3.11; use JSON")
            data = tomllib.loads(raw.decode("utf-8"))
        else:
            data = json.loads(raw.decode("utf-8"))
    except ConfigError:
        raise
    except (ValueError, UnicodeDecodeError, RecursionError) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ConfigError(f"{source}: cannot parse: {msg}") from None
    return config_from_dict(cls, data, source)


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """Plain-dict view (tuples become lists) for writing the resolved config."""
    return json.loads(json.dumps(dataclasses.asdict(cfg)))
