"""What one evaluated episode leaves behind, and its JSON-lines form (numpy only).

A full ``EpisodeRecord`` (every state of every step) is large, so the run directory keeps, per
episode, its metrics (the counts behind every summary number, so the summary can be recomputed
from the file exactly), the robot's path every ``PATH_STRIDE`` steps, and, for the episodes
chosen for figures and videos, a :class:`Trajectory` (robot every step, pedestrians every
``ped_stride`` steps, positions rounded to 1 mm) together with the scene.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ssw.metrics import EpisodeMetrics
from ssw.scene import atomic_write_text
from ssw.types import EpisodeRecord

#: The robot path in every record is kept every PATH_STRIDE steps (0.25 s at 20 Hz).
PATH_STRIDE = 5
#: Positions in saved trajectories are rounded to this many decimals (1 mm).
POS_DECIMALS = 3


@dataclass(frozen=True)
class Trajectory:
    """Positions over an episode, for plots and videos.

    t: (S,) [s] at robot resolution; robot: (S, 3) x [m], y [m], theta [rad];
    ped_t: (P,) [s]; peds: (P, N, 2) [m]; ped_active: (P, N) bool; ped_radius: (N,) [m];
    goal: (2,) [m]; robot_radius [m].
    """

    t: np.ndarray
    robot: np.ndarray
    ped_t: np.ndarray
    peds: np.ndarray
    ped_active: np.ndarray
    ped_radius: np.ndarray
    goal: np.ndarray
    robot_radius: float

    @classmethod
    def from_record(cls, record: EpisodeRecord, ped_stride: int = 2) -> Trajectory:
        """Robot pose at every state; pedestrians every ``ped_stride`` states (and the last)."""
        st = record.states
        n_ped = len(st[0].ped_radius) if st else 0
        idx = list(range(0, len(st), max(1, ped_stride)))
        if st and idx[-1] != len(st) - 1:
            idx.append(len(st) - 1)
        return cls(
            t=np.array([s.t for s in st], dtype=np.float64),
            robot=np.array([s.pose for s in st], dtype=np.float64).reshape(-1, 3),
            ped_t=np.array([st[i].t for i in idx], dtype=np.float64),
            peds=np.array([st[i].ped_pos for i in idx], dtype=np.float64).reshape(
                len(idx), n_ped, 2
            ),
            ped_active=np.array([st[i].ped_active for i in idx], dtype=bool).reshape(
                len(idx), n_ped
            ),
            ped_radius=np.array(st[0].ped_radius if st else [], dtype=np.float64),
            goal=np.array(record.scene.robot.goal, dtype=np.float64),
            robot_radius=float(st[0].robot_radius) if st else 0.0,
        )

    def to_dict(self) -> dict[str, Any]:
        r = POS_DECIMALS
        return {
            "t": np.round(self.t, 4).tolist(),
            "robot": np.round(self.robot, r).tolist(),
            "ped_t": np.round(self.ped_t, 4).tolist(),
            "peds": np.round(self.peds, r).tolist(),
            "ped_active": self.ped_active.astype(int).tolist(),
            "ped_radius": np.round(self.ped_radius, r).tolist(),
            "goal": [float(x) for x in self.goal],
            "robot_radius": self.robot_radius,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Trajectory:
        n_ped = len(d["ped_radius"])
        n = len(d["ped_t"])
        return cls(
            t=np.asarray(d["t"], dtype=np.float64),
            robot=np.asarray(d["robot"], dtype=np.float64).reshape(-1, 3),
            ped_t=np.asarray(d["ped_t"], dtype=np.float64),
            peds=np.asarray(d["peds"], dtype=np.float64).reshape(n, n_ped, 2),
            ped_active=np.asarray(d["ped_active"], dtype=bool).reshape(n, n_ped),
            ped_radius=np.asarray(d["ped_radius"], dtype=np.float64),
            goal=np.asarray(d["goal"], dtype=np.float64),
            robot_radius=float(d["robot_radius"]),
        )


@dataclass
class EpisodeResult:
    """One evaluated episode as it is stored: identity, metrics, path, optional trajectory."""

    suite: str
    group: str
    index: int  # episode index within the group
    seed: int  # scene seed (test split)
    generator: str
    method: str
    backend: str
    metrics: EpisodeMetrics
    path: np.ndarray  # (K, 2) robot x, y [m] every PATH_STRIDE steps (and the last)
    trajectory: Trajectory | None = None
    scene: dict[str, Any] | None = None  # Scene.to_dict() when the trajectory is kept
    extra: dict[str, Any] = field(default_factory=dict)
    cfg: dict[str, Any] = field(default_factory=dict)  # generator config overrides
    # ssw.eval.conditions.Condition.to_dict() of a perturbed episode; None: unperturbed
    condition: dict[str, Any] | None = None
    wall_s: float = 0.0  # compute time [s]; not saved (the file stays identical run to run)

    @property
    def perturbation(self) -> str:
        """The name of the condition the episode ran under ("none": unperturbed)."""
        return str(self.condition["name"]) if self.condition else "none"

    @property
    def key(self) -> tuple[str, str, int, str, str, str]:
        """Canonical sort key: results are ordered by it, never by completion."""
        return (self.suite, self.group, self.index, self.method, self.backend, self.perturbation)

    def to_dict(self) -> dict[str, Any]:
        return {
            "suite": self.suite,
            "group": self.group,
            "index": self.index,
            "seed": self.seed,
            "generator": self.generator,
            "cfg": self.cfg,
            "condition": self.condition,
            "method": self.method,
            "backend": self.backend,
            "metrics": self.metrics.to_dict(),
            "path": np.round(self.path, POS_DECIMALS).tolist(),
            "trajectory": None if self.trajectory is None else self.trajectory.to_dict(),
            "scene": self.scene,
            "extra": self.extra,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EpisodeResult:
        if d.get("perturb") is not None:  # written by ssw.eval.perturb, since replaced
            raise ValueError("perturbation in the old 'perturb' format; re-run the evaluation")
        return cls(
            suite=d["suite"],
            group=d["group"],
            index=int(d["index"]),
            seed=int(d["seed"]),
            generator=d["generator"],
            cfg=dict(d.get("cfg") or {}),
            condition=d.get("condition"),
            method=d["method"],
            backend=d["backend"],
            metrics=EpisodeMetrics.from_dict(d["metrics"]),
            path=np.asarray(d["path"], dtype=np.float64).reshape(-1, 2),
            trajectory=None
            if d.get("trajectory") is None
            else Trajectory.from_dict(d["trajectory"]),
            scene=d.get("scene"),
            extra=dict(d.get("extra") or {}),
        )


def robot_path(record: EpisodeRecord, stride: int = PATH_STRIDE) -> np.ndarray:
    """(K, 2) robot positions every ``stride`` states, the last state always included."""
    xy = np.array([s.pose[:2] for s in record.states], dtype=np.float64).reshape(-1, 2)
    if len(xy) == 0:
        return xy
    idx = list(range(0, len(xy), stride))
    if idx[-1] != len(xy) - 1:
        idx.append(len(xy) - 1)
    return xy[idx]


def _clean(obj: Any) -> Any:
    """NaN/inf -> None so the file is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def dumps_results(results: Iterable[EpisodeResult]) -> str:
    """JSON lines, one episode per line, in the order given."""
    return "".join(
        json.dumps(_clean(r.to_dict()), separators=(",", ":"), allow_nan=False) + "\n"
        for r in results
    )


def write_results(path: str | os.PathLike[str], results: Iterable[EpisodeResult]) -> None:
    """Write the results as JSON lines, atomically."""
    atomic_write_text(path, dumps_results(results))


def iter_results(path: str | os.PathLike[str]) -> Iterator[EpisodeResult]:
    """Read a records file written by :func:`write_results`."""
    p = Path(path)
    with p.open(encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                yield EpisodeResult.from_dict(json.loads(line))
            except (KeyError, TypeError, ValueError) as e:
                raise ValueError(f"{p}:{lineno}: bad episode record: {e}") from None


def read_results(path: str | os.PathLike[str]) -> list[EpisodeResult]:
    return list(iter_results(path))
