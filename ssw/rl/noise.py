"""Exploration noise for DDPG: Gaussian or Ornstein-Uhlenbeck, with a linear decay of sigma.

The noise is added to the actor's action a = [a_x, a_y] (units of the paper's action box,
[-1.5, 1.5]^2) and the sum is clipped to the box by the trainer. sigma decays linearly from
``sigma_start`` to ``sigma_end`` over ``decay_steps`` env steps. Each noise process owns its
``np.random.Generator``; ``state_dict`` holds the generator state, so a resumed run draws the
same noise as an unbroken one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np


@dataclass(frozen=True)
class NoiseConfig:
    """Exploration noise."""

    kind: Literal["gaussian", "ou"] = "gaussian"
    """"gaussian": independent N(0, sigma^2) per step; "ou": Ornstein-Uhlenbeck (correlated)."""
    sigma_start: float = 0.4
    """sigma at step 0 (action units; the box is +-1.5)."""
    sigma_end: float = 0.1
    """sigma after ``decay_steps``."""
    decay_steps: int = 200_000
    """Env steps of the linear decay."""
    ou_theta: float = 0.15
    """OU mean reversion per step: x <- x - theta x + sigma N(0, 1)."""

    def __post_init__(self) -> None:
        if self.sigma_start < 0 or self.sigma_end < 0:
            raise ValueError("NoiseConfig: sigma_start and sigma_end must be >= 0")
        if self.decay_steps < 0:
            raise ValueError("NoiseConfig: decay_steps must be >= 0")
        if not 0.0 < self.ou_theta <= 1.0:
            raise ValueError(f"NoiseConfig: ou_theta must be in (0, 1], got {self.ou_theta}")


class ExplorationNoise:
    """Gaussian or OU noise of dimension ``dim`` with a decaying sigma (see module doc)."""

    def __init__(self, cfg: NoiseConfig, dim: int = 2, seed: int = 0) -> None:
        self.cfg = cfg
        self.dim = dim
        self.rng = np.random.default_rng(seed)
        self.x = np.zeros(dim)

    def sigma(self, step: int) -> float:
        """sigma at env step ``step`` (linear decay, then constant)."""
        c = self.cfg
        if c.decay_steps == 0 or step >= c.decay_steps:
            return c.sigma_end
        f = step / c.decay_steps
        return c.sigma_start + f * (c.sigma_end - c.sigma_start)

    def reset(self) -> None:
        """Episode start: the OU state returns to 0."""
        self.x[:] = 0.0

    def sample(self, step: int) -> np.ndarray:
        """One noise vector (dim,) for env step ``step``."""
        s = self.sigma(step)
        eps = self.rng.standard_normal(self.dim)
        if self.cfg.kind == "gaussian":
            return s * eps
        self.x = self.x - self.cfg.ou_theta * self.x + s * eps
        return self.x.copy()

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state, "x": self.x.tolist()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.x = np.asarray(state["x"], dtype=np.float64)
