"""Drive a trained policy from a real robot's scan and odometry (the paper's sim-to-real step).

``PolicyRunner`` is transport-agnostic (the ROS node in ``ssw.deploy.ros_node`` is a thin shell
around it): feed it scans (``on_scan``) and odometry (``on_odom``) as they arrive, set a goal in
the odometry frame, and call ``step(now)`` at 20 Hz for a (v [m/s], omega [rad/s]) command.

It reproduces the simulator's observation exactly: each control tick takes two laser frames, the
newest scan at or before ``now`` and the one before it (the simulator's 40 Hz laser: first frame
at mid-step, second at the end; the one before is used when it is less than 2 frame periods
older, so a jittery 40 Hz scanner works), each resampled to the policy's beam
layout (``ScanAdapter``) and paired with the odometry heading at its timestamp for the heading
calibration of the 40-frame history (``ssw.task.observation.MotionHistory``). A scanner slower
than 40 Hz simply repeats frames.

Safety: the command is zero when there is no goal, when the goal is reached, or when the newest
scan or odometry is older than ``stale_after_s`` (0.25 s, the Jackal's command timeout); the
history restarts after a stale period so old frames never mix with new ones. Commands are clipped
to the robot's velocity limits (the robot's own controller applies the acceleration limits).

Timestamps are seconds on one clock (the ROS node uses the header stamps and ``rospy.get_time``).
A scan stamped after ``now`` waits for the tick at or after its stamp; when every scan is
stamped after ``now`` (a clock offset between the scanner driver and the caller) the oldest is
used rather than none. The odometry pose at a frame's stamp is linearly
interpolated between the two odometry samples around it (held at the ends).

Observation equivalence with ``ssw.envs.NavEnv``: feeding the runner the env's frames
(``world.scans()``) with the frame poses (``world.scan_poses()``) as odometry, at stamps
k * frame_dt, reproduces the env's observation bit for bit (tests/deploy/test_runner_env.py).
"""

from __future__ import annotations

import bisect
import logging
import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssw.deploy.scan_adapter import BeamLayout, ScanAdapter, ScanMsg
from ssw.policies.base import Policy
from ssw.robot import RobotModel, jackal
from ssw.task.observation import MotionHistory, goal_feature

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunnerConfig:
    """Timing and observation shape of the runner (defaults: the paper's, as in ssw.envs)."""

    control_dt: float = 0.05
    """Control period [s] (20 Hz)."""
    frame_dt: float = 0.025
    """Laser frame period the policy was trained with [s] (40 Hz: two frames per tick)."""
    stale_after_s: float = 0.25
    """Zero command when the newest scan or odometry is older than this [s]."""
    goal_tolerance_m: float = 0.3
    """Zero command within this distance of the goal [m] (the scenes' goal tolerance)."""
    n_frames: int = 40
    """Frames in the motion history."""
    n_beams: int = 216
    """Pooled beams per frame of the motion history."""

    def __post_init__(self) -> None:
        for name in ("control_dt", "frame_dt", "stale_after_s", "goal_tolerance_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"RunnerConfig.{name} must be a finite number >= 0, got {v}")
        if self.n_frames < 1 or self.n_beams < 1:
            raise ValueError(
                f"RunnerConfig: n_frames and n_beams must be >= 1, got {self.n_frames}, {self.n_beams}"
            )


class PolicyRunner:
    """A policy driven by timestamped scans and odometry: ``step(now)`` -> (v, omega).

    Args:
        policy: any ``ssw.policies.base.Policy`` (it sees "scan", "goal" and "raw_scan").
        robot: the robot model (velocity limits; default: the Jackal).
        layout: the beam layout the policy was trained on (default: the UTM-30LX).
        adapter: a configured ``ScanAdapter`` (yaw offset, below-min treatment); overrides
            ``layout``.
        config: timing and history shape.
    """

    def __init__(
        self,
        policy: Policy,
        robot: RobotModel | None = None,
        layout: BeamLayout | None = None,
        adapter: ScanAdapter | None = None,
        config: RunnerConfig | None = None,
    ) -> None:
        self.policy = policy
        self.robot = robot or jackal()
        self.cfg = config or RunnerConfig()
        self.adapter = adapter or ScanAdapter(layout or BeamLayout())
        lay = self.adapter.layout
        self.history = MotionHistory(
            self.cfg.n_frames, self.cfg.n_beams, fov_rad=lay.fov_rad, max_range=lay.range_max
        )
        self._scans: deque[tuple[float, np.ndarray]] = deque(maxlen=64)
        self._odom_t: deque[float] = deque(maxlen=256)
        self._odom: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=256)
        self.goal: np.ndarray | None = None
        self._started = False
        self.last_reason = "no goal"

    # ------------------------------------------------------------------ inputs
    def set_goal(self, x: float, y: float) -> None:
        """Goal (x, y) [m] in the odometry frame; restarts the episode's history."""
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"goal must be finite, got ({x}, {y})")
        self.goal = np.array([x, y], dtype=float)
        self._started = False
        self.policy.reset({"robot": self.robot, "dt": self.cfg.control_dt, "scene": None})

    def clear_goal(self) -> None:
        """Forget the goal: the command is zero until the next ``set_goal``."""
        self.goal = None
        self._started = False

    def on_scan(self, scan: ScanMsg | Any, stamp_s: float) -> None:
        """A scan (ScanMsg or a sensor_msgs/LaserScan) taken at ``stamp_s`` [s]."""
        if not isinstance(scan, ScanMsg):
            scan = ScanMsg.from_ros(scan)
        ranges = self.adapter(scan)
        if self._scans and stamp_s < self._scans[-1][0]:
            log.warning(
                "scan stamps went backwards (%.3f < %.3f); history restarted",
                stamp_s,
                self._scans[-1][0],
            )
            self._scans.clear()
            self._started = False
        self._scans.append((float(stamp_s), ranges))

    def on_odom(self, pose: Any, twist: Any, stamp_s: float) -> None:
        """Odometry pose (x, y, theta) [m, rad] and twist (v, omega) at ``stamp_s`` [s]."""
        pose = np.asarray(pose, dtype=float)
        twist = np.asarray(twist, dtype=float)
        if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(twist))):
            log.warning("non-finite odometry ignored")
            return
        if self._odom_t and stamp_s < self._odom_t[-1]:
            log.warning("odometry stamps went backwards; history restarted")
            self._odom_t.clear()
            self._odom.clear()
            self._started = False
        self._odom_t.append(float(stamp_s))
        self._odom.append((pose, twist))

    # ------------------------------------------------------------------ helpers
    def _scan_at(self, t: float) -> tuple[float, np.ndarray] | None:
        """The newest scan stamped at or before t (1 ns tolerance), or None."""
        best = None
        for stamp, r in self._scans:
            if stamp <= t + 1e-9:
                best = (stamp, r)
            else:
                break
        return best

    def _pose_at(self, t: float) -> np.ndarray:
        """Odometry pose at time t: linear interpolation (angle-aware) between samples."""
        ts = list(self._odom_t)
        i = bisect.bisect_left(ts, t)
        if i >= len(ts):
            return self._odom[-1][0]
        if i == 0 or ts[i] == t:  # before the first sample, or a sample exactly at t
            return self._odom[i][0]
        t0, t1 = ts[i - 1], ts[i]
        p0, p1 = self._odom[i - 1][0], self._odom[i][0]
        a = 0.0 if t1 <= t0 else (t - t0) / (t1 - t0)
        dth = (p1[2] - p0[2] + math.pi) % (2 * math.pi) - math.pi
        return np.array([p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]), p0[2] + a * dth])

    def _stop(self, reason: str) -> np.ndarray:
        if reason.split(" (")[0] != self.last_reason.split(" (")[0]:  # log changes, not ages
            log.info("policy runner: zero command (%s)", reason)
        self.last_reason = reason
        if reason.startswith("stale"):
            self._started = False
        return np.zeros(2)

    # ------------------------------------------------------------------ control
    def observation(self, now_s: float) -> dict[str, Any]:
        """Advance the history by one control tick and return the policy's observation."""
        f2 = self._scan_at(now_s)
        if f2 is None:  # every scan is stamped after now (clock skew): take the oldest
            f2 = self._scans[0]
        # Frame 1 is the simulator's mid-step frame, frame_dt before f2: the scan before f2 if
        # it is nearer to that instant than f2 itself (less than 2 frame_dt older), else f2
        # again (a scanner slower than 40 Hz repeats frames).
        f1 = self._scan_at(f2[0] - 2e-9)
        if f1 is None or f2[0] - f1[0] >= 2.0 * self.cfg.frame_dt:
            f1 = f2
        frames = np.stack([f1[1], f2[1]])
        poses = np.stack([self._pose_at(f1[0]), self._pose_at(f2[0])])
        if not self._started:
            self.history.reset(frames, poses)
            self._started = True
        else:
            self.history.push(frames, poses)
        pose, twist = self._odom[-1]
        goal = goal_feature(pose, twist, self.goal, self.robot.max_v, self.robot.max_w)
        return {"scan": self.history.feature(), "goal": goal, "raw_scan": f2[1]}

    def step(self, now_s: float) -> np.ndarray:
        """The command (v, omega) for the control tick at ``now_s`` [s]."""
        if self.goal is None:
            return self._stop("no goal")
        if not self._scans:
            return self._stop("stale scan (none received)")
        if not self._odom:
            return self._stop("stale odometry (none received)")
        if now_s - self._scans[-1][0] > self.cfg.stale_after_s:
            return self._stop(f"stale scan ({now_s - self._scans[-1][0]:.2f} s old)")
        if now_s - self._odom_t[-1] > self.cfg.stale_after_s:
            return self._stop(f"stale odometry ({now_s - self._odom_t[-1]:.2f} s old)")
        obs = self.observation(now_s)
        if obs["goal"][0] <= self.cfg.goal_tolerance_m:
            return self._stop("goal reached")
        cmd = np.asarray(self.policy.act(obs), dtype=float).reshape(2)
        if not np.all(np.isfinite(cmd)):
            return self._stop("policy returned a non-finite command")
        self.last_reason = "running"
        r = self.robot
        return np.array([np.clip(cmd[0], -r.max_v, r.max_v), np.clip(cmd[1], -r.max_w, r.max_w)])
