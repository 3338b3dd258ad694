"""The skid-steer drive: wheel-rate formula, the 2D sim's rate limiting, twist feedback, and
how well the achieved (v, omega) tracks the command (steady state, last 1.5 s of 3 s)."""

from __future__ import annotations

import pytest

from ssw.bullet import BulletConfig, SkidSteerDrive, World, wheel_rates
from ssw.bullet.parity import tracking
from ssw.robot import jackal
from ssw.sim2d.kinematics import integrate_arc, limit_velocity

COMMANDS = [(1.0, 0.0), (2.0, 0.0), (0.0, 1.0), (0.5, 0.5), (1.0, -1.0), (0.3, 2.0)]


def test_wheel_rates_of_the_skid_steer_drive():
    r = jackal()
    s = 1.5 * 2 * 0.1878  # effective separation: multiplier x track width
    left, right = wheel_rates(0.8, 1.2, r)
    assert left == pytest.approx((0.8 - 1.2 * s / 2) / 0.098)
    assert right == pytest.approx((0.8 + 1.2 * s / 2) / 0.098)
    assert wheel_rates(0.5, 0.0, r) == pytest.approx((0.5 / 0.098, 0.5 / 0.098))


def test_reference_is_rate_limited_like_the_2d_sim():
    r = jackal()
    drive = SkidSteerDrive(r, 0.05, feedback_time_s=0.0)
    ref2d = (0.0, 0.0)
    refs = []
    for cmd in [(2.0, 4.0), (2.0, 4.0), (-1.0, -4.0), (5.0, 9.0)]:
        left, right = drive.command(*cmd)
        ref2d = limit_velocity(*ref2d, *cmd, r, 0.05)
        assert drive.ref == ref2d
        assert (left, right) == wheel_rates(*ref2d, r)  # open loop: no correction
        refs.append(drive.ref)
    # at most 1 m/s and 1.25 rad/s per 0.05 s step; clipped to 2 m/s and 4 rad/s
    assert refs == pytest.approx([(1.0, 1.25), (2.0, 2.5), (1.0, 1.25), (2.0, 2.5)])


def test_feedback_integrates_the_pose_error_and_clamps_it():
    r = jackal()
    drive = SkidSteerDrive(r, 0.05, feedback_time_s=0.25, max_error_m=0.1, max_error_rad=0.1)
    drive.command(0.5, 0.4)  # ref (0.5, 0.4) after one step from rest
    p0 = (0.0, 0.0, 0.0)
    exact = integrate_arc(*p0, 0.5, 0.4, 0.05)
    v, w = drive.observe(p0, exact)  # the body followed the reference arc exactly
    assert (v, w) == pytest.approx((0.5, 0.4), abs=1e-9)
    assert (drive.err_s, drive.err_theta) == pytest.approx((0.0, 0.0), abs=1e-9)
    drive.observe(p0, (0.0, 0.0, 0.0))  # it did not move at all
    assert (drive.err_s, drive.err_theta) == pytest.approx((0.025, 0.02))
    left, right = drive.command(0.5, 0.4)
    assert (left, right) == pytest.approx(wheel_rates(0.5 + 0.025 / 0.25, 0.4 + 0.02 / 0.25, r))
    for _ in range(20):  # blocked: the errors stop at the clamp
        drive.observe(p0, p0)
    assert (drive.err_s, drive.err_theta) == (0.1, 0.1)


@pytest.mark.parametrize(
    ("feedback", "v_tol", "w_abs", "w_rel"), [(0.25, 0.01, 0.03, 0.03), (0.0, 0.05, 0.01, 0.2)]
)
def test_achieved_twist_tracks_the_command(kit, feedback, v_tol, w_abs, w_rel):
    """With the default feedback the steady mean error is <= 0.01 m/s and <= 0.03 rad/s + 3 %;
    the open-loop skid steer slips: omega within 20 % (PyBullet's tyres are not the Jackal's)."""
    with World(laser=kit.exact, config=BulletConfig(feedback_time_s=feedback)) as w:
        rows = tracking(w, COMMANDS)
    for cmd, (v, om), _ in rows:
        assert abs(v - cmd[0]) <= v_tol, f"{cmd}: v {v:.3f}"
        assert abs(om - cmd[1]) <= w_abs + w_rel * abs(cmd[1]), f"{cmd}: omega {om:.3f}"
