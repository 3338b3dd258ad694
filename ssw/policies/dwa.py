"""Dynamic Window Approach (Fox, Burgard, Thrun 1997) on the raw laser frame.

Each control step:
1. **Dynamic window**: the (v, omega) reachable within one control period ``sim_period_s``
   from the measured velocity (``obs["goal"][2:4]``) under the robot's acceleration limits,
   intersected with the velocity limits: ``[v0 - a_v T, v0 + a_v T] x [w0 - a_w T, w0 + a_w T]``.
2. **Samples**: ``vx_samples`` x ``vtheta_samples`` evenly spaced over the window (plus v = 0, so
   rotating in place, always collision-free for a round robot, is always a candidate).
3. **Rollout**: every sample is held for ``sim_time_s`` on the unicycle (exact arcs), points every
   ``rollout_step_s``; all samples at once (numpy, (S, T) arrays).
4. **Admissibility**: a trajectory whose footprint (radius + ``footprint_padding_m``) comes within
   0 of any laser point within ``obstacle_range_m`` during the horizon is rejected (as the ROS
   planner rejects trajectories through lethal costmap cells).
5. **Objective** (Fox 1997, Eq. 14, with each term normalised to [0, 1]):
   ``G = alpha * heading + beta * dist + gamma * velocity`` where heading = 1 - |angle of the goal
   seen from the pose at ``heading_time_s``| / pi, dist = min clearance along the trajectory
   (beyond the padding) capped at ``clearance_cap_m`` / cap, velocity = v / v_max; plus
   ``goal_w`` * (progress toward the goal: current distance minus the closest approach along the
   trajectory, / (v_max * sim_time)), the ROS planner's gdist term, which keeps the robot from
   orbiting the goal.

Parameters and where they come from (jackal_navigation/params: base_local_planner_params.yaml,
costmap_common_params.yaml; the Jackal runs base_local_planner with ``dwa: true``):
- sim_time 2.0 s, vx_samples 6, vtheta_samples 20, controller_frequency 20 Hz
  (so the window period 0.05 s), heading_scoring_timestep 0.8 s: as the Jackal's defaults;
- footprint_padding 0.1 m and obstacle_range 2.5 m: as the Jackal's costmap; the clearance term
  saturates at 0.5 m (twice the Jackal's inflation_radius 0.25 m);
- velocity / acceleration limits: the robot's own (``ssw.robot.jackal()``: 20 m/s^2, 25 rad/s^2,
  4 rad/s), except the cruise cap v_max 1.0 m/s, the cap shared by all baselines here (the ROS
  default max_vel_x is 0.5 m/s, the hardware 2.0 m/s);
- alpha, beta, gamma = 2.0, 0.2, 0.2 as in Fox et al.'s experiments; goal_w 1.0 (the ROS
  gdist_scale);
- min_vel_x 0.1 m/s (the Jackal's): as base_local_planner, the best admissible *forward*
  trajectory (v >= min_vel_x) is taken whenever there is one, and only otherwise a rotation in
  place (then standing still). Without it (min_vel_x = 0, Fox's plain argmax) the robot stops
  for good in front of an obstacle between it and the goal, where standing still facing the
  goal outscores every arc that turns away: 46/60 vs 53/60 successes on validation mapless
  scenes (fixed target), the rest timeouts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from ssw.policies.laser_points import default_angles, default_range_max, scan_points
from ssw.robot import RobotModel, jackal


@dataclass(frozen=True)
class DWAConfig:
    """DWA parameters (see the module docstring for their sources)."""

    sim_time_s: float = 2.0  # rollout horizon [s]
    rollout_step_s: float = 0.15  # time between rollout points [s] (<= 0.15 m apart at 1 m/s)
    sim_period_s: float = 0.05  # dynamic window period = control period [s]
    vx_samples: int = 6
    vtheta_samples: int = 20
    v_max_mps: float = 1.0  # cruise cap [m/s] (clipped to the robot's max_v)
    v_min_mps: float = 0.0  # no reversing [m/s]
    footprint_padding_m: float = 0.1  # added to the robot radius for collisions [m]
    obstacle_range_m: float = 2.5  # laser hits beyond this are ignored [m]
    beam_pool: int = 4  # keep the closest hit of every this many beams (1 deg at 0.25 deg)
    clearance_cap_m: float = 0.5  # clearance term saturates here [m]
    heading_time_s: float = 0.8  # heading scored at the pose reached after this [s]
    alpha: float = 2.0  # heading weight
    beta: float = 0.2  # clearance weight
    gamma: float = 0.2  # velocity weight
    goal_w: float = 1.0  # goal progress weight
    min_vel_x: float = 0.1  # > 0: ROS's order, forward (v >= this) first, then turn in place


def dynamic_window(
    v0: float, w0: float, robot: RobotModel, cfg: DWAConfig
) -> tuple[float, float, float, float]:
    """(v_lo, v_hi, w_lo, w_hi): velocities reachable in one window period, within limits."""
    T = cfg.sim_period_s
    v_max = min(cfg.v_max_mps, robot.max_v)
    v_lo = max(cfg.v_min_mps, v0 - robot.max_acc_v * T)
    v_hi = min(v_max, v0 + robot.max_acc_v * T)
    if v_lo > v_hi:  # measured speed outside the limits: the nearest reachable edge
        v_lo = v_hi = v_hi if v0 > v_max else v_lo
    w_lo = max(-robot.max_w, w0 - robot.max_acc_w * T)
    w_hi = min(robot.max_w, w0 + robot.max_acc_w * T)
    if w_lo > w_hi:
        w_lo = w_hi = w_hi if w0 > robot.max_w else w_lo
    return v_lo, v_hi, w_lo, w_hi


def rollout_arcs(v: np.ndarray, w: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Exact unicycle poses from the origin, heading 0, for commands (S,) at times (T,).

    Returns (S, T, 3): x, y, theta."""
    v = v[:, None]
    w = w[:, None]
    t = times[None, :]
    th = w * t
    small = np.abs(w) < 1e-9
    w_safe = np.where(small, 1.0, w)
    x = np.where(small, v * t, v / w_safe * np.sin(th))
    y = np.where(small, 0.0, v / w_safe * (1.0 - np.cos(th)))
    return np.stack([x, y, th], axis=-1)


def trajectory_clearance(traj_xy: np.ndarray, points: np.ndarray, stop_m: float) -> np.ndarray:
    """Smallest centre-to-point distance [m] along each trajectory (S, T, 2) -> (S,).

    A trajectory's scan stops at its first pose closer than ``stop_m`` (it is rejected anyway),
    so its value is then only known to be < stop_m."""
    S, T = traj_xy.shape[:2]
    flat = np.ascontiguousarray(traj_xy, dtype=np.float64).reshape(S * T, 2)
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    return _trajectory_min(flat, S, T, pts, stop_m)


@njit(cache=True)
def _trajectory_min(c, S, T, p, stop_m):  # pragma: no cover - compiled
    out = np.empty(S)
    stop2 = stop_m * stop_m
    for s in range(S):
        best = np.inf
        for t in range(T):
            i = s * T + t
            for j in range(p.shape[0]):
                dx = c[i, 0] - p[j, 0]
                dy = c[i, 1] - p[j, 1]
                d2 = dx * dx + dy * dy
                if d2 < best:
                    best = d2
            if best < stop2:
                break
        out[s] = math.sqrt(best)
    return out


class DWAPolicy:
    """Dynamic Window Approach over (v, omega), vectorised over its samples (not privileged)."""

    name = "dwa"
    privileged = False

    def __init__(
        self,
        cfg: DWAConfig | None = None,
        robot: RobotModel | None = None,
        angles: np.ndarray | None = None,
        range_max: float | None = None,
    ):
        self.cfg = cfg or DWAConfig()
        self.robot = robot or jackal()
        self.angles = np.asarray(angles, dtype=float) if angles is not None else None
        self.range_max = range_max
        c = self.cfg
        n_t = int(round(c.sim_time_s / c.rollout_step_s))
        self.times = c.rollout_step_s * np.arange(1, n_t + 1)
        self.i_heading = int(np.argmin(np.abs(self.times - c.heading_time_s)))
        self.last_window: tuple[float, float, float, float] | None = None
        self.last_admissible: int = 0

    def reset(self, scene_info: dict[str, Any]) -> None:
        self.robot = scene_info.get("robot", self.robot) or self.robot
        dt = scene_info.get("dt")
        if dt is not None and abs(dt - self.cfg.sim_period_s) > 1e-12:
            from dataclasses import replace

            self.cfg = replace(self.cfg, sim_period_s=float(dt))

    def samples(self, v0: float, w0: float) -> tuple[np.ndarray, np.ndarray]:
        """The (v, omega) grid over the dynamic window, (S,) each."""
        c = self.cfg
        v_lo, v_hi, w_lo, w_hi = dynamic_window(v0, w0, self.robot, c)
        self.last_window = (v_lo, v_hi, w_lo, w_hi)
        vs = np.unique(np.append(np.linspace(v_lo, v_hi, c.vx_samples), v_lo))
        ws = np.linspace(w_lo, w_hi, c.vtheta_samples)
        if w_lo <= 0.0 <= w_hi:
            ws = np.unique(np.append(ws, 0.0))  # driving straight is always a candidate
        V, W = np.meshgrid(vs, ws, indexing="ij")
        return V.ravel(), W.ravel()

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        c, robot = self.cfg, self.robot
        ranges = np.asarray(obs["raw_scan"], dtype=float)
        if self.angles is None or len(self.angles) != len(ranges):
            self.angles = default_angles(len(ranges))
        if self.range_max is None:
            self.range_max = default_range_max()
        goal = np.asarray(obs["goal"], dtype=float)
        dist, bearing, v0, w0 = goal[0], goal[1], goal[2], goal[3]
        gx, gy = dist * math.cos(bearing), dist * math.sin(bearing)
        pts = scan_points(
            _pool_min(ranges, c.beam_pool),
            _pool_mean(self.angles, c.beam_pool),
            robot,
            self.range_max,
            c.obstacle_range_m,
        )

        v, w = self.samples(float(v0), float(w0))
        traj = rollout_arcs(v, w, self.times)  # (S, T, 3)
        stop = robot.radius_m + c.footprint_padding_m
        clear_min = trajectory_clearance(traj[..., :2], pts, stop) - robot.radius_m  # (S,) [m]
        admissible = (clear_min > c.footprint_padding_m) | (v <= 1e-9)
        if not np.any(admissible):  # already inside the padding: the least bad sample
            admissible = clear_min >= clear_min.max() - 1e-9
        self.last_admissible = int(admissible.sum())

        hp = traj[:, self.i_heading]
        ang = np.arctan2(gy - hp[:, 1], gx - hp[:, 0]) - hp[:, 2]
        heading = 1.0 - np.abs(np.arctan2(np.sin(ang), np.cos(ang))) / math.pi
        dist_term = np.clip(clear_min - c.footprint_padding_m, 0.0, c.clearance_cap_m)
        dist_term /= c.clearance_cap_m
        v_max = min(c.v_max_mps, robot.max_v)
        vel_term = v / v_max
        # Closest approach to the goal along the horizon (passing through it counts fully).
        to_goal = np.hypot(gx - traj[..., 0], gy - traj[..., 1]).min(axis=1)
        progress = (dist - to_goal) / (v_max * c.sim_time_s)
        score = c.alpha * heading + c.beta * dist_term + c.gamma * vel_term + c.goal_w * progress
        ok = admissible
        if c.min_vel_x > 0.0:  # ROS order: a forward move if any is safe, else turn in place
            fwd = admissible & (v >= c.min_vel_x - 1e-12)
            ok = fwd if np.any(fwd) else admissible & (v <= 1e-9)
            if not np.any(ok):
                ok = admissible
        score = np.where(ok, score, -np.inf)
        i = int(np.argmax(score))
        return np.array([v[i], w[i]])


def _pool_min(x: np.ndarray, k: int) -> np.ndarray:
    """Min over consecutive groups of k (the last group may be shorter)."""
    if k <= 1:
        return x
    n = len(x)
    pad = (-n) % k
    xp = np.concatenate([x, np.full(pad, np.inf)]) if pad else x
    return xp.reshape(-1, k).min(axis=1)


def _pool_mean(x: np.ndarray, k: int) -> np.ndarray:
    """Mean over consecutive groups of k (the last group may be shorter)."""
    if k <= 1:
        return x
    starts = np.arange(0, len(x), k)
    return np.add.reduceat(x, starts) / np.diff(np.append(starts, len(x)))
