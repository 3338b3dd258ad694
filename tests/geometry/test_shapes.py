"""ssw.geometry.shapes: convexity, outlines and signed distances against analytic values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.geometry.shapes import (
    StaticMap,
    box_vertices,
    is_convex_ccw,
    obstacle_outline,
    point_obstacle_distance,
    polygon_signed_distance,
    wall_vertices,
)
from ssw.scene import Box, Circle, Polygon, Wall

SQUARE = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]


@pytest.mark.parametrize(
    ("verts", "expected"),
    [
        (SQUARE, True),
        (SQUARE[::-1], False),  # clockwise
        ([(0, 0), (1, 0), (0, 1)], True),
        ([(0, 0), (1, 0), (2, 0), (1, 1)], False),  # collinear vertex
        ([(0, 0), (1, 0), (1, 0), (1, 1), (0, 1)], False),  # repeated vertex
        ([(0, 0), (2, 0), (1, 0.5), (2, 2), (0, 2)], False),  # dented
        ([(0, 0), (1, 0)], False),  # too few
        ([(0, 0), (1, 0), (float("nan"), 1)], False),
        # pentagram: every turn is left, but it winds twice
        (
            [(math.cos(a), math.sin(a)) for a in np.arange(5) * 4 * math.pi / 5 + math.pi / 2],
            False,
        ),
        ([(math.cos(a), math.sin(a)) for a in np.linspace(0, 2 * math.pi, 12)[:-1]], True),
    ],
)
def test_is_convex_ccw(verts, expected):
    assert is_convex_ccw(verts) is expected


def test_box_vertices_are_ccw_and_rotated():
    v = box_vertices((1.0, 2.0), (2.0, 1.0), math.pi / 2)
    np.testing.assert_allclose(v, [[1.5, 3.0], [0.5, 3.0], [0.5, 1.0], [1.5, 1.0]], atol=1e-12)
    assert is_convex_ccw(v)


def test_wall_vertices_thick_and_ideal():
    v = wall_vertices((0.0, 0.0), (4.0, 0.0), 0.2)
    np.testing.assert_allclose(v, [[0, -0.1], [4, -0.1], [4, 0.1], [0, 0.1]], atol=1e-12)
    assert is_convex_ccw(v)
    np.testing.assert_array_equal(wall_vertices((0, 0), (4, 0), 0.0), [[0, 0], [4, 0]])


def test_polygon_signed_distance_unit_square():
    v = np.asarray(SQUARE)
    pts = np.array([[0.5, 0.5], [0.9, 0.5], [2.0, 0.5], [2.0, 2.0], [1.0, 1.0], [-0.5, 0.25]])
    np.testing.assert_allclose(
        polygon_signed_distance(pts, v), [-0.5, -0.1, 1.0, math.sqrt(2), 0.0, 0.5], atol=1e-12
    )


def test_segment_polygon_distance_is_unsigned():
    seg = np.array([[0.0, 0.0], [2.0, 0.0]])
    pts = np.array([[1.0, 0.0], [1.0, -0.5], [3.0, 0.0], [-1.0, 1.0]])
    np.testing.assert_allclose(
        polygon_signed_distance(pts, seg), [0.0, 0.5, 1.0, math.sqrt(2)], atol=1e-12
    )


def test_point_obstacle_distance_every_type():
    assert point_obstacle_distance((3.0, 4.0), Circle(center=(0, 0), radius=1.0)) == 4.0
    assert point_obstacle_distance((0.0, 0.5), Circle(center=(0, 0), radius=1.0)) == -0.5
    box = Box(center=(0.0, 0.0), size=(2.0, 1.0), yaw=math.pi / 2)  # 1 wide along x, 2 along y
    assert point_obstacle_distance((1.5, 0.0), box) == pytest.approx(1.0)
    assert point_obstacle_distance((0.0, 1.5), box) == pytest.approx(0.5)
    assert point_obstacle_distance((0.0, 0.0), box) == pytest.approx(-0.5)
    tri = Polygon(vertices=((0.0, 0.0), (2.0, 0.0), (0.0, 2.0)))
    assert point_obstacle_distance((2.0, 2.0), tri) == pytest.approx(math.sqrt(2))
    wall = Wall(start=(0.0, 0.0), end=(0.0, 4.0), thickness=0.2)
    assert point_obstacle_distance((1.0, 2.0), wall) == pytest.approx(0.9)
    assert point_obstacle_distance((0.05, 2.0), wall) == pytest.approx(-0.05)
    thin = Wall(start=(0.0, 0.0), end=(0.0, 4.0), thickness=0.0)
    assert point_obstacle_distance((0.0, 5.0), thin) == pytest.approx(1.0)
    assert obstacle_outline(Circle(center=(0, 0), radius=1)) is None


def test_static_map_primitives_and_nearest_distance():
    obs = [
        Circle(center=(5.0, 0.0), radius=1.0),
        Box(center=(0.0, 5.0), size=(2.0, 2.0)),
        Wall(start=(-5.0, -5.0), end=(5.0, -5.0), thickness=0.0),
        Polygon(vertices=((-6.0, 0.0), (-5.0, 0.0), (-5.5, 1.0))),
    ]
    m = StaticMap.from_obstacles(obs)
    np.testing.assert_array_equal(m.circles, [[5.0, 0.0, 1.0]])
    assert [len(p) for p in m.polygons] == [4, 2, 3]
    assert m.segments.shape == (4 + 1 + 3, 4)
    np.testing.assert_array_equal(m.seg_poly, [0, 0, 0, 0, 1, 2, 2, 2])
    d = m.signed_distance(np.array([[0.0, 0.0], [5.0, 0.5], [0.0, -4.0], [0.0, 5.0]]))
    np.testing.assert_allclose(d, [4.0, -0.5, 1.0, -1.0], atol=1e-12)
    # agrees with the per-obstacle distances
    rng = np.random.default_rng(0)
    pts = rng.uniform(-7, 7, size=(2500, 2))  # > one vectorised batch (1024 points)
    ref = [min(point_obstacle_distance(p, o) for o in obs) for p in pts]
    np.testing.assert_allclose(m.signed_distance(pts), ref, atol=1e-12)


def test_empty_static_map_is_infinitely_far():
    m = StaticMap.from_obstacles([])
    assert m.circles.shape == (0, 3) and m.segments.shape == (0, 4) and m.polygons == ()
    assert np.all(np.isinf(m.signed_distance(np.zeros((3, 2)))))


def test_segment_distance_analytic_and_against_dense_sampling():
    m = StaticMap.from_obstacles(
        [
            Circle(center=(0.0, 2.0), radius=0.5),
            Box(center=(4.0, 0.0), size=(1.0, 1.0)),
            Wall(start=(-3.0, -2.0), end=(3.0, -2.0), thickness=0.0),
        ]
    )
    a = np.array([[-1.0, 0.0], [3.0, 2.0], [0.0, -3.0], [3.8, -0.1], [0.0, 0.0]])
    b = np.array([[1.0, 0.0], [5.0, 2.0], [0.0, -1.0], [4.1, 0.1], [0.0, 0.0]])
    # 1.5 to the circle; 1.5 above the box; crosses the wall; inside the box; a point: 1.5
    np.testing.assert_allclose(m.segment_distance(a, b), [1.5, 1.5, 0.0, 0.0, 1.5], atol=1e-12)
    rng = np.random.default_rng(5)
    a, b = rng.uniform(-5, 5, (300, 2)), rng.uniform(-5, 5, (300, 2))
    t = np.linspace(0.0, 1.0, 2001)
    dense = np.array(
        [
            max(0.0, m.signed_distance(p + t[:, None] * (q - p)).min())
            for p, q in zip(a, b, strict=True)
        ]
    )
    got = m.segment_distance(a, b)
    assert np.all(got <= dense + 1e-12)  # never more optimistic than the samples
    assert np.all(dense - got <= 0.5 * 14.2 / 2000 + 1e-9)  # within half a sample step
    assert np.all(np.isinf(StaticMap.from_obstacles([]).segment_distance(a[:3], b[:3])))


def test_signed_distance_falls_back_for_hand_built_maps():
    sq = np.array(SQUARE)
    tri = np.array([[3.0, 0.0], [4.0, 0.0], [3.0, 1.0]])
    # edges listed out of polygon order: the vectorised grouping must not be used
    segs = np.array([[*tri[0], *tri[1]], [*sq[0], *sq[1]], [*sq[1], *sq[2]]])
    m = StaticMap(
        circles=np.zeros((0, 3)), polygons=(sq, tri), segments=segs, seg_poly=np.array([1, 0, 0])
    )
    pts = np.array([[0.5, 0.5], [3.2, 0.2], [2.0, 0.5]])
    ref = np.minimum(polygon_signed_distance(pts, sq), polygon_signed_distance(pts, tri))
    np.testing.assert_allclose(m.signed_distance(pts), ref, atol=1e-12)
