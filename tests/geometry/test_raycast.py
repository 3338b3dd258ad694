"""Exact ray casting: analytic scans and a brute-force (every beam x every edge) reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.geometry.raycast import (
    BOX_HALF_ACROSS,
    BOX_HALF_ALONG,
    ELLIPSE_HALF_ALONG,
    LEG_OFFSET,
    LEG_RADIUS,
    PED_SHAPE_CODES,
    PackedObstacles,
    beam_angles,
    cast_rays,
)
from ssw.geometry.shapes import StaticMap, box_vertices
from ssw.scene import Box, Circle, Polygon, Wall

FOV = 1.5 * math.pi
N = 1081
RMAX = 10.0
CENTRE = 540  # the beam along the laser's x axis


def packed(*obstacles) -> PackedObstacles:
    return PackedObstacles.from_static_map(StaticMap.from_obstacles(obstacles))


def peds(pos, heading, radius, shapes, active=None):
    n = len(pos)
    return (
        np.asarray(pos, dtype=float).reshape(n, 2),
        np.asarray(heading, dtype=float),
        np.asarray(radius, dtype=float),
        np.array([PED_SHAPE_CODES[s] for s in shapes], dtype=np.int64),
        np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool),
    )


# --------------------------------------------------------------------------- analytic cases


def test_circle_straight_ahead_reads_distance_minus_radius():
    r = 0.35
    out = cast_rays(packed(Circle((2.0, 0.0), r)), (0.0, 0.0), 0.0, FOV, N, RMAX)
    assert out[CENTRE] == pytest.approx(2.0 - r, abs=1e-12)
    # The disc subtends 2 asin(r / 2) = 20.1 deg: beams beyond it read exactly range_max.
    half = math.asin(r / 2.0)
    ang = beam_angles(FOV, N)
    assert np.all(out[np.abs(ang) > half + 1e-9] == RMAX)
    assert np.all(out[np.abs(ang) < half - 1e-6] < RMAX)


def test_circle_from_translated_rotated_laser():
    # Laser at (1, -2) looking along +y; disc centre 3.0 m ahead of it.
    out = cast_rays(packed(Circle((1.0, 1.0), 0.5)), (1.0, -2.0), math.pi / 2, FOV, N, RMAX)
    assert out[CENTRE] == pytest.approx(2.5, abs=1e-12)


def test_wall_at_45_degrees():
    # Thin wall on the line x + y = 3 (normal at 45 deg, 3/sqrt(2) m from the origin).
    d = 3.0 / math.sqrt(2.0)
    out = cast_rays(packed(Wall((-20.0, 23.0), (23.0, -20.0), 0.0)), (0, 0), 0.0, FOV, N, RMAX)
    ang = beam_angles(FOV, N)
    i45 = 720  # -135 + 720 * 0.25 = +45 deg
    assert ang[i45] == pytest.approx(math.pi / 4, abs=1e-12)
    assert out[i45] == pytest.approx(d, abs=1e-12)
    expect = d / np.cos(ang - math.pi / 4)  # along the beam to the line
    seen = (np.cos(ang - math.pi / 4) > 0) & (expect < RMAX)
    np.testing.assert_allclose(out[seen], expect[seen], rtol=0, atol=1e-9)
    assert np.all(out[~seen] == RMAX)


def test_thick_wall_is_seen_at_its_face():
    # Thick wall along y at x = 4 +- 0.1: the face toward the laser is at x = 3.9.
    out = cast_rays(packed(Wall((4.0, -5.0), (4.0, 5.0), 0.2)), (0, 0), 0.0, FOV, N, RMAX)
    assert out[CENTRE] == pytest.approx(3.9, abs=1e-12)
    ang = beam_angles(FOV, N)
    i = 600  # 15 deg
    assert out[i] == pytest.approx(3.9 / math.cos(ang[i]), abs=1e-9)


def test_box_corner():
    # A square box turned 45 deg presents its corner at (c, 0); the edges leave it at +-45 deg,
    # so a beam at phi (small) meets the edge at t = c / (cos phi - sin |phi|).
    h = 0.5 * math.sqrt(2.0)  # half-diagonal of a 1 m square
    c = 3.0 - h
    out = cast_rays(packed(Box((3.0, 0.0), (1.0, 1.0), math.pi / 4)), (0, 0), 0.0, FOV, N, RMAX)
    assert out[CENTRE] == pytest.approx(c, abs=1e-12)
    ang = beam_angles(FOV, N)
    for i in (CENTRE - 20, CENTRE - 3, CENTRE + 1, CENTRE + 20):
        phi = abs(ang[i])
        assert out[i] == pytest.approx(c / (math.cos(phi) - math.sin(phi)), abs=1e-9)


def test_convex_polygon_face():
    tri = Polygon(((2.0, -1.0), (4.0, 0.0), (2.0, 1.0)))
    out = cast_rays(packed(tri), (0, 0), 0.0, FOV, N, RMAX)
    assert out[CENTRE] == pytest.approx(2.0, abs=1e-12)


def test_nothing_in_range_reads_range_max_exactly():
    empty = cast_rays(packed(), (0, 0), 0.3, FOV, N, RMAX)
    assert np.all(empty == RMAX)
    far = cast_rays(packed(Circle((12.0, 0.0), 1.0)), (0, 0), 0.0, FOV, N, RMAX)
    assert np.all(far == RMAX)  # its front face is at 11 m > range_max
    behind = cast_rays(packed(Circle((-3.0, 0.0), 0.5)), (0, 0), 0.0, FOV, N, RMAX)
    assert np.all(behind == RMAX)  # in the 90 deg blind sector behind the laser


def test_object_straddling_the_pi_cut_is_seen():
    # The disc's bearing from the origin is exactly pi, so its extent crosses the +-pi cut.
    disc = packed(Circle((-2.0, 0.0), 0.4))
    inc = FOV / (N - 1)
    for yaw, beam in ((math.pi / 2, 900), (-math.pi / 2, 180), (math.pi - 100 * inc, 640)):
        out = cast_rays(disc, (0, 0), yaw, FOV, N, RMAX)
        assert out[beam] == pytest.approx(1.6, abs=1e-9)
        assert np.count_nonzero(out < RMAX) == pytest.approx(2 * math.asin(0.2) / inc, abs=2)
    # Full circle, 0.25 deg: the disc is behind the laser, at both ends of the beam array.
    out = cast_rays(disc, (0, 0), 0.0, 2 * math.pi, 1441, RMAX)
    assert out[0] == pytest.approx(1.6, abs=1e-12) and out[-1] == pytest.approx(1.6, abs=1e-12)
    hits = np.flatnonzero(out < RMAX)
    assert hits.size == pytest.approx(2 * math.asin(0.2) / math.radians(0.25) + 1, abs=2)
    assert np.all((hits < 100) | (hits > 1340))


@pytest.mark.parametrize(
    "ob",
    [
        Circle((0.05, 0.0), 0.3),
        Box((0.0, 0.1), (1.0, 1.0), 0.3),
        Polygon(((-1.0, -1.0), (1.0, -1.0), (0.0, 1.0))),
        Wall((-1.0, 0.0), (1.0, 0.0), 0.3),
    ],
)
def test_origin_inside_a_solid_reads_zero(ob):
    out = cast_rays(packed(ob, Circle((3.0, 0.0), 0.5)), (0, 0), 0.0, FOV, N, RMAX)
    assert np.all(out == 0.0)


def test_thin_wall_through_nothing_else_does_not_block():
    # The origin is beside a thin wall's line but not on it: the wall is seen, nothing zeroed.
    out = cast_rays(packed(Wall((1.0, -1.0), (1.0, 1.0), 0.0)), (0, 0), 0.0, FOV, N, RMAX)
    assert out[CENTRE] == pytest.approx(1.0, abs=1e-12)
    assert out.max() == RMAX


# --------------------------------------------------------------------------- pedestrians


R_PED = 0.3


@pytest.mark.parametrize(
    ("shape", "heading", "expect"),
    [
        ("circle", 0.0, 2.0 - R_PED),
        ("circle", 1.0, 2.0 - R_PED),
        ("ellipse", math.pi, 2.0 - ELLIPSE_HALF_ALONG * R_PED),  # walking toward the laser
        ("ellipse", math.pi / 2, 2.0 - R_PED),  # crossing: its wide side faces the laser
        ("box", 0.0, 2.0 - BOX_HALF_ALONG * R_PED),
        ("box", -math.pi / 2, 2.0 - BOX_HALF_ACROSS * R_PED),
        ("legs", math.pi / 2, 2.0 - (LEG_OFFSET + LEG_RADIUS) * R_PED),  # legs one behind other
    ],
)
def test_pedestrian_shape_seen_at_the_right_range(shape, heading, expect):
    out = cast_rays(
        packed(), (0, 0), 0.0, FOV, N, RMAX, peds([(2.0, 0.0)], [heading], [R_PED], [shape])
    )
    assert out[CENTRE] == pytest.approx(expect, abs=1e-12)


def test_legs_walking_away_leave_a_gap():
    # Heading along +x: legs at y = +-0.55 r, radius 0.35 r. Three beams: one at each leg
    # centre and the middle one through the 0.4 r gap between them.
    r, dist = R_PED, 2.0
    alpha = math.atan2(LEG_OFFSET * r, dist)
    out = cast_rays(
        packed(), (0, 0), 0.0, 2 * alpha, 3, RMAX, peds([(dist, 0.0)], [0.0], [r], ["legs"])
    )
    leg = math.hypot(dist, LEG_OFFSET * r) - LEG_RADIUS * r
    np.testing.assert_allclose(out, [leg, RMAX, leg], rtol=0, atol=1e-12)


def test_ellipse_off_axis():
    # Crossing ellipse (heading +y) at (2, 0.1): semi-axis r along x, 0.6 r along y.
    r = 0.5
    a, b = r, ELLIPSE_HALF_ALONG * r
    out = cast_rays(
        packed(), (0, 0), 0.0, FOV, N, RMAX, peds([(2.0, 0.1)], [math.pi / 2], [r], ["ellipse"])
    )
    # Along y = 0: ((x - 2) / a)^2 + (0.1 / b)^2 = 1.
    assert out[CENTRE] == pytest.approx(2.0 - a * math.sqrt(1 - (0.1 / b) ** 2), abs=1e-12)


def test_inactive_pedestrians_are_invisible():
    p = peds([(2.0, 0.0), (0.0, 0.0)], [0.0, 0.0], [0.3, 0.3], ["circle", "box"], [False, False])
    out = cast_rays(packed(), (0, 0), 0.0, FOV, N, RMAX, p)
    assert np.all(out == RMAX)
    p[4][0] = True
    out = cast_rays(packed(), (0, 0), 0.0, FOV, N, RMAX, p)
    assert out[CENTRE] == pytest.approx(1.7, abs=1e-12)


@pytest.mark.parametrize("shape", ["circle", "ellipse", "box", "legs"])
def test_origin_inside_a_pedestrian_reads_zero(shape):
    offset = (0.0, LEG_OFFSET * 0.4) if shape == "legs" else (0.05, 0.0)
    out = cast_rays(packed(), offset, 0.0, FOV, N, RMAX, peds([(0, 0)], [0.0], [0.4], [shape]))
    assert np.all(out == 0.0)


def test_packed_obstacles_from_static_map():
    pk = packed(Circle((1, 2), 0.5), Box((0, 0), (2, 1)), Wall((0, 0), (1, 0), 0.0))
    np.testing.assert_array_equal(pk.circles, [[1, 2, 0.5]])
    np.testing.assert_array_equal(pk.poly_start, [0, 4, 6])
    np.testing.assert_allclose(pk.poly_verts[:4], box_vertices((0, 0), (2, 1), 0.0))
    assert pk.n_objects == 3


# --------------------------------------------------------------------------- brute force


def _brute_force(pk: PackedObstacles, p, origin, yaw, ang, rmax):
    """Every beam against every primitive (no extents, no culling); the reference."""
    o = np.asarray(origin, dtype=float)
    d = np.stack([np.cos(yaw + ang), np.sin(yaw + ang)], axis=1)  # (n, 2)
    best = np.full(len(ang), rmax)

    def disc(c, r):
        m = o - c
        if m @ m <= r * r:
            return True
        b = d @ m
        disc_ = b * b - (m @ m - r * r)
        t = np.where(disc_ >= 0, -b - np.sqrt(np.maximum(disc_, 0)), np.inf)
        np.minimum(best, np.where(t >= 0, t, np.inf), out=best)
        return False

    def segment(a, b_):
        e = b_ - a
        q = a - o
        den = d[:, 0] * e[1] - d[:, 1] * e[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (q[0] * e[1] - q[1] * e[0]) / den
            s = (q[0] * d[:, 1] - q[1] * d[:, 0]) / den
        ok = (den != 0) & (s >= 0) & (s <= 1) & (t >= 0)
        np.minimum(best, np.where(ok, t, np.inf), out=best)

    def polygon(v):
        if len(v) == 2:
            segment(v[0], v[1])
            return False
        e = np.roll(v, -1, axis=0) - v
        rel = o - v
        if np.all(e[:, 0] * rel[:, 1] - e[:, 1] * rel[:, 0] >= 0):
            return True
        for a, b_ in zip(v, np.roll(v, -1, axis=0), strict=True):
            segment(a, b_)
        return False

    inside = any(disc(c[:2], c[2]) for c in pk.circles)
    for j in range(len(pk.poly_start) - 1):
        inside |= polygon(pk.poly_verts[pk.poly_start[j] : pk.poly_start[j + 1]])
    pos, heading, radius, shape, active = p
    for q in range(len(pos)):
        if not active[q]:
            continue
        c, h, r = pos[q], heading[q], radius[q]
        u = np.array([math.cos(h), math.sin(h)])
        n_ = np.array([-u[1], u[0]])
        if shape[q] == PED_SHAPE_CODES["circle"]:
            inside |= disc(c, r)
        elif shape[q] == PED_SHAPE_CODES["legs"]:
            inside |= disc(c + LEG_OFFSET * r * n_, LEG_RADIUS * r)
            inside |= disc(c - LEG_OFFSET * r * n_, LEG_RADIUS * r)
        elif shape[q] == PED_SHAPE_CODES["box"]:
            inside |= polygon(box_vertices(c, (2 * BOX_HALF_ALONG * r, 2 * BOX_HALF_ACROSS * r), h))
        else:  # ellipse, semi-axes (0.6 r, r): scale the ray into a unit circle
            sa, sb = ELLIPSE_HALF_ALONG * r, r
            m = o - c
            pm = np.array([m @ u / sa, m @ n_ / sb])
            if pm @ pm <= 1:
                inside = True
                continue
            dm = np.stack([d @ u / sa, d @ n_ / sb], axis=1)
            A = (dm * dm).sum(1)
            B = dm @ pm
            disc_ = B * B - A * (pm @ pm - 1)
            t = np.where(disc_ >= 0, (-B - np.sqrt(np.maximum(disc_, 0))) / A, np.inf)
            np.minimum(best, np.where(t >= 0, t, np.inf), out=best)
    return np.zeros_like(best) if inside else best


def _random_world(rng):
    obs = []
    for _ in range(rng.integers(0, 6)):
        obs.append(Circle(tuple(rng.uniform(-6, 6, 2)), float(rng.uniform(0.1, 1.0))))
    for _ in range(rng.integers(0, 5)):
        obs.append(
            Box(
                tuple(rng.uniform(-6, 6, 2)),
                tuple(rng.uniform(0.2, 2.0, 2)),
                float(rng.uniform(-4, 4)),
            )
        )
    for _ in range(rng.integers(0, 3)):
        c = rng.uniform(-6, 6, 2)
        k = int(rng.integers(3, 7))
        a = np.sort(rng.uniform(0, 2 * np.pi, k))
        if np.min(np.diff(np.append(a, a[0] + 2 * np.pi))) < 0.2:
            continue
        obs.append(
            Polygon(tuple(map(tuple, c + rng.uniform(0.3, 1.5) * np.c_[np.cos(a), np.sin(a)])))
        )
    for _ in range(rng.integers(0, 4)):
        obs.append(
            Wall(
                tuple(rng.uniform(-8, 8, 2)),
                tuple(rng.uniform(-8, 8, 2)),
                float(rng.choice([0.0, 0.0, rng.uniform(0.05, 0.4)])),
            )
        )
    n = int(rng.integers(0, 8))
    shapes = list(rng.choice(["circle", "ellipse", "box", "legs"], n))
    p = peds(
        rng.uniform(-5, 5, (n, 2)),
        rng.uniform(-4, 4, n),
        rng.uniform(0.15, 0.45, n),
        shapes,
        rng.random(n) < 0.85,
    )
    return packed(*obs), p


@pytest.mark.parametrize("seed", range(40))
def test_matches_brute_force_on_random_worlds(seed):
    rng = np.random.default_rng(seed)
    pk, p = _random_world(rng)
    fov = float(rng.choice([FOV, 2 * math.pi, math.pi / 3]))
    n = int(rng.choice([N, 360, 17]))
    rmax = float(rng.choice([10.0, 30.0, 3.0]))
    ang = beam_angles(fov, n)
    for _ in range(5):
        origin = rng.uniform(-7, 7, 2)
        yaw = float(rng.uniform(-4, 4))
        got = cast_rays(pk, origin, yaw, fov, n, rmax, p)
        ref = _brute_force(pk, p, origin, yaw, ang, rmax)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9)
