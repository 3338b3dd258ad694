"""Shape tests for the Scene's obstacles: convexity, outlines, signed distances. numpy only.

Every static obstacle reduces to two primitive kinds that the laser, the collision tests and
the ORCA obstacle lines share:
- discs (``circles``: (M, 3) rows of cx, cy, r), from ``Circle``;
- convex polygons (CCW vertex arrays), from ``Box``, ``Polygon`` and thick ``Wall``; an ideal
  (thickness 0) wall is a 2-vertex polygon, i.e. a segment, as in RVO2.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ssw.scene import Box, Circle, Obstacle, Polygon, Wall


def is_convex_ccw(vertices: Sequence[Sequence[float]], eps: float = 1e-12) -> bool:
    """True if the polygon is strictly convex, counter-clockwise and has >= 3 distinct vertices."""
    v = np.asarray(vertices, dtype=float)
    n = len(v)
    if n < 3 or not np.all(np.isfinite(v)):
        return False
    e = np.roll(v, -1, axis=0) - v
    if np.any(np.hypot(e[:, 0], e[:, 1]) <= eps):
        return False
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    if not np.all(cross > eps):
        return False
    # Strictly convex with all left turns: also require a single winding (total turn = 2*pi).
    ang = np.arctan2(e[:, 1], e[:, 0])
    turn = np.mod(np.diff(np.append(ang, ang[0])), 2 * np.pi)
    return bool(abs(turn.sum() - 2 * np.pi) < 1e-6)


def box_vertices(center: Sequence[float], size: Sequence[float], yaw: float) -> np.ndarray:
    """CCW corners (4, 2) of an oriented box."""
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    local = np.array([[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.asarray(center, dtype=float)


def wall_vertices(start: Sequence[float], end: Sequence[float], thickness: float) -> np.ndarray:
    """CCW outline of a thick wall (4, 2), or the segment itself (2, 2) for thickness 0."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    if thickness <= 0:
        return np.stack([a, b])
    d = b - a
    n = np.array([-d[1], d[0]]) / np.hypot(*d) * (0.5 * thickness)
    return np.stack([a - n, b - n, b + n, a + n])


def obstacle_outline(ob: Obstacle) -> np.ndarray | None:
    """CCW vertex array of a polygonal obstacle; None for a circle."""
    if isinstance(ob, Circle):
        return None
    if isinstance(ob, Box):
        return box_vertices(ob.center, ob.size, ob.yaw)
    if isinstance(ob, Polygon):
        return np.asarray(ob.vertices, dtype=float)
    if isinstance(ob, Wall):
        return wall_vertices(ob.start, ob.end, ob.thickness)
    raise TypeError(f"unknown obstacle {type(ob).__name__}")


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (P, 2) to segments a-b (K, 2) -> (P, K)."""
    ab = b - a  # (K, 2)
    ap = p[:, None, :] - a[None, :, :]  # (P, K, 2)
    denom = np.maximum((ab * ab).sum(-1), 1e-300)
    t = np.clip((ap * ab[None]).sum(-1) / denom, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.hypot(*(p[:, None, :] - closest).transpose(2, 0, 1))


def polygon_signed_distance(points: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Signed distance from points (P, 2) to a convex CCW polygon (negative inside) -> (P,).

    A 2-vertex 'polygon' is a segment: distance >= 0, 0 on it.
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    a = verts
    b = np.roll(verts, -1, axis=0)
    if len(verts) == 2:
        return _segment_distance(points, a[:1], a[1:])[:, 0]
    d = _segment_distance(points, a, b).min(axis=1)
    e = b - a
    rel = points[:, None, :] - a[None]
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    inside = np.all(cross >= 0.0, axis=1)
    return np.where(inside, -d, d)


def _outline_list(ob: Obstacle) -> list[tuple[float, float]]:
    """``obstacle_outline`` in plain Python (the single-point path below avoids numpy)."""
    if isinstance(ob, Box):
        hx, hy = 0.5 * ob.size[0], 0.5 * ob.size[1]
        c, s = math.cos(ob.yaw), math.sin(ob.yaw)
        cx, cy = ob.center
        return [
            (cx + lx * c - ly * s, cy + lx * s + ly * c)
            for lx, ly in ((hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy))
        ]
    if isinstance(ob, Polygon):
        return [(float(x), float(y)) for x, y in ob.vertices]
    if isinstance(ob, Wall):
        (ax, ay), (bx, by) = ob.start, ob.end
        if ob.thickness <= 0:
            return [(ax, ay), (bx, by)]
        dx, dy = bx - ax, by - ay
        k = 0.5 * ob.thickness / math.hypot(dx, dy)
        nx, ny = -dy * k, dx * k
        return [(ax - nx, ay - ny), (bx - nx, by - ny), (bx + nx, by + ny), (ax + nx, ay + ny)]
    raise TypeError(f"unknown obstacle {type(ob).__name__}")


def _point_polygon_distance(px: float, py: float, verts: list[tuple[float, float]]) -> float:
    """Scalar twin of ``polygon_signed_distance`` for one point (same inside rule)."""
    n = len(verts)
    edges = (
        [(verts[0], verts[1])] if n == 2 else list(zip(verts, verts[1:] + verts[:1], strict=True))
    )
    best = math.inf
    inside = n > 2
    for (ax, ay), (bx, by) in edges:
        ex, ey = bx - ax, by - ay
        rx, ry = px - ax, py - ay
        if ex * ry - ey * rx < 0.0:
            inside = False
        t = min(1.0, max(0.0, (rx * ex + ry * ey) / max(ex * ex + ey * ey, 1e-300)))
        best = min(best, math.hypot(rx - t * ex, ry - t * ey))
    return -best if inside else best


def point_obstacle_distance(point: Sequence[float], ob: Obstacle) -> float:
    """Signed distance [m] from a point to an obstacle's boundary (negative inside)."""
    px, py = float(point[0]), float(point[1])
    if isinstance(ob, Circle):
        return math.hypot(px - ob.center[0], py - ob.center[1]) - ob.radius
    return _point_polygon_distance(px, py, _outline_list(ob))


_CHUNK = 1024  # points per vectorised signed-distance batch


@dataclass(frozen=True)
class StaticMap:
    """The static obstacles of a Scene as primitive arrays (shared by laser, collisions, ORCA).

    circles: (M, 3) cx, cy, r. polygons: list of CCW vertex arrays.
    segments: (K, 4) x0, y0, x1, y1 of every polygon edge (for ray casting and clearance).
    seg_poly: (K,) index of the polygon each edge belongs to.
    """

    circles: np.ndarray
    polygons: tuple[np.ndarray, ...]
    segments: np.ndarray
    seg_poly: np.ndarray

    @classmethod
    def from_obstacles(cls, obstacles: Sequence[Obstacle]) -> StaticMap:
        circles = [(o.center[0], o.center[1], o.radius) for o in obstacles if isinstance(o, Circle)]
        polys = tuple(v for o in obstacles if (v := obstacle_outline(o)) is not None)
        segs, owner = [], []
        for i, v in enumerate(polys):
            if len(v) == 2:
                segs.append(np.concatenate([v[0], v[1]]))
                owner.append(i)
                continue
            for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
                segs.append(np.concatenate([a, b]))
                owner.append(i)
        return cls(
            circles=np.asarray(circles, dtype=float).reshape(-1, 3),
            polygons=polys,
            segments=np.asarray(segs, dtype=float).reshape(-1, 4),
            seg_poly=np.asarray(owner, dtype=np.int64),
        )

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] from points (P, 2) to the nearest obstacle (negative inside).

        +inf where there are no obstacles.
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
        if len(points) > _CHUNK:  # bounded temporaries: (chunk, edges) arrays stay in cache
            return np.concatenate(
                [
                    self.signed_distance(points[i : i + _CHUNK])
                    for i in range(0, len(points), _CHUNK)
                ]
            )
        best = np.full(len(points), np.inf)
        if len(self.circles):
            dc = (
                np.hypot(
                    points[:, None, 0] - self.circles[None, :, 0],
                    points[:, None, 1] - self.circles[None, :, 1],
                )
                - self.circles[None, :, 2]
            )
            best = np.minimum(best, dc.min(axis=1))
        if not self.polygons:
            return best
        groups = self._edge_groups
        if groups is None:  # hand-built map whose edges are not grouped by polygon
            for v in self.polygons:
                best = np.minimum(best, polygon_signed_distance(points, v))
            return best
        # All edges at once: distance to each polygon = min over its edges; inside = left of
        # all its edges (as in polygon_signed_distance); 2-vertex polygons are never inside.
        starts, solid = groups
        a, b = self.segments[:, :2], self.segments[:, 2:]
        d = np.minimum.reduceat(_segment_distance(points, a, b), starts, axis=1)
        e = b - a
        cross = e[None, :, 0] * (points[:, None, 1] - a[None, :, 1]) - e[None, :, 1] * (
            points[:, None, 0] - a[None, :, 0]
        )
        inside = (np.minimum.reduceat(cross, starts, axis=1) >= 0.0) & solid[None, :]
        return np.minimum(best, np.where(inside, -d, d).min(axis=1))

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Distance [m] from segments a-b ((L, 2) each) to the nearest obstacle -> (L,).

        0 where a segment touches, crosses or lies inside an obstacle; +inf without obstacles.
        Exact (segment-segment and segment-disc distances), no sampling.
        """
        a = np.atleast_2d(np.asarray(a, dtype=float))
        b = np.atleast_2d(np.asarray(b, dtype=float))
        best = np.full(len(a), np.inf)
        if len(self.circles):
            c = self.circles
            d = _segment_distance(c[:, :2], a, b) - c[:, 2:3]  # (M, L)
            best = np.minimum(best, d.min(axis=0))
        if len(self.segments):
            p, q = self.segments[:, :2], self.segments[:, 2:]
            d = np.minimum(
                np.minimum(_segment_distance(a, p, q), _segment_distance(b, p, q)),
                np.minimum(_segment_distance(p, a, b), _segment_distance(q, a, b)).T,
            )  # (L, K): endpoint distances
            e, f = b - a, q - p

            def cross(u, v):
                return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

            o1 = cross(e[:, None], p[None] - a[:, None])
            o2 = cross(e[:, None], q[None] - a[:, None])
            o3 = cross(f[None], a[:, None] - p[None])
            o4 = cross(f[None], b[:, None] - p[None])
            crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
            d = np.where(crossing, 0.0, d).min(axis=1)
            # a segment wholly inside a polygon crosses no edge: its endpoints tell
            inside = self.signed_distance(a) < 0
            best = np.minimum(best, np.where(inside, 0.0, d))
        return np.maximum(best, 0.0)

    @functools.cached_property
    def _edge_groups(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(first edge index of each polygon, polygon has >= 3 vertices), or None if the edges
        in ``segments`` are not contiguous per polygon in order."""
        owner = np.asarray(self.seg_poly)
        n = len(self.polygons)
        counts = np.array([1 if len(v) == 2 else len(v) for v in self.polygons])
        if len(owner) != counts.sum() or not np.array_equal(owner, np.repeat(np.arange(n), counts)):
            return None
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        return starts, counts > 1
