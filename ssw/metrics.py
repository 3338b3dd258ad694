"""Evaluation metrics from ``EpisodeRecord``s only: one implementation for both backends.

Per episode (:func:`episode_metrics`), with N = the number of control steps (commands) and the
per-step quantities read from ``record.states[1:]`` (the state after each command):

- **success / collision / timeout / fault**: the record's outcome.
- **arriving time** [s]: the episode's duration, defined for successes only.
- **ego score** = (1 - k/N)·100, k = steps with an ego-zone violation: a collision, or the
  closest pedestrian/obstacle surface nearer than r_i + 0.4 m to the robot centre
  (``ssw.task.reward.ego_reward``, the same function the reward uses).
- **social score** = (1 - m/N)·100, m = steps with at least one social violation
  (``record.social_violations`` as the env counted it; recomputed from the states with
  ``ssw.task.reward.social_violations`` when the record has none).
- **straight-line time** [s]: the lower bound on the arriving time, (|goal - start| - goal
  tolerance) / max speed (the Jackal's 2.0 m/s unless given): driving straight at full speed from
  the start. Reported over the same successes as the arriving time, next to it.
- **path length** [m]: sum of the robot's planar displacements between consecutive states.
- **minimum pedestrian clearance** [m]: the smallest surface-to-surface distance between the
  robot's footprint circle (r_i) and any active pedestrian's bounding circle over all states
  (the initial one included; NaN when no pedestrian is ever present).
- **time standing still** [s]: dt x the number of steps whose achieved speed |v| < 0.05 m/s
  (the "freezing robot"); also as a fraction of N.
- **proximity intrusions**: for each zone radius (0.45 m and 1.2 m: Hall's intimate and personal
  distances), the fraction of steps at which some active pedestrian's bounding circle is
  within that distance of the robot's footprint circle (surface-to-surface clearance < zone).

Across episodes (:func:`summarize`): rates with Wilson score intervals; means with percentile
bootstrap intervals (seeded, computed on the sorted values, so the result does not depend on the
order of the episodes). Arriving time and path length average over successes only; the minimum
pedestrian clearance over episodes that had pedestrians; everything else over all episodes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from ssw.task.reward import RewardConfig, ego_reward, social_violations
from ssw.types import EpisodeRecord, Outcome

#: Speed below which the robot counts as standing still [m/s].
FREEZE_SPEED_MPS = 0.05
#: Proximity zones around the robot's surface [m] (intimate, personal).
PROXIMITY_ZONES_M = (0.45, 1.2)
#: Max speed of the straight-line time [m/s] (the Jackal's, ssw.robot.jackal().max_v).
MAX_SPEED_MPS = 2.0
#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054
#: Bootstrap resamples for the interval of a mean.
N_BOOTSTRAP = 2000


# --------------------------------------------------------------------------- per episode


@dataclass(frozen=True)
class EpisodeMetrics:
    """One episode's metrics and the counts behind them (all plain floats/ints/strs: JSON-able)."""

    outcome: str  # Outcome value
    steps: int  # N: control steps
    dt_s: float  # control step [s]
    duration_s: float  # simulated time [s]
    ego_violation_steps: int  # k
    social_violation_steps: int  # m
    path_length_m: float
    min_ped_clearance_m: float  # NaN without pedestrians
    still_steps: int  # steps with |v| < FREEZE_SPEED_MPS
    intrusion_045_steps: int  # steps with a pedestrian within 0.45 m of the robot's surface
    intrusion_120_steps: int  # ... within 1.2 m
    straight_time_s: float = math.nan  # the straight-line time at max speed [s]; NaN: unknown

    @property
    def success(self) -> bool:
        return self.outcome == Outcome.REACHED.value

    @property
    def collision(self) -> bool:
        return self.outcome == Outcome.COLLISION.value

    @property
    def timeout(self) -> bool:
        return self.outcome == Outcome.TIMEOUT.value

    @property
    def fault(self) -> bool:
        return self.outcome == Outcome.FAULT.value

    @property
    def arriving_time_s(self) -> float:
        """Duration of a successful episode [s]; NaN otherwise."""
        return self.duration_s if self.success else math.nan

    @property
    def ego_score(self) -> float:
        """(1 - k/N)·100 (the paper); 100 for an episode without steps."""
        return _score(self.ego_violation_steps, self.steps)

    @property
    def social_score(self) -> float:
        """(1 - m/N)·100 (the paper)."""
        return _score(self.social_violation_steps, self.steps)

    @property
    def still_time_s(self) -> float:
        return self.still_steps * self.dt_s

    @property
    def intrusion_045(self) -> float:
        """Fraction of steps with a pedestrian within 0.45 m of the robot's surface."""
        return self.intrusion_045_steps / self.steps if self.steps else 0.0

    @property
    def intrusion_120(self) -> float:
        """Fraction of steps with a pedestrian within 1.2 m of the robot's surface."""
        return self.intrusion_120_steps / self.steps if self.steps else 0.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["min_ped_clearance_m"] = _json_float(self.min_ped_clearance_m)
        d["straight_time_s"] = _json_float(self.straight_time_s)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EpisodeMetrics:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        missing = sorted(names - set(d) - {"straight_time_s"})
        if unknown or missing:
            raise ValueError(
                f"episode metrics: unknown keys {unknown}, missing keys {missing}"
                if unknown
                else f"episode metrics: missing keys {missing}"
            )
        kw = dict(d)
        if kw.get("straight_time_s") is None:  # NaN in JSON, or a record from before the field
            kw["straight_time_s"] = math.nan
        if kw["min_ped_clearance_m"] is None:
            kw["min_ped_clearance_m"] = math.nan
        return cls(**kw)


def _score(violations: int, steps: int) -> float:
    return (1.0 - violations / steps) * 100.0 if steps else 100.0


def _json_float(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def ped_clearances(state: Any) -> np.ndarray:
    """Surface-to-surface distances [m] from the robot's footprint circle to each active
    pedestrian's bounding circle (negative when overlapping)."""
    if len(state.ped_radius) == 0:
        return np.zeros(0)
    act = np.asarray(state.ped_active, dtype=bool)
    rel = np.asarray(state.ped_pos)[act] - np.asarray(state.pose)[:2]
    return np.hypot(rel[:, 0], rel[:, 1]) - state.robot_radius - np.asarray(state.ped_radius)[act]


def episode_metrics(
    record: EpisodeRecord,
    reward_cfg: RewardConfig | None = None,
    freeze_speed_mps: float = FREEZE_SPEED_MPS,
    zones_m: tuple[float, float] = PROXIMITY_ZONES_M,
    max_speed_mps: float = MAX_SPEED_MPS,
) -> EpisodeMetrics:
    """The metrics of one episode (module docstring gives every definition)."""
    reward_cfg = reward_cfg if reward_cfg is not None else RewardConfig()
    n = record.steps
    after = record.states[1:]
    if len(after) != n:
        raise ValueError(
            f"episode record has {len(record.states)} states for {n} commands "
            "(expected commands + 1)"
        )
    ego_k = sum(1 for s in after if ego_reward(s, reward_cfg)[1])
    if record.social_violations is not None:
        sv = np.asarray(record.social_violations)
        if sv.shape != (n,):
            raise ValueError(f"social_violations has shape {sv.shape}, expected ({n},)")
        social_m = int(np.count_nonzero(sv > 0))
    else:
        social_m = sum(1 for s in after if social_violations(s, reward_cfg)[0] > 0)
    xy = np.array([s.pose[:2] for s in record.states], dtype=np.float64).reshape(-1, 2)
    path = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
    min_clear = math.inf
    still = in_a = in_b = 0
    for i, s in enumerate(record.states):
        c = ped_clearances(s)
        cmin = float(c.min()) if len(c) else math.inf
        min_clear = min(min_clear, cmin)
        if i == 0:  # the per-step counts cover the N states after the commands
            continue
        in_a += cmin < zones_m[0]
        in_b += cmin < zones_m[1]
        still += abs(float(s.velocity[0])) < freeze_speed_mps
    if math.isinf(min_clear):
        min_clear = math.nan  # no pedestrian was ever present
    sc = record.scene
    gap = math.hypot(sc.robot.goal[0] - sc.robot.start[0], sc.robot.goal[1] - sc.robot.start[1])
    straight = max(0.0, gap - sc.goal_tolerance_m) / max_speed_mps
    return EpisodeMetrics(
        outcome=record.outcome.value,
        steps=n,
        dt_s=float(record.scene.dt),
        duration_s=float(record.duration_s) if record.states else 0.0,
        ego_violation_steps=int(ego_k),
        social_violation_steps=int(social_m),
        path_length_m=path,
        min_ped_clearance_m=min_clear,
        still_steps=int(still),
        intrusion_045_steps=int(in_a),
        intrusion_120_steps=int(in_b),
        straight_time_s=straight,
    )


# --------------------------------------------------------------------------- intervals


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for k successes in n trials (as fractions); (nan, nan) for n = 0."""
    if n <= 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"wilson_interval: need 0 <= k <= n, got k={k}, n={n}")
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # The exact bounds at the edges are 0 and 1; don't leave rounding noise there.
    return (0.0 if k == 0 else lo), (1.0 if k == n else hi)


def bootstrap_ci(
    values: Sequence[float] | np.ndarray,
    level: float = 0.95,
    n_boot: int = N_BOOTSTRAP,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean; seeded and independent of the values' order.

    (nan, nan) for no values; (x, x) for one value.
    """
    x = np.sort(np.asarray(values, dtype=np.float64))
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1:
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(x), size=(n_boot, len(x)))
    means = x[idx].mean(axis=1)
    a = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [a, 1.0 - a])
    return float(lo), float(hi)


# --------------------------------------------------------------------------- summaries


@dataclass(frozen=True)
class Estimate:
    """A summary statistic with its 95 % interval: a rate (Wilson) or a mean (bootstrap)."""

    value: float
    lo: float
    hi: float
    n: int  # episodes it averages over
    std: float = math.nan  # sample standard deviation (means only; 0 for one value)


def rate(flags: Iterable[bool]) -> Estimate:
    """Fraction of true flags with its Wilson interval."""
    f = [bool(x) for x in flags]
    k, n = sum(f), len(f)
    lo, hi = wilson_interval(k, n)
    return Estimate(k / n if n else math.nan, lo, hi, n)


def mean(values: Iterable[float], seed: int = 0) -> Estimate:
    """Mean (NaNs dropped) with sample std and the bootstrap interval."""
    x = np.array([v for v in values if not math.isnan(v)], dtype=np.float64)
    if len(x) == 0:
        return Estimate(math.nan, math.nan, math.nan, 0)
    lo, hi = bootstrap_ci(x, seed=seed)
    std = float(x.std(ddof=1)) if len(x) > 1 else 0.0
    return Estimate(float(x.mean()), lo, hi, len(x), std)


#: Summary metric name -> (kind, description with unit). Rates are fractions in [0, 1].
SUMMARY_METRICS: dict[str, tuple[str, str]] = {
    "success_rate": ("rate", "success rate"),
    "collision_rate": ("rate", "collision rate"),
    "timeout_rate": ("rate", "timeout rate"),
    "arriving_time_s": ("mean", "arriving time over successes [s]"),
    "straight_time_s": ("mean", "straight-line time at max speed over the same successes [s]"),
    "ego_score": ("mean", "ego score (0-100)"),
    "social_score": ("mean", "social score (0-100)"),
    "path_length_m": ("mean", "path length over successes [m]"),
    "min_ped_clearance_m": ("mean", "minimum clearance to a pedestrian [m]"),
    "still_time_s": ("mean", "time standing still, |v| < 0.05 m/s [s]"),
    "intrusion_045": ("mean", "fraction of steps with a pedestrian within 0.45 m"),
    "intrusion_120": ("mean", "fraction of steps with a pedestrian within 1.2 m"),
}


def summarize(episodes: Sequence[EpisodeMetrics], seed: int = 0) -> dict[str, Estimate]:
    """Every metric of :data:`SUMMARY_METRICS` over ``episodes`` (order does not matter)."""
    ok = [e for e in episodes if e.success]
    return {
        "success_rate": rate(e.success for e in episodes),
        "collision_rate": rate(e.collision for e in episodes),
        "timeout_rate": rate(e.timeout for e in episodes),
        "arriving_time_s": mean((e.arriving_time_s for e in ok), seed),
        "straight_time_s": mean((e.straight_time_s for e in ok), seed),
        "ego_score": mean((e.ego_score for e in episodes), seed),
        "social_score": mean((e.social_score for e in episodes), seed),
        "path_length_m": mean((e.path_length_m for e in ok), seed),
        "min_ped_clearance_m": mean((e.min_ped_clearance_m for e in episodes), seed),
        "still_time_s": mean((e.still_time_s for e in episodes), seed),
        "intrusion_045": mean((e.intrusion_045 for e in episodes), seed),
        "intrusion_120": mean((e.intrusion_120 for e in episodes), seed),
    }
