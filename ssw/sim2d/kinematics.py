"""Differential-drive (unicycle) kinematics with velocity and acceleration limits.

Model of one control step of length dt [s]:

1. The command (v, omega) is clipped to |v| <= max_v, |omega| <= max_w.
2. The achieved (v, omega) moves toward it by at most max_acc_v * dt and max_acc_w * dt
   (Jackal: 20 m/s^2 and 25 rad/s^2, so 1.0 m/s and 1.25 rad/s per 0.05 s step).
3. The new (v, omega) is held for the whole step and the pose follows the exact arc.

Plain-float functions: a handful of scalar operations is cheaper in Python than a numpy or
numba call.
"""

from __future__ import annotations

import math

from ssw.robot import RobotModel

_TWO_PI = 2.0 * math.pi
# Below this |omega| [rad/s] the arc is integrated as a straight line (avoids v/omega blow-up;
# the arc's error against the line is v * omega * t^2 / 2 < 1e-12 m here).
_STRAIGHT_OMEGA = 1e-9


def wrap_angle(a: float) -> float:
    """Angle to [-pi, pi)."""
    return a - _TWO_PI * math.floor((a + math.pi) / _TWO_PI)


def _toward(current: float, target: float, max_delta: float) -> float:
    if target > current + max_delta:
        return current + max_delta
    if target < current - max_delta:
        return current - max_delta
    return target


def limit_velocity(
    v: float, omega: float, v_cmd: float, omega_cmd: float, robot: RobotModel, dt: float
) -> tuple[float, float]:
    """Achieved (v [m/s], omega [rad/s]) after one step of ``dt`` [s] from (v, omega)."""
    v_cmd = min(max(v_cmd, -robot.max_v), robot.max_v)
    omega_cmd = min(max(omega_cmd, -robot.max_w), robot.max_w)
    return (
        _toward(v, v_cmd, robot.max_acc_v * dt),
        _toward(omega, omega_cmd, robot.max_acc_w * dt),
    )


def integrate_arc(
    x: float, y: float, theta: float, v: float, omega: float, t: float
) -> tuple[float, float, float]:
    """Pose after driving at constant (v [m/s], omega [rad/s]) for ``t`` [s] (exact arc).

    The heading is wrapped to [-pi, pi).
    """
    if abs(omega) < _STRAIGHT_OMEGA:
        return x + v * t * math.cos(theta), y + v * t * math.sin(theta), wrap_angle(theta)
    th1 = theta + omega * t
    rho = v / omega
    return (
        x + rho * (math.sin(th1) - math.sin(theta)),
        y - rho * (math.cos(th1) - math.cos(theta)),
        wrap_angle(th1),
    )
