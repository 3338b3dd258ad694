"""The Jackal's drive in the 3D world: (v, omega) -> wheel rates of a skid-steer drive.

Per control step (``SkidSteerDrive.command``):

1. The command is clipped to the robot's limits and rate-limited exactly as the 2D sim does
   (``ssw.sim2d.kinematics.limit_velocity``, from the previous limited command, as a
   diff-drive controller does): this is the reference (v_ref, omega_ref) of the step.
2. Optional twist feedback (``feedback_time_s`` > 0, the default): a skid-steer turns by
   dragging its tyres sideways, so the body's yaw rate is not what the wheel rates promise.
   In PyBullet (box floor, mu = 0.5) the achieved omega is 0.74-0.94 of the command and
   depends on it; the Jackal's 1.5 multiplier was tuned on the real robot. The drive
   therefore integrates the step-mean error of the body's twist, as measured from its pose
   (odometry with an IMU): the along-track distance error e_s = sum(v_ref dt - s) and the
   heading error e_theta = sum(omega_ref dt - dtheta), each clamped to
   ``max_error_m`` / ``max_error_rad`` (so a blocked robot does not wind up), and adds
   e / feedback_time_s to the reference. ``feedback_time_s = 0`` is the open-loop drive.
3. The wheel rates of a skid-steer drive: (v -+ omega s / 2) / r_wheel with the effective
   separation s = ``separation_multiplier`` (1.5) x the track width.
"""

from __future__ import annotations

import math

from ssw.robot import RobotModel
from ssw.sim2d.kinematics import limit_velocity, wrap_angle


def wheel_rates(v: float, omega: float, robot: RobotModel) -> tuple[float, float]:
    """Skid-steer wheel rates (left, right) [rad/s] for (v [m/s], omega [rad/s])."""
    half = 0.5 * robot.separation_multiplier * robot.wheel_separation_m
    r = robot.wheel_radius_m
    return (v - omega * half) / r, (v + omega * half) / r


class SkidSteerDrive:
    """Reference twist, twist feedback and wheel rates of one robot (module docstring)."""

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        feedback_time_s: float = 0.25,
        max_error_m: float = 0.1,
        max_error_rad: float = 0.1,
    ) -> None:
        self.robot = robot
        self.dt = float(dt)
        self.feedback_time_s = float(feedback_time_s)
        self.max_error_m = float(max_error_m)
        self.max_error_rad = float(max_error_rad)
        self.reset()

    def reset(self) -> None:
        self.ref = (0.0, 0.0)  # limited command (v [m/s], omega [rad/s]) of the last step
        self.err_s = 0.0  # along-track distance the body is behind the reference [m]
        self.err_theta = 0.0  # heading the body is behind the reference [rad]

    def command(self, v_cmd: float, omega_cmd: float) -> tuple[float, float]:
        """Wheel rates (left, right) [rad/s] for this step's command; updates ``ref``."""
        r = self.robot
        v, w = limit_velocity(self.ref[0], self.ref[1], v_cmd, omega_cmd, r, self.dt)
        self.ref = (v, w)
        if self.feedback_time_s > 0.0:
            v = min(max(v + self.err_s / self.feedback_time_s, -r.max_v), r.max_v)
            w = min(max(w + self.err_theta / self.feedback_time_s, -r.max_w), r.max_w)
        return wheel_rates(v, w, r)

    def observe(
        self, pose0: tuple[float, float, float], pose1: tuple[float, float, float]
    ) -> tuple[float, float]:
        """Account the step from ``pose0`` to ``pose1`` (x, y, theta); returns the step-mean
        achieved (v [m/s], omega [rad/s])."""
        dth = wrap_angle(pose1[2] - pose0[2])
        mid = pose0[2] + 0.5 * dth
        chord = (pose1[0] - pose0[0]) * math.cos(mid) + (pose1[1] - pose0[1]) * math.sin(mid)
        half = 0.5 * abs(dth)
        s = chord * (half / math.sin(half)) if half > 1e-9 else chord  # arc length
        v_ref, w_ref = self.ref
        lim_s, lim_t = self.max_error_m, self.max_error_rad
        self.err_s = min(max(self.err_s + v_ref * self.dt - s, -lim_s), lim_s)
        self.err_theta = min(max(self.err_theta + w_ref * self.dt - dth, -lim_t), lim_t)
        return s / self.dt, dth / self.dt
