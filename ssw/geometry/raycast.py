"""Exact 2D ray casting of a laser scan against discs, convex polygons, segments and pedestrians.

The kernel (:func:`cast_scan`) is compiled with numba. It never tests every beam against every
object: each object's angular extent seen from the laser origin is mapped to the range of beam
indices inside it, and only those beams are intersected (exactly) with it. Extents are taken
modulo 2*pi, so objects behind the laser or straddling the +-pi cut are handled.

Conventions (all [m] and [rad], counter-clockwise, x forward):

- Beam ``i`` points at ``yaw + angle_min + i * angle_inc`` in the world frame; ``beam_cos`` and
  ``beam_sin`` hold cos/sin of the laser-frame angles ``angle_min + i * angle_inc``.
- A beam with no return closer than ``range_max`` reads exactly ``range_max``.
- If the laser origin lies inside (or on the surface of) a solid - a disc, a closed polygon, a
  pedestrian body - every beam reads 0: the window is blocked. The laser model then clips to
  ``range_min`` (ssw.sim2d.laser).
- Closed polygons are convex and counter-clockwise (StaticMap's convention); only their edges
  facing the origin are tested (the nearest hit on a convex body is always on a front face).
  A 2-vertex polygon is an ideal (thin) wall and is seen from both sides.

Pedestrian bodies (``ssw.scene.PED_SHAPES``) are drawn in the pedestrian's frame, x along its
heading (the walking direction; the caller keeps the last heading while it stands):
circle: disc of r; ellipse: semi-axes 0.6 r (along) and r (across); box: 1.2 r x 1.6 r (corners on the bounding circle)
(along x across); legs: two discs of 0.35 r centred 0.55 r either side (across).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from ssw.geometry.shapes import StaticMap

#: Shape codes of ``ssw.scene.PED_SHAPES`` as the kernel reads them.
SHAPE_CIRCLE, SHAPE_ELLIPSE, SHAPE_BOX, SHAPE_LEGS = 0, 1, 2, 3
PED_SHAPE_CODES: dict[str, int] = {
    "circle": SHAPE_CIRCLE,
    "ellipse": SHAPE_ELLIPSE,
    "box": SHAPE_BOX,
    "legs": SHAPE_LEGS,
}

# Body proportions in units of the pedestrian radius (ssw.scene.PED_SHAPES docstring).
ELLIPSE_HALF_ALONG = 0.6
ELLIPSE_HALF_ACROSS = 1.0
BOX_HALF_ALONG = 0.6
BOX_HALF_ACROSS = 0.8  # half-diagonal sqrt(0.6² + 0.8²) r = r: the box fits its bounding circle
LEG_RADIUS = 0.35
LEG_OFFSET = 0.55

_TWO_PI = 2.0 * math.pi
# Extents are widened by this much so that beams grazing an object's silhouette are tested;
# the exact intersection test decides whether they hit.
_EXTENT_PAD_RAD = 1e-9


@dataclass(frozen=True)
class PackedObstacles:
    """Static obstacles as the kernels read them (C-contiguous float64 / int64).

    circles: (M, 3) cx, cy, r [m].
    poly_verts: (V, 2) vertices of every polygon, back to back [m].
    poly_start: (P + 1,) polygon ``j`` owns ``poly_verts[poly_start[j]:poly_start[j + 1]]``;
    2 vertices = a thin wall (segment), >= 3 = a closed convex CCW polygon.
    """

    circles: np.ndarray
    poly_verts: np.ndarray
    poly_start: np.ndarray

    @classmethod
    def from_static_map(cls, smap: StaticMap) -> PackedObstacles:
        return cls.from_arrays(smap.circles, smap.polygons)

    @classmethod
    def from_arrays(
        cls, circles: np.ndarray | Sequence[Sequence[float]], polygons: Sequence[np.ndarray]
    ) -> PackedObstacles:
        circ = np.ascontiguousarray(np.asarray(circles, dtype=np.float64).reshape(-1, 3))
        counts = [len(p) for p in polygons]
        if any(c < 2 for c in counts):
            raise ValueError("every polygon needs at least 2 vertices")
        start = np.zeros(len(polygons) + 1, dtype=np.int64)
        start[1:] = np.cumsum(counts, dtype=np.int64)
        verts = (
            np.concatenate([np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in polygons])
            if polygons
            else np.zeros((0, 2))
        )
        return cls(circ, np.ascontiguousarray(verts), start)

    @property
    def n_objects(self) -> int:
        return len(self.circles) + len(self.poly_start) - 1


def empty_pedestrians() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(pos (0, 2), heading (0,), radius (0,), shape (0,) int64, active (0,) bool)."""
    return (
        np.zeros((0, 2)),
        np.zeros(0),
        np.zeros(0),
        np.zeros(0, dtype=np.int64),
        np.zeros(0, dtype=np.bool_),
    )


# --------------------------------------------------------------------------- kernel pieces


@njit(cache=True)
def _wrap(a: float) -> float:
    """Angle to [-pi, pi)."""
    return a - _TWO_PI * math.floor((a + math.pi) / _TWO_PI)


@njit(cache=True)
def _span(lo: float, width: float, k: int, angle_min: float, inc: float, n: int):
    """Beam indices [i0, i1] whose angle lies in [lo + 2 pi k, lo + 2 pi k + width]."""
    a = lo + k * _TWO_PI - angle_min
    b = a + width
    last = (n - 1) * inc
    if b < 0.0 or a > last:
        return 0, -1
    i0 = 0 if a <= 0.0 else int(math.ceil(a / inc))
    i1 = n - 1 if b >= last else int(math.floor(b / inc))
    return i0, i1


@njit(cache=True)
def _cast_disc(out, ox, oy, dirx, diry, yaw, angle_min, inc, cx, cy, r):
    """Nearest hits on a disc into ``out``; returns True if the origin is inside it."""
    mx = ox - cx
    my = oy - cy
    d2 = mx * mx + my * my
    if d2 <= r * r:
        return True
    n = out.shape[0]
    half = math.asin(r / math.sqrt(d2)) + _EXTENT_PAD_RAD
    lo = _wrap(math.atan2(-my, -mx) - yaw - half)
    c = d2 - r * r
    for k in range(-1, 2):
        i0, i1 = _span(lo, 2.0 * half, k, angle_min, inc, n)
        for i in range(i0, i1 + 1):
            b = mx * dirx[i] + my * diry[i]
            disc = b * b - c
            if disc >= 0.0:
                t = -b - math.sqrt(disc)
                if t < out[i]:
                    out[i] = max(t, 0.0)
    return False


@njit(cache=True)
def _cast_ellipse(out, ox, oy, dirx, diry, yaw, angle_min, inc, cx, cy, heading, a, b):
    """Nearest hits on an ellipse (semi-axes a along ``heading``, b across); True if inside."""
    ch = math.cos(heading)
    sh = math.sin(heading)
    mx = ox - cx
    my = oy - cy
    px = (ch * mx + sh * my) / a
    py = (-sh * mx + ch * my) / b
    c = px * px + py * py - 1.0
    if c <= 0.0:
        return True
    n = out.shape[0]
    # Extent of the bounding circle (radius max(a, b)); the exact test below decides hits.
    rb = max(a, b)
    d2 = mx * mx + my * my
    if d2 <= rb * rb:
        lo, width, ks = angle_min, n * inc, 0
    else:
        half = math.asin(rb / math.sqrt(d2)) + _EXTENT_PAD_RAD
        lo, width, ks = _wrap(math.atan2(-my, -mx) - yaw - half), 2.0 * half, -1
    for k in range(ks, 2 if ks < 0 else 1):
        i0, i1 = _span(lo, width, k, angle_min, inc, n)
        for i in range(i0, i1 + 1):
            ex = (ch * dirx[i] + sh * diry[i]) / a
            ey = (-sh * dirx[i] + ch * diry[i]) / b
            aa = ex * ex + ey * ey
            bb = px * ex + py * ey
            disc = bb * bb - aa * c
            if disc >= 0.0:
                t = (-bb - math.sqrt(disc)) / aa
                if t < out[i]:
                    out[i] = max(t, 0.0)
    return False


@njit(cache=True)
def _cast_segment(out, ox, oy, dirx, diry, yaw, angle_min, inc, ax, ay, bx, by):
    """Nearest hits on the segment a-b into ``out``."""
    qx = ax - ox
    qy = ay - oy
    rx = bx - ox
    ry = by - oy
    ta = math.atan2(qy, qx)
    delta = _wrap(math.atan2(ry, rx) - ta)  # signed angle the segment subtends
    if delta >= 0.0:
        lo = ta - yaw - _EXTENT_PAD_RAD
        width = delta + 2.0 * _EXTENT_PAD_RAD
    else:
        lo = ta + delta - yaw - _EXTENT_PAD_RAD
        width = -delta + 2.0 * _EXTENT_PAD_RAD
    lo = _wrap(lo)
    ex = bx - ax
    ey = by - ay
    cqe = qx * ey - qy * ex
    n = out.shape[0]
    for k in range(-1, 2):
        i0, i1 = _span(lo, width, k, angle_min, inc, n)
        for i in range(i0, i1 + 1):
            den = dirx[i] * ey - diry[i] * ex
            if den == 0.0:
                continue  # beam parallel to the segment
            t = cqe / den
            s = (qx * diry[i] - qy * dirx[i]) / den
            if 0.0 <= s <= 1.0 and 0.0 <= t < out[i]:
                out[i] = t


@njit(cache=True)
def _cast_polygon(out, ox, oy, dirx, diry, yaw, angle_min, inc, verts, j0, j1):
    """Hits on polygon ``verts[j0:j1]``; True if the origin is inside a closed polygon."""
    nv = j1 - j0
    if nv == 2:
        _cast_segment(
            out,
            ox,
            oy,
            dirx,
            diry,
            yaw,
            angle_min,
            inc,
            verts[j0, 0],
            verts[j0, 1],
            verts[j0 + 1, 0],
            verts[j0 + 1, 1],
        )
        return False
    front = False
    for j in range(j0, j1):
        jn = j + 1 if j + 1 < j1 else j0
        ax = verts[j, 0]
        ay = verts[j, 1]
        bx = verts[jn, 0]
        by = verts[jn, 1]
        # CCW polygon: the edge faces the origin when the origin is strictly on its right.
        if (bx - ax) * (oy - ay) - (by - ay) * (ox - ax) < 0.0:
            front = True
            _cast_segment(out, ox, oy, dirx, diry, yaw, angle_min, inc, ax, ay, bx, by)
    return not front


@njit(cache=True)
def _cast_box(out, ox, oy, dirx, diry, yaw, angle_min, inc, cx, cy, heading, hl, hw, scratch):
    """Hits on an oriented rectangle (half sizes hl along heading, hw across); True if inside."""
    ch = math.cos(heading)
    sh = math.sin(heading)
    # CCW corners: (+hl, -hw), (+hl, +hw), (-hl, +hw), (-hl, -hw).
    for j in range(4):
        lx = hl if j < 2 else -hl
        ly = hw if (j == 1 or j == 2) else -hw
        scratch[j, 0] = cx + ch * lx - sh * ly
        scratch[j, 1] = cy + sh * lx + ch * ly
    return _cast_polygon(out, ox, oy, dirx, diry, yaw, angle_min, inc, scratch, 0, 4)


@njit(cache=True)
def cast_scan(
    out,
    ox,
    oy,
    yaw,
    angle_min,
    angle_inc,
    beam_cos,
    beam_sin,
    range_max,
    circles,
    poly_verts,
    poly_start,
    ped_pos,
    ped_heading,
    ped_radius,
    ped_shape,
    ped_active,
):
    """Exact ranges [m] of one scan into ``out`` (n,) float64.

    Laser at (ox, oy) with heading ``yaw`` [rad]; beam ``i`` at laser-frame angle
    ``angle_min + i * angle_inc`` whose cos/sin are ``beam_cos[i]``/``beam_sin[i]``.
    Static obstacles as in :class:`PackedObstacles`; pedestrians: positions (N, 2), headings (N,),
    radii (N,), shape codes (N,) (``PED_SHAPE_CODES``), active flags (N,) (inactive ones are
    invisible). No return -> ``range_max``; origin inside a solid -> every beam 0.
    """
    n = out.shape[0]
    cy_ = math.cos(yaw)
    sy_ = math.sin(yaw)
    dirx = np.empty(n)
    diry = np.empty(n)
    for i in range(n):
        out[i] = range_max
        dirx[i] = beam_cos[i] * cy_ - beam_sin[i] * sy_
        diry[i] = beam_sin[i] * cy_ + beam_cos[i] * sy_
    inside = False
    for m in range(circles.shape[0]):
        if _cast_disc(
            out,
            ox,
            oy,
            dirx,
            diry,
            yaw,
            angle_min,
            angle_inc,
            circles[m, 0],
            circles[m, 1],
            circles[m, 2],
        ):
            inside = True
            break
    if not inside:
        for p in range(poly_start.shape[0] - 1):
            if _cast_polygon(
                out,
                ox,
                oy,
                dirx,
                diry,
                yaw,
                angle_min,
                angle_inc,
                poly_verts,
                poly_start[p],
                poly_start[p + 1],
            ):
                inside = True
                break
    if not inside:
        scratch = np.empty((4, 2))
        for q in range(ped_pos.shape[0]):
            if not ped_active[q]:
                continue
            px = ped_pos[q, 0]
            py = ped_pos[q, 1]
            r = ped_radius[q]
            h = ped_heading[q]
            shape = ped_shape[q]
            if shape == SHAPE_ELLIPSE:
                if _cast_ellipse(
                    out,
                    ox,
                    oy,
                    dirx,
                    diry,
                    yaw,
                    angle_min,
                    angle_inc,
                    px,
                    py,
                    h,
                    ELLIPSE_HALF_ALONG * r,
                    ELLIPSE_HALF_ACROSS * r,
                ):
                    inside = True
            elif shape == SHAPE_BOX:
                if _cast_box(
                    out,
                    ox,
                    oy,
                    dirx,
                    diry,
                    yaw,
                    angle_min,
                    angle_inc,
                    px,
                    py,
                    h,
                    BOX_HALF_ALONG * r,
                    BOX_HALF_ACROSS * r,
                    scratch,
                ):
                    inside = True
            elif shape == SHAPE_LEGS:
                lx = -math.sin(h) * LEG_OFFSET * r
                ly = math.cos(h) * LEG_OFFSET * r
                for side in (-1.0, 1.0):
                    if _cast_disc(
                        out,
                        ox,
                        oy,
                        dirx,
                        diry,
                        yaw,
                        angle_min,
                        angle_inc,
                        px + side * lx,
                        py + side * ly,
                        LEG_RADIUS * r,
                    ):
                        inside = True
            else:
                if _cast_disc(out, ox, oy, dirx, diry, yaw, angle_min, angle_inc, px, py, r):
                    inside = True
            if inside:
                break
    if inside:
        for i in range(n):
            out[i] = 0.0


# --------------------------------------------------------------------------- Python API


def beam_angles(fov_rad: float, n_beams: int) -> np.ndarray:
    """(n_beams,) laser-frame beam angles [rad], evenly from -fov/2 to +fov/2 inclusive."""
    inc = fov_rad / (n_beams - 1)
    return -0.5 * fov_rad + inc * np.arange(n_beams, dtype=np.float64)


def cast_rays(
    obstacles: PackedObstacles,
    origin_xy: Sequence[float],
    yaw: float,
    fov_rad: float,
    n_beams: int,
    range_max: float,
    pedestrians: tuple[np.ndarray, ...] | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Exact ranges [m] (n_beams,) float64 of one scan (allocating wrapper of :func:`cast_scan`).

    ``pedestrians`` = (pos (N, 2), heading (N,), radius (N,), shape codes (N,), active (N,)).
    """
    if n_beams < 2 or not 0.0 < fov_rad <= _TWO_PI:
        raise ValueError(f"need n_beams >= 2 and 0 < fov_rad <= 2 pi, got {n_beams}, {fov_rad}")
    ang = beam_angles(fov_rad, n_beams)
    peds = empty_pedestrians() if pedestrians is None else pedestrians
    pos, heading, radius, shape, active = peds
    if out is None:
        out = np.empty(n_beams)
    cast_scan(
        out,
        float(origin_xy[0]),
        float(origin_xy[1]),
        float(yaw),
        float(ang[0]),
        fov_rad / (n_beams - 1),
        np.cos(ang),
        np.sin(ang),
        float(range_max),
        obstacles.circles,
        obstacles.poly_verts,
        obstacles.poly_start,
        np.ascontiguousarray(pos, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(heading, dtype=np.float64),
        np.ascontiguousarray(radius, dtype=np.float64),
        np.ascontiguousarray(shape, dtype=np.int64),
        np.ascontiguousarray(active, dtype=np.bool_),
    )
    return out
