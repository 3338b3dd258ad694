"""Pooling, calibration, the motion history and the goal feature, with exact numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.task.observation import (
    MotionHistory,
    calibrate_history,
    goal_feature,
    observation_bounds,
    pool_scan,
    wrap_angle,
)

FOV = 1.5 * math.pi
RAW_STEP = FOV / 1080  # 0.25 deg between the 1081 raw beams
POOL_STEP = FOV / 216  # 1.25 deg = 5 raw beams


def test_pool_1081_to_216_min_of_windows_of_five_last_takes_1081st():
    r = 1081.0 - np.arange(1081.0)  # decreasing: each window's min is its last beam
    p = pool_scan(r, 216)
    assert p.shape == (216,)
    np.testing.assert_array_equal(p[:215], 1081.0 - (5 * np.arange(215) + 4))
    assert p[215] == 1.0  # beam 1080 (value 1) joined the last window (1075..1080)
    # Batched: the leading axes pass through.
    batch = np.stack([r, r + 1.0])
    np.testing.assert_array_equal(pool_scan(batch, 216), np.stack([p, p + 1.0]))


def test_pool_keeps_a_thin_object():
    r = np.full(1081, 10.0)
    r[503] = 1.2  # one beam on a pole
    p = pool_scan(r, 216)
    assert p[100] == 1.2 and np.count_nonzero(p < 10.0) == 1


def test_pool_rejects_bad_size():
    with pytest.raises(ValueError, match="n_out"):
        pool_scan(np.ones(10), 11)


def test_calibrate_hand_example_shifts_and_fills_max_range():
    frames = np.array([[1.0, 2.0, 3.0, 4.0, 5.0]] * 3)
    # frame 0 taken 0.1 rad CCW of now (+1 beam), frame 1 0.2 rad clockwise (-2), frame 2 now.
    out = calibrate_history(frames, np.array([0.3, 0.0, 0.2]), 0.1, 9.0)
    np.testing.assert_array_equal(out[0], [9.0, 1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(out[1], [3.0, 4.0, 5.0, 9.0, 9.0])
    np.testing.assert_array_equal(out[2], frames[2])


def test_calibrate_wraps_across_pi():
    frames = np.array([[1.0, 2.0, 3.0], [7.0, 8.0, 9.0]])
    # pi - 0.05 vs -pi + 0.05: 0.1 rad clockwise of now, not 2 pi - 0.1.
    out = calibrate_history(frames, np.array([math.pi - 0.05, -math.pi + 0.05]), 0.1, 10.0)
    np.testing.assert_array_equal(out[0], [2.0, 3.0, 10.0])


def _room(world_angle):
    """Range [m] seen from a fixed laser point along a world direction (a static world)."""
    return 4.0 + 2.0 * np.sin(3.0 * world_angle) + 0.5 * np.cos(7.0 * world_angle)


def _raw_frame(heading):
    alpha = -FOV / 2 + RAW_STEP * np.arange(1081)
    return _room(heading + alpha)


def test_pure_rotation_history_equals_current_scan_except_rolled_in_beams():
    theta_now = 0.4
    # 40 frames (20 steps), the robot turning back and forth by whole pooled beams.
    shifts = np.concatenate([np.arange(-20, 20) * 3])[:40]
    shifts[-1] = 0
    headings = theta_now + shifts * POOL_STEP
    hist = MotionHistory(n_frames=40, n_beams=216, fov_rad=FOV, max_range=10.0)
    hist.reset(_raw_frame(headings[0])[None], np.array([[0.0, 0.0, headings[0]]]))
    for k in range(0, 40, 2):
        frames = np.stack([_raw_frame(headings[k]), _raw_frame(headings[k + 1])])
        poses = np.array([[0.0, 0.0, headings[k]], [0.0, 0.0, headings[k + 1]]])
        hist.push(frames, poses)
    feat = hist.feature()
    assert feat.shape == (40, 216) and feat.dtype == np.float32
    current = pool_scan(_raw_frame(theta_now), 216)
    j = np.arange(216)
    n_checked = 0
    for i, s in enumerate(shifts):
        src = j - s
        rolled_in = (src < 0) | (src > 215)
        np.testing.assert_array_equal(feat[i, rolled_in], 10.0)
        # Windows 215 (6 raw beams) differ from a shifted 5-beam window; skip them.
        keep = ~rolled_in & (src != 215) & (j != 215)
        np.testing.assert_allclose(feat[i, keep], current[keep], atol=1e-5)
        n_checked += keep.sum()
    assert n_checked > 40 * 100  # most beams were compared


def test_motion_history_matches_reference_calibration_for_random_headings():
    rng = np.random.default_rng(3)
    hist = MotionHistory(n_frames=40, n_beams=216, max_range=10.0)
    raw = rng.uniform(0.1, 10.0, size=(1, 1081))
    hist.reset(raw, np.array([[0.0, 0.0, 1.0]]))
    pooled, heads = [pool_scan(raw[0], 216)] * 40, [1.0] * 40
    for _ in range(27):  # wraps the ring more than once
        f = rng.uniform(0.1, 10.0, size=(2, 1081))
        h = rng.uniform(-np.pi, np.pi, size=2)
        hist.push(f, np.c_[np.zeros((2, 2)), h])
        pooled += list(pool_scan(f, 216))
        heads += list(h)
    ref = calibrate_history(np.array(pooled[-40:]), np.array(heads[-40:]), POOL_STEP, 10.0)
    np.testing.assert_array_equal(hist.feature(), ref.astype(np.float32))
    np.testing.assert_array_equal(hist.headings(), heads[-40:])


def test_motion_history_reset_is_40_copies_and_push_is_oldest_first():
    hist = MotionHistory(n_frames=4, n_beams=3, fov_rad=3 * 0.1, max_range=10.0)
    hist.reset(np.full((2, 3), 5.0), np.zeros((2, 3)))
    np.testing.assert_array_equal(hist.feature(), np.full((4, 3), 5.0))
    hist.push(np.array([[1.0] * 3, [2.0] * 3]), np.zeros((2, 3)))
    np.testing.assert_array_equal(hist.feature()[:, 0], [5.0, 5.0, 1.0, 2.0])
    hist.push(np.array([[3.0] * 3, [4.0] * 3]), np.zeros((2, 3)))
    np.testing.assert_array_equal(hist.feature()[:, 0], [1.0, 2.0, 3.0, 4.0])
    # Ranges are clipped into the observation box.
    hist.push(np.array([[-1.0] * 3, [30.0] * 3]), np.zeros((2, 3)))
    np.testing.assert_array_equal(hist.feature()[:, 0], [3.0, 4.0, 0.0, 10.0])


def test_motion_history_rejects_misuse():
    hist = MotionHistory(n_frames=4, n_beams=3)
    with pytest.raises(RuntimeError, match="before reset"):
        hist.feature()
    with pytest.raises(ValueError, match="n_raw"):
        hist.reset(np.ones((2, 2)), np.zeros((2, 3)))
    hist.reset(np.ones((2, 6)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="poses"):
        hist.push(np.ones((2, 6)), np.zeros((1, 3)))


def test_goal_feature_distance_bearing_velocity():
    g = goal_feature(np.array([1.0, 1.0, math.pi / 2]), np.array([0.5, -0.2]), (1.0, 3.0))
    assert g.dtype == np.float32
    np.testing.assert_allclose(g, [2.0, 0.0, 0.5, -0.2], atol=1e-7)
    g = goal_feature(np.array([1.0, 1.0, math.pi / 2]), np.zeros(2), (0.0, 1.0))
    np.testing.assert_allclose(g[:2], [1.0, math.pi / 2], atol=1e-7)  # goal on the left
    g = goal_feature(np.array([0.0, 0.0, 0.0]), np.array([2.5, -5.0]), (0.0, -3.0), 2.0, 4.0)
    np.testing.assert_allclose(g, [3.0, -math.pi / 2, 2.0, -4.0], atol=1e-7)


def test_wrap_angle_and_bounds():
    np.testing.assert_allclose(
        wrap_angle([3 * math.pi / 2, -3 * math.pi / 2]), [-math.pi / 2, math.pi / 2]
    )
    b = observation_bounds(40, 216, 10.0, 2.0, 4.0)
    assert b["scan"][0].shape == (40, 216) and b["scan"][1].max() == 10.0
    np.testing.assert_array_equal(b["goal"][1][2:], [2.0, 4.0])
