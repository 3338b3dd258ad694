"""What the trainer needs from an ``ssw.envs`` env: its new pooled frames, warm-up actions and
a light validation loop.

``step_frames(env)`` returns the pooled frames (frames_per_step, n_beams) [m] and headings [rad]
that the env's ``MotionHistory`` took in during the last ``reset``/``step``, computed from the
backend's ``scans()``/``scan_poses()`` with ``ssw.task.observation.pool_scan`` exactly as the
history pools them (float32, clipped to [0, range_max]); the replay buffer stores these frames
instead of the 40-frame observation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssw.robot import jackal
from ssw.seeding import split_seed
from ssw.task.action import paper_action_to_cmd
from ssw.task.observation import pool_scan

ACTION_LIMIT = 1.5


@dataclass(frozen=True)
class ScanGeometry:
    """The env's o_m geometry, as the replay buffer needs it."""

    n_frames: int
    n_beams: int
    frames_per_step: int
    fov_rad: float
    max_range: float


def scan_geometry(env: Any) -> ScanGeometry:
    u = env.unwrapped
    n_frames, n_beams = u.observation_space["scan"].shape
    return ScanGeometry(
        n_frames=int(n_frames),
        n_beams=int(n_beams),
        frames_per_step=int(u.laser.frames_per_step),
        fov_rad=float(u.laser.fov_rad),
        max_range=float(u.laser.range_max),
    )


def step_frames(env: Any, geom: ScanGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(pooled frames (fps, n_beams) float32 [m], headings (fps,) [rad]) of the last step/reset."""
    world = env.unwrapped.world
    raw = np.asarray(world.scans(), dtype=np.float32)
    pooled = np.clip(pool_scan(raw, geom.n_beams), 0.0, geom.max_range)
    headings = np.asarray(world.scan_poses(), dtype=np.float64)[:, 2]
    return pooled, headings


def goal_seeking_action(
    goal: np.ndarray, rng: np.random.Generator, noise: float, mode: str = "paper"
) -> np.ndarray:
    """Warm-up controller: turn toward the goal bearing, slow down when facing away; plus
    Gaussian noise. In the paper's action space (``mode`` "paper") the action's angle is
    omega [rad/s] and its norm is v [m/s]; in "vw" (``NetConfig.action_mode``) the same
    paper action is returned as the (v, omega) it maps to, so both modes drive alike."""
    bearing = float(goal[1])
    omega = float(np.clip(2.0 * bearing, -math.pi, math.pi))
    v = 0.3 + 1.0 * max(0.0, math.cos(bearing))
    a = v * np.array([math.cos(omega), math.sin(omega)]) + noise * rng.standard_normal(2)
    a = np.clip(a, -ACTION_LIMIT, ACTION_LIMIT)
    return a if mode == "paper" else paper_action_to_cmd(a, jackal())


def noise_scale(box: tuple[tuple[float, float], tuple[float, float]]) -> np.ndarray:
    """Per-axis factor on the exploration noise for an action box (low, high): the noise's
    sigma is in the paper box's units (half-width ``ACTION_LIMIT``), so another box ("vw":
    half-widths 1 m/s and 4 rad/s) scales it by its half-width / 1.5, the same exploration
    relative to the box. 1 on each axis for the paper's box."""
    lo, hi = np.asarray(box[0], dtype=np.float64), np.asarray(box[1], dtype=np.float64)
    return 0.5 * (hi - lo) / ACTION_LIMIT


def random_action(
    rng: np.random.Generator, box: tuple[tuple[float, float], tuple[float, float]] | None = None
) -> np.ndarray:
    """Uniform in the action box (low, high) per axis; the paper's box by default."""
    if box is None:
        return rng.uniform(-ACTION_LIMIT, ACTION_LIMIT, 2)
    return rng.uniform(box[0], box[1])


@dataclass
class EpisodeStats:
    """Running sums of one episode."""

    ret: float = 0.0
    r_ego: float = 0.0
    r_social: float = 0.0
    r_goal: float = 0.0
    steps: int = 0
    ego_violation_steps: int = 0
    social_violation_steps: int = 0

    def add(self, reward: float, info: dict[str, Any]) -> None:
        self.ret += float(reward)
        self.r_ego += float(info.get("r_ego", 0.0))
        self.r_social += float(info.get("r_social", 0.0))
        self.r_goal += float(info.get("r_goal", 0.0))
        self.steps += 1
        self.ego_violation_steps += int(bool(info.get("ego_violation", False)))
        self.social_violation_steps += int(int(info.get("social_violations", 0)) > 0)


def evaluate_policy(
    act: Any, env: Any, episodes: int, split: str = "val", first_index: int = 0
) -> dict[str, float | None]:
    """Run the deterministic ``act(obs) -> a`` on scenes split_seed(split, first_index + i).

    Returns success / collision / timeout rates, the mean return, the mean arriving time of
    successes [s] (None without successes) and the ego / social scores (1 - violating steps / steps) * 100.
    """
    n_ok = n_col = n_to = 0
    rets, times, ego, soc = [], [], [], []
    for i in range(episodes):
        seed = split_seed(split, first_index + i)
        obs, info = env.reset(seed=seed, options={"scene_seed": seed})
        st = EpisodeStats()
        while True:
            obs, r, term, trunc, info = env.step(np.asarray(act(obs), dtype=np.float32))
            st.add(r, info)
            if term or trunc:
                break
        outcome = info["outcome"]
        n_ok += outcome == "reached"
        n_col += outcome == "collision"
        n_to += outcome == "timeout"
        rets.append(st.ret)
        if outcome == "reached":
            times.append(float(info["t"]))
        ego.append(100.0 * (1 - st.ego_violation_steps / max(st.steps, 1)))
        soc.append(100.0 * (1 - st.social_violation_steps / max(st.steps, 1)))
    n = max(episodes, 1)
    return {
        "success_rate": n_ok / n,
        "collision_rate": n_col / n,
        "timeout_rate": n_to / n,
        "return": float(np.mean(rets)) if rets else 0.0,
        "arriving_time_s": float(np.mean(times)) if times else None,
        "ego_score": float(np.mean(ego)) if ego else 0.0,
        "social_score": float(np.mean(soc)) if soc else 0.0,
        "episodes": float(episodes),
    }
