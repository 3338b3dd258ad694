"""Is the goal reachable from the start for a disc robot? An occupancy grid and a BFS.

The grid marks a cell blocked when its centre is closer than ``radius_m`` to an obstacle
(signed distances from ``ssw.geometry.shapes``), i.e. the configuration space of a disc of
that radius, or when the disc would leave the scene bounds. Start and goal are connected when
a 4-connected path of free cells joins the cells that contain them (4-connectivity cannot
slip diagonally between two blocked cells, so it errs on the side of "not connected").

Cost: only the cells inside each obstacle's inflated bounding box are evaluated, and a
straight start-goal segment that is clear of everything skips the grid altogether.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from ssw.geometry.shapes import StaticMap, polygon_signed_distance


@dataclass(frozen=True)
class OccupancyGrid:
    """free[i, j] is the cell with centre (x0 + (j + 0.5) cell_m, y0 + (i + 0.5) cell_m)."""

    free: np.ndarray  # (H, W) bool
    origin: tuple[float, float]  # (x0, y0) lower-left corner [m]
    cell_m: float

    def cell_of(self, point: Sequence[float]) -> tuple[int, int] | None:
        """(row, col) of the cell containing ``point``; None outside the grid."""
        j = math.floor((point[0] - self.origin[0]) / self.cell_m)
        i = math.floor((point[1] - self.origin[1]) / self.cell_m)
        h, w = self.free.shape
        return (i, j) if 0 <= i < h and 0 <= j < w else None


def occupancy_grid(
    static_map: StaticMap,
    bounds: Sequence[float],
    radius_m: float,
    cell_m: float = 0.05,
) -> OccupancyGrid:
    """Free cells for a disc of ``radius_m`` inside ``bounds`` (xmin, ymin, xmax, ymax)."""
    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    w = max(1, math.ceil((xmax - xmin) / cell_m))
    h = max(1, math.ceil((ymax - ymin) / cell_m))
    xs = xmin + (np.arange(w) + 0.5) * cell_m
    ys = ymin + (np.arange(h) + 0.5) * cell_m
    free = np.ones((h, w), dtype=bool)
    # The disc must stay inside the bounds.
    free[:, (xs < xmin + radius_m) | (xs > xmax - radius_m)] = False
    free[(ys < ymin + radius_m) | (ys > ymax - radius_m), :] = False

    def window(lo_x: float, lo_y: float, hi_x: float, hi_y: float):
        j0, j1 = np.searchsorted(xs, lo_x - radius_m), np.searchsorted(xs, hi_x + radius_m)
        i0, i1 = np.searchsorted(ys, lo_y - radius_m), np.searchsorted(ys, hi_y + radius_m)
        return slice(i0, i1), slice(j0, j1)

    for cx, cy, r in static_map.circles:
        si, sj = window(cx - r, cy - r, cx + r, cy + r)
        if si.start < si.stop and sj.start < sj.stop:
            dx = xs[sj][None, :] - cx
            dy = ys[si][:, None] - cy
            free[si, sj] &= np.hypot(dx, dy) - r >= radius_m
    for verts in static_map.polygons:
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        si, sj = window(lo[0], lo[1], hi[0], hi[1])
        if si.start < si.stop and sj.start < sj.stop:
            gx, gy = np.meshgrid(xs[sj], ys[si])
            pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
            d = polygon_signed_distance(pts, verts).reshape(gx.shape)
            free[si, sj] &= d >= radius_m
    return OccupancyGrid(free=free, origin=(xmin, ymin), cell_m=float(cell_m))


@njit(cache=True)
def _connected(free: np.ndarray, si: int, sj: int, gi: int, gj: int) -> bool:  # pragma: no cover
    h, w = free.shape
    seen = np.zeros((h, w), dtype=np.bool_)
    queue = np.empty(h * w, dtype=np.int64)
    head, tail = 0, 1
    queue[0] = si * w + sj
    seen[si, sj] = True
    while head < tail:
        k = queue[head]
        head += 1
        i, j = k // w, k % w
        if i == gi and j == gj:
            return True
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            ni, nj = i + di, j + dj
            if 0 <= ni < h and 0 <= nj < w and free[ni, nj] and not seen[ni, nj]:
                seen[ni, nj] = True
                queue[tail] = ni * w + nj
                tail += 1
    return False


def grid_connected(grid: OccupancyGrid, start: Sequence[float], goal: Sequence[float]) -> bool:
    """True if the free cells containing ``start`` and ``goal`` are 4-connected."""
    a, b = grid.cell_of(start), grid.cell_of(goal)
    if a is None or b is None or not grid.free[a] or not grid.free[b]:
        return False
    return bool(_connected(grid.free, a[0], a[1], b[0], b[1]))


def straight_line_clear(
    static_map: StaticMap,
    bounds: Sequence[float],
    start: Sequence[float],
    goal: Sequence[float],
    radius_m: float,
    step_m: float = 0.05,
) -> bool:
    """True if a disc of ``radius_m`` slides from start to goal in a straight line.

    Sampled every ``step_m``; the signed distance is 1-Lipschitz, so between samples it drops
    by at most step_m / 2, which the test adds to the radius.
    """
    a, b = np.asarray(start[:2], dtype=float), np.asarray(goal[:2], dtype=float)
    n = max(2, math.ceil(float(np.hypot(*(b - a))) / step_m) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    xmin, ymin, xmax, ymax = bounds
    r = radius_m
    inside = (
        (pts[:, 0] >= xmin + r)
        & (pts[:, 0] <= xmax - r)
        & (pts[:, 1] >= ymin + r)
        & (pts[:, 1] <= ymax - r)
    )
    if not inside.all():
        return False
    return bool(np.all(static_map.signed_distance(pts) > r + 0.5 * step_m))


def is_reachable(
    static_map: StaticMap,
    bounds: Sequence[float],
    start: Sequence[float],
    goal: Sequence[float],
    radius_m: float,
    cell_m: float = 0.05,
) -> bool:
    """Can a disc of ``radius_m`` [m] travel from ``start`` to ``goal`` (x, y [m]) inside
    ``bounds`` without touching an obstacle? Straight-line shortcut, else the grid BFS."""
    if straight_line_clear(static_map, bounds, start, goal, radius_m, step_m=cell_m):
        return True
    grid = occupancy_grid(static_map, bounds, radius_m, cell_m)
    return grid_connected(grid, start, goal)


# --------------------------------------------------------------------------- polyline clearance


@njit(cache=True)
def _point_seg(px, py, ax, ay, bx, by):  # pragma: no cover - compiled
    ex, ey = bx - ax, by - ay
    den = ex * ex + ey * ey
    t = 0.0 if den <= 0.0 else ((px - ax) * ex + (py - ay) * ey) / den
    t = min(1.0, max(0.0, t))
    return math.hypot(px - ax - t * ex, py - ay - t * ey)


@njit(cache=True)
def _polyline_clearance(pts, circles, segs, starts, counts):  # pragma: no cover - compiled
    best = np.inf
    n = pts.shape[0]
    for i in range(n):  # vertices inside a polygon: clearance 0
        px, py = pts[i, 0], pts[i, 1]
        for g in range(starts.shape[0]):
            if counts[g] < 3:
                continue
            inside = True
            for k in range(starts[g], starts[g] + counts[g]):
                ex, ey = segs[k, 2] - segs[k, 0], segs[k, 3] - segs[k, 1]
                if ex * (py - segs[k, 1]) - ey * (px - segs[k, 0]) < 0.0:
                    inside = False
                    break
            if inside:
                return 0.0
    for i in range(n - 1):
        ax, ay, bx, by = pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1]
        for m in range(circles.shape[0]):
            d = _point_seg(circles[m, 0], circles[m, 1], ax, ay, bx, by) - circles[m, 2]
            best = min(best, d)
        for k in range(segs.shape[0]):
            cx, cy, dx, dy = segs[k, 0], segs[k, 1], segs[k, 2], segs[k, 3]
            o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
            o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
            o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
            if o1 * o2 < 0.0 and o3 * o4 < 0.0:
                return 0.0
            d = min(
                min(_point_seg(ax, ay, cx, cy, dx, dy), _point_seg(bx, by, cx, cy, dx, dy)),
                min(_point_seg(cx, cy, ax, ay, bx, by), _point_seg(dx, dy, ax, ay, bx, by)),
            )
            best = min(best, d)
    return max(best, 0.0) if best < np.inf else np.inf


def polyline_clearance(static_map: StaticMap, points: np.ndarray) -> float:
    """Distance [m] from the polyline through ``points`` (n, 2) to the nearest obstacle.

    0 if it touches, crosses or enters one; +inf without obstacles. Exact; the compiled
    twin of ``StaticMap.segment_distance(...).min()`` for the generators' inner loops.
    """
    counts = np.array([1 if len(v) == 2 else len(v) for v in static_map.polygons], np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    return float(
        _polyline_clearance(
            np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
            np.ascontiguousarray(static_map.circles, dtype=np.float64).reshape(-1, 3),
            np.ascontiguousarray(static_map.segments, dtype=np.float64).reshape(-1, 4),
            starts,
            counts,
        )
    )
