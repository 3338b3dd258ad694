"""Episode outcome from a WorldState (DESIGN.md §3, §6).

Precedence within one step: fault > collision > reached > timeout. Fault, collision and
reached terminate the episode; the timeout truncates it (``Outcome.terminated`` /
``Outcome.truncated`` keep the two apart all the way into the replay buffer).
"""

from __future__ import annotations

import math
from typing import Any

from ssw.types import Outcome, WorldState

#: Slack for the time limit [s]: t is accumulated in steps of dt, so 500 x 0.05 may read
#: 24.999999999 and must still count as the 25 s limit.
TIME_EPS_S = 1e-6


def episode_outcome(
    state: WorldState, goal: Any, goal_tolerance_m: float, time_limit_s: float
) -> Outcome:
    """The outcome after ``state``: RUNNING, FAULT, COLLISION, REACHED or TIMEOUT."""
    if state.fault:
        return Outcome.FAULT
    if state.collision:
        return Outcome.COLLISION
    dist = math.hypot(float(state.pose[0]) - float(goal[0]), float(state.pose[1]) - float(goal[1]))
    if dist <= goal_tolerance_m:
        return Outcome.REACHED
    if state.t + TIME_EPS_S >= time_limit_s:
        return Outcome.TIMEOUT
    return Outcome.RUNNING
