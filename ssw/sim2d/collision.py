"""Exact clearances between the robot's footprint circle and the world (numba).

Clearance = distance from the footprint circle (centre c, radius r) to the nearest surface;
negative when they overlap (then it is minus the penetration depth for discs and for polygons
whose boundary is nearest). The robot collides when a clearance is <= 0 (touching counts).

Static obstacles are read from :class:`ssw.geometry.raycast.PackedObstacles` (discs, closed
convex CCW polygons, 2-vertex thin walls), which gives exactly
``StaticMap.signed_distance(c) - r``. Pedestrians are their ORCA bounding circles.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ssw.geometry.raycast import PackedObstacles


@njit(cache=True)
def _segment_dist2(px, py, ax, ay, bx, by):
    ex = bx - ax
    ey = by - ay
    wx = px - ax
    wy = py - ay
    ee = ex * ex + ey * ey
    t = 0.0 if ee <= 0.0 else min(max((wx * ex + wy * ey) / ee, 0.0), 1.0)
    dx = wx - t * ex
    dy = wy - t * ey
    return dx * dx + dy * dy


@njit(cache=True)
def static_clearance(x, y, r, circles, poly_verts, poly_start):
    """Clearance [m] of the circle (x, y, r) to the nearest static obstacle; +inf if none."""
    best = math.inf
    for m in range(circles.shape[0]):
        d = math.hypot(x - circles[m, 0], y - circles[m, 1]) - circles[m, 2]
        if d < best:
            best = d
    for p in range(poly_start.shape[0] - 1):
        j0 = poly_start[p]
        j1 = poly_start[p + 1]
        d2 = math.inf
        inside = j1 - j0 >= 3
        for j in range(j0, j1 if j1 - j0 >= 3 else j0 + 1):
            jn = j + 1 if j + 1 < j1 else j0
            ax = poly_verts[j, 0]
            ay = poly_verts[j, 1]
            bx = poly_verts[jn, 0]
            by = poly_verts[jn, 1]
            e2 = _segment_dist2(x, y, ax, ay, bx, by)
            if e2 < d2:
                d2 = e2
            if (bx - ax) * (y - ay) - (by - ay) * (x - ax) < 0.0:
                inside = False
        d = -math.sqrt(d2) if inside else math.sqrt(d2)
        if d < best:
            best = d
    return best - r


@njit(cache=True)
def pedestrian_clearance(x, y, r, ped_pos, ped_radius, ped_active):
    """Clearance [m] of the circle (x, y, r) to the nearest active pedestrian; +inf if none."""
    best = math.inf
    for q in range(ped_pos.shape[0]):
        if ped_active[q]:
            d = math.hypot(x - ped_pos[q, 0], y - ped_pos[q, 1]) - ped_radius[q]
            if d < best:
                best = d
    return best - r


def robot_clearances(
    pose_xy: tuple[float, float] | np.ndarray,
    radius_m: float,
    obstacles: PackedObstacles,
    ped_pos: np.ndarray,
    ped_radius: np.ndarray,
    ped_active: np.ndarray,
) -> tuple[float, float]:
    """(static clearance [m], pedestrian clearance [m]) of the footprint at ``pose_xy``."""
    x, y = float(pose_xy[0]), float(pose_xy[1])
    return (
        static_clearance(
            x, y, radius_m, obstacles.circles, obstacles.poly_verts, obstacles.poly_start
        ),
        pedestrian_clearance(x, y, radius_m, ped_pos, ped_radius, ped_active),
    )
