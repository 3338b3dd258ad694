"""Robustness perturbations applied by the eval runner (``ssw eval --perturb k=v,...``).

They act outside the backend, so they mean the same in the 2D sim and in PyBullet:

- ``scan_noise``: extra Gaussian range noise [m] (std) on the laser features the policy sees
  (``scan`` and ``raw_scan``), clipped to [0, max range];
- ``scan_dropout``: probability that a beam the policy sees reads the maximum range;
- ``goal_noise``: Gaussian noise [m] (std) on the goal distance and, scaled by the distance,
  on its bearing: a localisation error;
- ``cmd_delay``: the command reaches the robot this many control steps late (zeros first);
- ``ped_speed``: pedestrians' preferred speeds are multiplied by this factor (scene edit).

Noise is drawn from a generator seeded by the scene seed, so a perturbed run is as
reproducible as a clean one.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from ssw.scene import Scene


@dataclass(frozen=True)
class Perturbation:
    scan_noise: float = 0.0
    """Std of additive range noise on the policy's laser features [m]."""
    scan_dropout: float = 0.0
    """Probability a beam reads max range."""
    goal_noise: float = 0.0
    """Std of the goal position error [m]."""
    cmd_delay: int = 0
    """Command delay [control steps]."""
    ped_speed: float = 1.0
    """Factor on the pedestrians' preferred speeds."""

    def __post_init__(self) -> None:
        for name in ("scan_noise", "goal_noise"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"perturbation {name} must be >= 0, got {v}")
        if not 0.0 <= self.scan_dropout <= 1.0:
            raise ValueError(
                f"perturbation scan_dropout must be in [0, 1], got {self.scan_dropout}"
            )
        if self.cmd_delay < 0:
            raise ValueError(f"perturbation cmd_delay must be >= 0, got {self.cmd_delay}")
        if not (math.isfinite(self.ped_speed) and self.ped_speed >= 0):
            raise ValueError(f"perturbation ped_speed must be >= 0, got {self.ped_speed}")

    @property
    def active(self) -> bool:
        return self != Perturbation()

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def label(self) -> str:
        """'none' or 'k=v,...' of the fields that differ from the default."""
        d = Perturbation()
        parts = [
            f"{f.name}={getattr(self, f.name):g}"
            for f in fields(self)
            if getattr(self, f.name) != getattr(d, f.name)
        ]
        return ",".join(parts) or "none"


def parse_perturbation(text: str | None) -> Perturbation:
    """``"scan_noise=0.05,cmd_delay=2"`` -> Perturbation; ValueError naming a bad key."""
    if not text:
        return Perturbation()
    types = {f.name: f.type for f in fields(Perturbation)}
    kw: dict[str, Any] = {}
    for part in text.split(","):
        if not part.strip():
            continue
        key, sep, val = part.partition("=")
        key = key.strip()
        if not sep or key not in types:
            raise ValueError(
                f"bad perturbation {part.strip()!r}; use key=value with keys: {', '.join(types)}"
            )
        try:
            kw[key] = int(val) if types[key] in (int, "int") else float(val)
        except ValueError:
            raise ValueError(f"perturbation {key}: not a number: {val!r}") from None
    return Perturbation(**kw)


def perturb_scene(scene: Scene, p: Perturbation) -> Scene:
    """Scene-level perturbations (pedestrian speed)."""
    if p.ped_speed == 1.0:
        return scene
    peds = tuple(
        ped.__class__(**{**asdict(ped), "pref_speed": ped.pref_speed * p.ped_speed})
        for ped in scene.pedestrians
    )
    return scene.replace(pedestrians=peds)


class ObsPerturber:
    """Observation and command perturbations for one episode."""

    def __init__(self, p: Perturbation, seed: int, max_range_m: float) -> None:
        self.p = p
        self.max_range = max_range_m
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5E7]))
        self.queue: deque[np.ndarray] = deque(np.zeros(2) for _ in range(p.cmd_delay))

    def _scan(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float32)
        if self.p.scan_noise > 0:
            x = x + self.rng.normal(0.0, self.p.scan_noise, x.shape).astype(np.float32)
        if self.p.scan_dropout > 0:
            x = np.where(self.rng.random(x.shape) < self.p.scan_dropout, self.max_range, x)
        return np.clip(x, 0.0, self.max_range).astype(np.float32)

    def obs(self, obs: dict[str, Any]) -> dict[str, Any]:
        if not (self.p.scan_noise or self.p.scan_dropout or self.p.goal_noise):
            return obs
        out = dict(obs)
        if self.p.scan_noise or self.p.scan_dropout:
            for k in ("scan", "raw_scan"):
                if k in out:
                    out[k] = self._scan(out[k])
        if self.p.goal_noise:
            g = np.array(out["goal"], dtype=np.float32)
            dist = float(g[0])
            err = self.rng.normal(0.0, self.p.goal_noise, 2)
            # Error as a goal displacement, along (distance) and across (bearing) the line of sight.
            g[0] = max(0.0, dist + err[0])
            g[1] = math.remainder(float(g[1]) + math.atan2(err[1], max(dist, 1e-6)), 2 * math.pi)
            out["goal"] = g
        return out

    def cmd(self, cmd: np.ndarray) -> np.ndarray:
        if not self.p.cmd_delay:
            return cmd
        self.queue.append(np.asarray(cmd, dtype=np.float64))
        return self.queue.popleft()
