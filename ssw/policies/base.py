"""The one Policy protocol (DESIGN.md §2): learned and classical policies alike.

A policy maps an observation dict to a command ``(v [m/s], omega [rad/s])``; the runner clips
it to the robot's limits. Observation keys handed to every policy (see ``ssw.task.observation``):

- ``"scan"``: (40, B) float32, the paper's motion feature o_m (calibrated, min-pooled) [m]
- ``"goal"``: (4,) float32, o_g = (distance [m], bearing [rad], v [m/s], omega [rad/s])
- ``"raw_scan"``: (1081,) float32, the newest full-resolution laser frame [m]
- ``"state"``: the ``WorldState``, only for policies with ``privileged = True`` (CADRL)
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Policy(Protocol):
    name: str
    #: True if the policy needs the full world state (pedestrian positions/velocities).
    privileged: bool

    def reset(self, scene_info: dict[str, Any]) -> None:
        """Start an episode. scene_info: {"scene": Scene, "robot": RobotModel, "dt": float}."""

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        """Return the command (v [m/s], omega [rad/s]) as a (2,) float array."""
