"""Unicycle kinematics: velocity and acceleration limits, exact arcs, wrapping."""

from __future__ import annotations

import math

import pytest

from ssw.robot import jackal
from ssw.sim2d.kinematics import integrate_arc, limit_velocity, wrap_angle

DT = 0.05
J = jackal()


def test_acceleration_limit_from_rest():
    # 20 m/s^2 * 0.05 s = 1.0 m/s per step; 25 rad/s^2 * 0.05 s = 1.25 rad/s per step.
    assert limit_velocity(0.0, 0.0, 2.0, 0.0, J, DT) == pytest.approx((1.0, 0.0))
    assert limit_velocity(1.0, 0.0, 2.0, 0.0, J, DT) == pytest.approx((2.0, 0.0))
    assert limit_velocity(0.0, 0.0, 0.0, 4.0, J, DT) == pytest.approx((0.0, 1.25))
    assert limit_velocity(0.0, 3.75, 0.0, 4.0, J, DT) == pytest.approx((0.0, 4.0))
    assert limit_velocity(0.5, 0.5, 0.7, 0.2, J, DT) == pytest.approx((0.7, 0.2))  # within reach
    assert limit_velocity(2.0, -4.0, -2.0, 4.0, J, DT) == pytest.approx((1.0, -2.75))


def test_commands_are_clipped_to_the_limits():
    v, w = 0.0, 0.0
    for _ in range(10):
        v, w = limit_velocity(v, w, 5.0, -9.0, J, DT)
    assert (v, w) == (2.0, -4.0)


def test_pure_rotation_keeps_the_position():
    x, y, th = integrate_arc(1.0, -2.0, 0.3, 0.0, 2.0, 0.25)
    assert (x, y) == (1.0, -2.0)
    assert th == pytest.approx(0.8, abs=1e-15)


def test_straight_line():
    x, y, th = integrate_arc(1.0, 1.0, math.pi / 6, 2.0, 0.0, 0.5)
    assert (x, y, th) == pytest.approx((1.0 + math.cos(math.pi / 6), 1.5, math.pi / 6), abs=1e-15)


def test_arc_endpoint_is_exact():
    # v = 1, omega = 1 for pi/2 s: a quarter circle of radius 1 from (0, 0) heading +x -> (1, 1).
    x, y, th = integrate_arc(0.0, 0.0, 0.0, 1.0, 1.0, math.pi / 2)
    assert (x, y, th) == pytest.approx((1.0, 1.0, math.pi / 2), abs=1e-15)
    # Clockwise, from a rotated start: centre of the circle at start + rho * left normal.
    x0, y0, th0, v, w, t = 2.0, -1.0, 2.0, 1.5, -3.0, 0.4
    x, y, th = integrate_arc(x0, y0, th0, v, w, t)
    rho = v / w
    cx, cy = x0 - rho * math.sin(th0), y0 + rho * math.cos(th0)
    assert math.hypot(x - cx, y - cy) == pytest.approx(abs(rho), abs=1e-14)
    assert th == pytest.approx(wrap_angle(th0 + w * t), abs=1e-15)
    assert (x, y) == pytest.approx((cx + rho * math.sin(th), cy - rho * math.cos(th)), abs=1e-14)


def test_two_half_steps_equal_one_step():
    half = integrate_arc(0.3, 0.4, -1.0, 1.2, 2.5, DT / 2)
    two = integrate_arc(*half, 1.2, 2.5, DT / 2)
    one = integrate_arc(0.3, 0.4, -1.0, 1.2, 2.5, DT)
    assert two == pytest.approx(one, abs=1e-15)


def test_heading_wraps_to_minus_pi_pi():
    assert integrate_arc(0.0, 0.0, 3.0, 0.0, 4.0, 0.1)[2] == pytest.approx(3.4 - 2 * math.pi)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-math.pi) == -math.pi
