"""Helpers shared by the scenario generators: sampling, geometry, config docs.

Every generator is a pure function ``generate(cfg, rng) -> Scene``: all randomness comes from
the ``np.random.Generator`` it is handed, and every number that goes into a Scene is a plain
Python float, so the same (cfg, seed) gives the identical Scene and the identical JSON text.
"""

from __future__ import annotations

import ast
import functools
import inspect
import math
import textwrap
from collections.abc import Sequence

import numpy as np

from ssw.geometry.shapes import point_obstacle_distance
from ssw.scene import Obstacle


class GeneratorError(RuntimeError):
    """A generator could not produce a valid scene within its ``max_tries`` (config too tight)."""


def robot_radius(radius_m: float | None) -> float:
    """``radius_m`` if given, else the Jackal's footprint radius r_i from its URDF [m]."""
    if radius_m is not None:
        return float(radius_m)
    from ssw.robot import jackal

    return float(jackal().radius_m)


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    """One draw from U[lo, hi) as a Python float (lo == hi gives lo)."""
    return float(lo + (hi - lo) * rng.random())


def integer(rng: np.random.Generator, lo: int, hi: int) -> int:
    """One draw from the integers lo..hi inclusive."""
    return int(rng.integers(lo, hi + 1))


def choice(
    rng: np.random.Generator, options: Sequence[str], weights: Sequence[float] | None = None
):
    """One of ``options`` (with optional non-negative weights)."""
    if weights is None:
        return options[int(rng.integers(len(options)))]
    w = np.asarray(weights, dtype=float)
    if w.shape != (len(options),) or np.any(w < 0) or not w.sum() > 0:
        raise ValueError(f"weights {list(weights)} must be {len(options)} non-negative numbers")
    return options[int(rng.choice(len(options), p=w / w.sum()))]


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return float((a + math.pi) % (2.0 * math.pi) - math.pi)


def xy(p: Sequence[float]) -> tuple[float, float]:
    """A point as a tuple of two Python floats."""
    return (float(p[0]), float(p[1]))


def check_range(name: str, lo: float, hi: float, *, ge: float | None = None) -> None:
    """ValueError unless lo <= hi (and lo >= ge): config sanity, named like the config fields."""
    if not lo <= hi:
        raise ValueError(f"{name}: min {lo:g} must be <= max {hi:g}")
    if ge is not None and lo < ge:
        raise ValueError(f"{name}: min must be >= {ge:g}, got {lo:g}")


def clearance_to(obstacles: Sequence[Obstacle], point: Sequence[float]) -> float:
    """Signed distance [m] from a point to the nearest obstacle (+inf without obstacles)."""
    return min((point_obstacle_distance(point, ob) for ob in obstacles), default=math.inf)


def convex_hull(points: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Strictly convex counter-clockwise hull (Andrew's monotone chain) of (P, 2) points.

    Collinear points are dropped (turns with cross product <= eps), so the result passes
    ``ssw.geometry.shapes.is_convex_ccw`` whenever it has >= 3 vertices.
    """
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float)})
    if len(pts) < 3:
        return np.asarray(pts, dtype=float).reshape(-1, 2)

    def cross(o, a, b) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= eps:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= eps:
            upper.pop()
        upper.append(p)
    return np.asarray(lower[:-1] + upper[:-1], dtype=float)


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """The docstring written under each field of a config dataclass (attribute docstrings)."""
    src = textwrap.dedent(inspect.getsource(cls))
    body = ast.parse(src).body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for stmt, nxt in zip(body, body[1:], strict=False):
        if (
            isinstance(stmt, ast.AnnAssign)
            and isinstance(stmt.target, ast.Name)
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
            and isinstance(nxt.value.value, str)
        ):
            docs[stmt.target.id] = " ".join(nxt.value.value.split())
    return docs
