"""Policy action -> robot command (v [m/s], omega [rad/s]) (DESIGN.md §3).

Two action modes:

- ``"paper"``: a = [a_x, a_y] in [-1.5, 1.5]^2; v = |a|, omega = atan2(a_y, a_x) in [-pi, pi],
  then clipped to the robot's limits (|a| reaches 2.12 > 2.0 m/s on the Jackal). v >= 0: the
  paper's robot never drives backwards, and turning on the spot takes v -> 0.
- ``"vw"``: a = [v, omega] directly, in [-max_v, max_v] x [-max_w, max_w]
  ([-2, 2] x [-4, 4] on the Jackal).

An action that is NaN/inf, of the wrong shape, or outside its box raises ``ValueError`` naming
the action: a policy that emits such a thing is broken, and silently clipping would hide it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ssw.robot import RobotModel

ACTION_MODES = ("paper", "vw")
PAPER_ACTION_LIMIT = 1.5  # |a_x|, |a_y| <= 1.5 (the paper's action box)


def action_bounds(mode: str, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 (2,) of the action box of ``mode``."""
    if mode == "paper":
        hi = np.array([PAPER_ACTION_LIMIT, PAPER_ACTION_LIMIT], dtype=np.float32)
    elif mode == "vw":
        hi = np.array([robot.max_v, robot.max_w], dtype=np.float32)
    else:
        raise ValueError(f"unknown action mode {mode!r}; valid: {', '.join(ACTION_MODES)}")
    return -hi, hi


def _check(action: Any, hi: tuple[float, float], mode: str) -> tuple[float, float]:
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (2,):
        raise ValueError(f"{mode} action must have shape (2,), got {a.shape}: {action!r}")
    a0, a1 = float(a[0]), float(a[1])
    if not (math.isfinite(a0) and math.isfinite(a1)):
        raise ValueError(f"{mode} action [{a0}, {a1}] is not finite")
    # float32 boxes: compare against the float32 bound so a sampled boundary value passes.
    if abs(a0) > hi[0] or abs(a1) > hi[1]:
        raise ValueError(
            f"{mode} action [{a0:g}, {a1:g}] is outside the action space "
            f"[-{hi[0]:g}, {hi[0]:g}] x [-{hi[1]:g}, {hi[1]:g}]"
        )
    return a0, a1


def paper_action_to_cmd(action: Any, robot: RobotModel) -> np.ndarray:
    """The paper's mapping: v = |a|, omega = atan2(a_y, a_x), clipped to the robot's limits.

    Returns (v [m/s], omega [rad/s]) as a float64 (2,) array.
    """
    lim = float(np.float32(PAPER_ACTION_LIMIT))
    ax, ay = _check(action, (lim, lim), "paper")
    v = min(math.hypot(ax, ay), robot.max_v)
    w = min(max(math.atan2(ay, ax), -robot.max_w), robot.max_w)
    return np.array((v, w))


def vw_action_to_cmd(action: Any, robot: RobotModel) -> np.ndarray:
    """Direct mode: a = (v [m/s], omega [rad/s]) within the robot's limits, returned as is."""
    hv, hw = float(np.float32(robot.max_v)), float(np.float32(robot.max_w))
    v, w = _check(action, (hv, hw), "vw")
    return np.array(
        (min(max(v, -robot.max_v), robot.max_v), min(max(w, -robot.max_w), robot.max_w))
    )


def action_to_cmd(action: Any, mode: str, robot: RobotModel) -> np.ndarray:
    """Dispatch on the action mode ("paper" or "vw")."""
    if mode == "paper":
        return paper_action_to_cmd(action, robot)
    if mode == "vw":
        return vw_action_to_cmd(action, robot)
    raise ValueError(f"unknown action mode {mode!r}; valid: {', '.join(ACTION_MODES)}")
