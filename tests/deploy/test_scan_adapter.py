"""ScanAdapter: resampling any scanner to the UTM-30LX layout, REP-117 special values."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ssw.deploy.scan_adapter import BeamLayout, ScanAdapter, ScanError, ScanMsg
from ssw.sim2d import LaserConfig

LAYOUT = BeamLayout()
TARGET = LAYOUT.angles()


def wall_ranges(angles: np.ndarray, p0, p1) -> np.ndarray:
    """Exact ranges from the origin along ``angles`` to the segment p0-p1; inf on a miss."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    e = p1 - p0
    # Solve t d = p0 + s e  ->  [d, -e] [t, s]^T = p0.
    det = d[:, 0] * (-e[1]) - d[:, 1] * (-e[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p0[0] * (-e[1]) - p0[1] * (-e[0])) / det
        s = (d[:, 0] * p0[1] - d[:, 1] * p0[0]) / det
    hit = (np.abs(det) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
    return np.where(hit, t, np.inf)


def scan_of(angle_min: float, inc: float, ranges, rmin=0.05, rmax=30.0) -> ScanMsg:
    n = len(ranges)
    return ScanMsg(angle_min, angle_min + (n - 1) * inc, inc, rmin, rmax, np.asarray(ranges))


def expected(angles: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """What the simulator's laser reads for exact ranges: no return -> 10, clipped to [0.1, 10]."""
    return np.clip(np.where(np.isfinite(ranges), ranges, LAYOUT.range_max), 0.1, 10.0)


def test_layout_angles_are_the_simulators():
    np.testing.assert_array_equal(TARGET, LaserConfig().angles())
    assert BeamLayout.from_laser(LaserConfig()) == LAYOUT


@pytest.mark.parametrize(
    "wall",
    [((2.0, -3.0), (2.0, 3.0)), ((1.0, -2.0), (3.0, 2.5)), ((-1.5, 1.0), (2.0, 2.0))],
    ids=["perpendicular", "oblique", "side"],
)
def test_720_beam_wall_equals_native_1081_beam_scan_of_it(wall):
    n = 720
    inc = 1.5 * math.pi / (n - 1)
    src_angles = -0.75 * math.pi + inc * np.arange(n)
    src = scan_of(-0.75 * math.pi, inc, wall_ranges(src_angles, *wall))
    out = ScanAdapter()(src)
    native = wall_ranges(TARGET, *wall)
    assert out.dtype == np.float32 and out.shape == (1081,)
    # Beams whose two source neighbours both hit the wall: the polyline reproduces the wall.
    lo = np.clip(np.searchsorted(src_angles, TARGET) - 1, 0, n - 2)
    both_hit = np.isfinite(src.ranges[lo]) & np.isfinite(src.ranges[lo + 1]) & np.isfinite(native)
    assert both_hit.sum() > 150
    np.testing.assert_allclose(out[both_hit], native[both_hit], atol=1e-3)
    assert np.max(np.abs(out[both_hit] - native[both_hit])) < 1e-5  # float32 rounding only
    # Beams with no source return on either side read max range (no return).
    no_hit = ~np.isfinite(src.ranges[lo]) & ~np.isfinite(src.ranges[lo + 1])
    assert np.all(out[no_hit] == 10.0)


def test_native_utm30lx_geometry_is_the_identity():
    rng = np.random.default_rng(0)
    r = rng.uniform(0.1, 10.0, 1081).astype(np.float32)
    lay = LaserConfig()
    scan = ScanMsg(-lay.fov_rad / 2, lay.fov_rad / 2, lay.angle_increment, 0.1, 30.0, r)
    np.testing.assert_array_equal(ScanAdapter()(scan), r)


def room_ranges(angles: np.ndarray, half: float = 2.0) -> np.ndarray:
    """Exact ranges inside a square room |x|, |y| <= half centred on the laser."""
    c, s = np.abs(np.cos(angles)), np.abs(np.sin(angles))
    with np.errstate(divide="ignore"):
        return np.minimum(half / c, half / s)


@pytest.mark.parametrize(
    "angle_min, inc, n",
    [
        (-math.pi, 2 * math.pi / 360, 360),  # 360 deg, -pi .. pi - inc
        (0.0, 2 * math.pi / 360, 360),  # 360 deg from 0: the target's -135 deg wraps to 225
        (0.0, 2 * math.pi / 360, 361),  # n + 1 beams: the last repeats the first
        (math.pi, -2 * math.pi / 400, 400),  # clockwise
    ],
    ids=["pm-pi", "from-zero", "duplicate-last", "clockwise"],
)
def test_full_circle_scanner_in_a_square_room(angle_min, inc, n):
    src_angles = angle_min + inc * np.arange(n)
    out = ScanAdapter()(scan_of(angle_min, inc, room_ranges(src_angles)))
    native = room_ranges(TARGET)
    # Away from the corners (where the polyline cuts the corner by < one source beam), exact.
    corner = np.min(np.abs(np.mod(TARGET, math.pi / 2) - math.pi / 4), axis=0) < 1.5 * abs(inc)
    np.testing.assert_allclose(out[~corner], native[~corner], atol=1e-5)
    assert np.max(np.abs(out - native)) < 0.05  # at the corners: within a chord


def test_special_values_follow_rep117():
    lay = LaserConfig()
    r = np.full(1081, 5.0)
    r[10] = np.nan  # invalid -> no return
    r[20] = np.inf  # no return within range
    r[30] = -np.inf  # too close
    r[40] = 0.01  # below the scanner's range_min (0.05): too close
    r[50] = 25.0  # valid but beyond the policy's 10 m
    r[60] = 31.0  # beyond the scanner's range_max (30): no return
    r[70] = 0.07  # valid (above 0.05) but below the policy's 0.1 m
    scan = ScanMsg(-lay.fov_rad / 2, lay.fov_rad / 2, lay.angle_increment, 0.05, 30.0, r)
    out = ScanAdapter()(scan)
    assert out[10] == 10.0 and out[20] == 10.0 and out[60] == 10.0 and out[50] == 10.0
    assert out[30] == np.float32(0.1) and out[40] == np.float32(0.1) and out[70] == np.float32(0.1)
    assert np.all(out[[0, 15, 100]] == 5.0)
    out_max = ScanAdapter(below_min="max")(scan)
    assert out_max[30] == 10.0 and out_max[40] == 10.0
    assert out_max[70] == np.float32(0.1)  # a valid reading is still a reading


def test_narrow_scanner_leaves_the_rest_of_the_fov_empty():
    n = 181
    inc = math.pi / (n - 1)  # 180 deg, -90 .. 90
    out = ScanAdapter()(scan_of(-math.pi / 2, inc, np.full(n, 3.0)))
    inside = np.abs(TARGET) <= math.pi / 2 + 1e-9
    # A constant range is a circle: the polyline between beams is its chord, at most
    # R (1 - cos(inc / 2)) = 0.11 mm inside it.
    chord = 3.0 * (1.0 - math.cos(inc / 2))
    assert np.all(out[inside] <= 3.0) and np.all(out[inside] >= 3.0 - chord - 1e-6)
    assert np.all(out[~inside] == 10.0)


def test_depth_jump_keeps_the_nearer_return():
    n = 720
    inc = 1.5 * math.pi / (n - 1)
    r = np.full(n, 8.0)
    r[360] = 1.0  # a thin pole one beam wide at ~0 rad
    a = -0.75 * math.pi + inc * np.arange(n)
    out = ScanAdapter()(scan_of(-0.75 * math.pi, inc, r))
    between = (TARGET > a[359] + 1e-9) & (TARGET < a[361] - 1e-9)
    assert between.sum() >= 2
    np.testing.assert_array_equal(out[between], np.float32(1.0))  # not a mix of 1 m and 8 m
    far = out[(TARGET < a[359]) | (TARGET > a[361])]
    assert np.all(np.abs(far - 8.0) <= 8.0 * (1 - math.cos(inc / 2)) + 1e-6)  # the circle's chord


def test_yaw_offset_turns_the_scanner():
    wall = ((2.0, -3.0), (2.0, 3.0))
    yaw = 0.3
    n = 1081
    inc = 1.5 * math.pi / (n - 1)
    src_angles = -0.75 * math.pi + inc * np.arange(n)  # in the scanner frame
    rot = np.array([[math.cos(-yaw), -math.sin(-yaw)], [math.sin(-yaw), math.cos(-yaw)]])
    wall_scanner = tuple(tuple(rot @ np.array(p)) for p in wall)
    src = scan_of(-0.75 * math.pi, inc, wall_ranges(src_angles, *wall_scanner))
    out = ScanAdapter(yaw_offset_rad=yaw)(src)
    native = wall_ranges(TARGET, *wall)
    ok = np.isfinite(native) & (np.abs(TARGET) < 0.9)
    np.testing.assert_allclose(out[ok], native[ok], atol=1e-5)
    assert np.all(out[TARGET > 0.75 * math.pi - yaw + 1e-6] == 10.0)  # beyond the turned FOV


def test_bad_geometry_raises():
    with pytest.raises(ScanError, match="increment"):
        ScanAdapter()(scan_of(0.0, 0.0, np.ones(10)))
    with pytest.raises(ScanError, match="at least 2"):
        ScanAdapter()(scan_of(0.0, 0.1, np.ones(1)))
    with pytest.raises(ScanError, match="full circle"):
        ScanAdapter()(scan_of(0.0, 0.1, np.ones(100)))
    with pytest.raises(ValueError, match="below_min"):
        ScanAdapter(below_min="zero")


def test_from_ros_message_fields():
    msg = SimpleNamespace(
        angle_min=-1.0,
        angle_max=1.0,
        angle_increment=0.5,
        range_min=0.1,
        range_max=5.0,
        ranges=(1.0, 2.0, float("inf"), 3.0, 4.0),
    )
    s = ScanMsg.from_ros(msg)
    assert (s.angle_min, s.angle_increment, s.range_max) == (-1.0, 0.5, 5.0)
    np.testing.assert_array_equal(s.ranges, [1.0, 2.0, np.inf, 3.0, 4.0])
