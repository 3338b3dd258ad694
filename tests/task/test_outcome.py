"""Outcome precedence and the terminated / truncated split."""

from __future__ import annotations

from ssw.task.outcome import episode_outcome
from ssw.types import Outcome

GOAL = (5.0, 0.0)


def test_running_reached_collision_timeout_fault(make_state):
    assert episode_outcome(make_state(pose=(0, 0, 0)), GOAL, 0.3, 25.0) is Outcome.RUNNING
    assert episode_outcome(make_state(pose=(4.75, 0.1, 0)), GOAL, 0.3, 25.0) is Outcome.REACHED
    assert episode_outcome(make_state(pose=(4.69, 0, 0)), GOAL, 0.3, 25.0) is Outcome.RUNNING
    near_goal_crash = make_state(pose=(4.9, 0, 0), collision=True)
    assert episode_outcome(near_goal_crash, GOAL, 0.3, 25.0) is Outcome.COLLISION
    faulted = make_state(pose=(4.9, 0, 0), collision=True, fault=True)
    assert episode_outcome(faulted, GOAL, 0.3, 25.0) is Outcome.FAULT


def test_timeout_at_accumulated_time_limit(make_state):
    t = 0.0
    for _ in range(499):
        t += 0.05
    assert episode_outcome(make_state(t=t), GOAL, 0.3, 25.0) is Outcome.RUNNING
    t += 0.05  # 500 steps: 24.99999999999... or 25.00000000001
    assert abs(t - 25.0) < 1e-9
    out = episode_outcome(make_state(t=t), GOAL, 0.3, 25.0)
    assert out is Outcome.TIMEOUT and out.truncated and not out.terminated
    # Reaching on the last step is a success, not a timeout.
    assert episode_outcome(make_state(t=t, pose=(5, 0, 0)), GOAL, 0.3, 25.0) is Outcome.REACHED


def test_terminated_flags():
    assert Outcome.REACHED.terminated and Outcome.COLLISION.terminated
    assert not Outcome.RUNNING.terminated and not Outcome.RUNNING.truncated
