"""How an episode's collision happened: what was hit, from where, and who closed the gap.

A collision's last state says which pedestrian (or obstacle) the robot touched; this module
reads the contact geometry from it, so a report can tell a policy that drives into people
from one that is run into:

- ``bearing_deg``: direction of the pedestrian hit, in the robot frame (0 ahead, +90 left);
  ``blind``: outside the laser's field of view (|bearing| > fov / 2: 135 deg for the
  UTM-30LX), where a laser-only policy cannot see it coming;
- ``speed_mps``: the robot's achieved speed at contact, ``mean_speed_mps`` over the last
  ``window_s`` before it;
- ``robot_closing_mps`` / ``ped_closing_mps``: how fast the robot moved toward the pedestrian
  and the pedestrian toward the robot at contact (velocity components along the line between
  them, positive: approaching); ``ped_driven``: the pedestrian closed faster than the robot.

Pedestrians in ``ssw.crowd`` ignore the robot (the paper's setting), so some collisions are
theirs; the clairvoyant planner (``ssw.policies.oracle``) bounds how many cannot be avoided.

``stop_avoids`` asks a narrower question of one collision: had the robot stopped ``k`` control
steps before the contact (its own commands replayed up to then, then (0, 0) held for 2 s,
under the robot's deceleration limits), would it have been hit anyway? A policy whose
collisions a late stop avoids had the brake within reach and did not use it.
"""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ssw.eval.records import EpisodeResult
from ssw.sim2d.laser import LaserConfig
from ssw.types import EpisodeRecord, Outcome

#: The UTM-30LX's field of view [deg] (270: DESIGN.md §4).
DEFAULT_FOV_DEG = math.degrees(LaserConfig.fov_rad)


@dataclass(frozen=True)
class Contact:
    """The geometry of one collision (module doc); pedestrian fields are NaN for obstacles."""

    with_: str  # "pedestrian" | "obstacle"
    bearing_deg: float
    blind: bool
    speed_mps: float
    mean_speed_mps: float
    robot_closing_mps: float
    ped_closing_mps: float

    @property
    def ped_driven(self) -> bool:
        return self.ped_closing_mps > self.robot_closing_mps


def contact_of(
    record: EpisodeRecord, fov_deg: float = DEFAULT_FOV_DEG, window_s: float = 0.5
) -> Contact | None:
    """The contact that ended ``record`` (None when it did not end in a collision)."""
    if record.outcome != Outcome.COLLISION or not record.states:
        return None
    last = record.states[-1]
    n_last = max(1, int(round(window_s / record.scene.dt)))
    mean_speed = float(np.mean([s.velocity[0] for s in record.states[-n_last:]]))
    speed = float(last.velocity[0])
    with_ = last.collided_with or "obstacle"
    nan = math.nan
    if with_ != "pedestrian" or not np.any(last.ped_active):
        return Contact("obstacle", nan, False, speed, mean_speed, nan, nan)
    x, y, th = (float(v) for v in last.pose)
    gap = np.hypot(last.ped_pos[:, 0] - x, last.ped_pos[:, 1] - y) - last.ped_radius
    gap = np.where(last.ped_active, gap, np.inf)
    j = int(np.argmin(gap))
    u = last.ped_pos[j] - (x, y)
    norm = float(np.hypot(*u))
    u = u / norm if norm > 0.0 else np.array([math.cos(th), math.sin(th)])
    bearing = math.degrees(math.remainder(math.atan2(u[1], u[0]) - th, math.tau))
    robot_v = speed * np.array([math.cos(th), math.sin(th)])
    return Contact(
        "pedestrian",
        bearing,
        abs(bearing) > 0.5 * fov_deg,
        speed,
        mean_speed,
        float(robot_v @ u),
        float(-(last.ped_vel[j] @ u)),
    )


class _CommandsThenStop:
    """Replays recorded (v [m/s], omega [rad/s]) commands, then commands a stop."""

    privileged = False

    def __init__(self, commands: np.ndarray, upto: int) -> None:
        self.commands, self.upto, self._t = np.asarray(commands, dtype=np.float64), upto, 0

    def reset(self, scene_info: dict) -> None:
        self._t = 0

    def act(self, obs: dict) -> np.ndarray:
        t, self._t = self._t, self._t + 1
        return self.commands[t] if t < self.upto else np.zeros(2)


def stop_avoids(
    result: EpisodeResult, record: EpisodeRecord, steps_before: int, hold_s: float = 2.0
) -> bool | None:
    """Would stopping ``steps_before`` control steps before the contact have avoided the
    collision that ended ``record`` (the replay of ``result``)? True when the replay of its
    commands up to then, followed by (0, 0) for ``hold_s`` [s], ends without a collision;
    None when the episode was not longer than ``steps_before`` steps (nothing to replay) or
    did not end in a collision."""
    from ssw.eval.runner import _env, run_episode, task_of

    if steps_before < 0 or hold_s <= 0.0:
        raise ValueError(
            f"stop_avoids: need steps_before >= 0 and hold_s > 0, got {steps_before}, {hold_s}"
        )
    n = len(record.commands)
    if record.outcome != Outcome.COLLISION or n <= steps_before:
        return None
    task = task_of(result)
    upto = n - steps_before
    scene = dataclasses.replace(record.scene, time_limit_s=upto * record.scene.dt + hold_s)
    again = run_episode(
        _env(task.spec.generator, task.backend),
        _CommandsThenStop(record.commands, upto),
        scene,
        "stop",
        task.backend,
        task.condition.perturb,
    )
    return again.outcome != Outcome.COLLISION


@dataclass(frozen=True)
class CollisionSummary:
    """Collisions of a set of episodes, by what was hit and how (fractions of pedestrian ones)."""

    episodes: int
    collisions: int
    with_pedestrians: int
    blind: float  # of the pedestrian collisions: hit from outside the laser's view
    side: float  # ... from 45-135 deg either side
    median_speed_mps: float  # robot speed at contact, all collisions
    fast: float  # of all collisions: robot at >= 1 m/s at contact
    ped_driven: float  # of the pedestrian collisions: the pedestrian closed faster

    def row(self) -> list[str]:
        speed = "–" if math.isnan(self.median_speed_mps) else f"{self.median_speed_mps:.2f}"
        return [
            str(self.episodes),
            str(self.collisions),
            str(self.with_pedestrians),
            _pct(self.blind),
            _pct(self.side),
            speed,
            _pct(self.fast),
            _pct(self.ped_driven),
        ]


def _pct(f: float) -> str:
    return "–" if math.isnan(f) else f"{100 * f:.0f} %"


HEADER = [
    "episodes",
    "collisions",
    "with pedestrians",
    "hit from the blind sector",
    "hit from the side (45-135 deg)",
    "robot speed at contact [m/s], median",
    "robot at >= 1 m/s",
    "pedestrian closed faster",
]


def summarize(episodes: int, contacts: Iterable[Contact | None]) -> CollisionSummary:
    """Summary of ``episodes`` episodes whose collision contacts are ``contacts``."""
    cs = [c for c in contacts if c is not None]
    peds = [c for c in cs if c.with_ == "pedestrian"]

    def frac(items: Sequence[Contact], test) -> float:
        return float(np.mean([bool(test(c)) for c in items])) if items else math.nan

    return CollisionSummary(
        episodes=int(episodes),
        collisions=len(cs),
        with_pedestrians=len(peds),
        blind=frac(peds, lambda c: c.blind),
        side=frac(peds, lambda c: 45.0 <= abs(c.bearing_deg) <= 135.0),
        median_speed_mps=float(np.median([c.speed_mps for c in cs])) if cs else math.nan,
        fast=frac(cs, lambda c: abs(c.speed_mps) >= 1.0),
        ped_driven=frac(peds, lambda c: c.ped_driven),
    )


def collision_table(
    run_dir: str | Path,
    methods: Sequence[str] = (),
    by: str = "suite",
    stop_before: Sequence[int] = (),
) -> str:
    """Markdown table of the collisions of an ``ssw eval`` run directory (its records.jsonl),
    per method, backend and suite (``by="group"``: per group), in the records' order.

    Each collision episode is replayed (an episode is a pure function of its task) to read
    its contact; ``methods`` (empty: all) selects the methods. Each ``stop_before`` step
    count k adds a column: of the collisions of episodes longer than k steps, how many a stop
    k steps before the contact avoids (``stop_avoids``).
    """
    from ssw.eval.records import read_results
    from ssw.eval.runner import replay

    path = Path(run_dir) / "records.jsonl"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no records.jsonl (not an ssw eval run directory)")
    results = [r for r in read_results(path) if not methods or r.method in methods]
    if not results:
        raise ValueError(f"{path}: no episodes of method(s) {', '.join(methods) or 'any'}")
    groups: dict[tuple[str, str, str], list[Contact | None]] = defaultdict(list)
    stops: dict[tuple[str, str, str], list[list[bool | None]]] = defaultdict(list)
    first: dict[str, int] = {}  # the records' (canonical) order of suites / groups
    for r in results:
        record = replay(r) if r.metrics.collision else None
        contact = contact_of(record) if record is not None else None
        where = r.suite if by == "suite" else f"{r.suite}/{r.group}"
        first.setdefault(where, len(first))
        groups[(r.method, r.backend, where)].append(contact)
        if record is not None and stop_before:
            stops[(r.method, r.backend, where)].append(
                [stop_avoids(r, record, k) for k in stop_before]
            )
    header = HEADER + [f"avoided by a stop {k} steps before" for k in stop_before]
    lines = [
        "| method | backend | episodes of | " + " | ".join(header) + " |",
        "|" + "---|" * (3 + len(header)),
    ]
    for key, contacts in sorted(
        groups.items(), key=lambda kv: (kv[0][0], kv[0][1], first[kv[0][2]])
    ):
        row = summarize(len(contacts), contacts).row()
        for j in range(len(stop_before)):
            told = [s[j] for s in stops.get(key, []) if s[j] is not None]
            row.append(f"{sum(told)} of {len(told)}" if told else "–")
        method, backend, where = key
        lines.append(f"| {method} | {backend} | {where} | " + " | ".join(row) + " |")
    return "\n".join(lines)
