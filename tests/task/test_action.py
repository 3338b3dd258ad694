"""Paper and direct action mappings; invalid actions raise ValueError."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ssw.robot import jackal
from ssw.task.action import action_bounds, action_to_cmd, paper_action_to_cmd, vw_action_to_cmd

ROBOT = jackal()


@pytest.mark.parametrize(
    ("a", "v", "w"),
    [
        ((0.6, 0.8), 1.0, math.atan2(0.8, 0.6)),
        ((1.5, 1.5), 2.0, math.pi / 4),  # |a| = 2.12 clipped to 2 m/s
        ((-1.0, 0.0), 1.0, math.pi),
        ((0.0, -0.5), 0.5, -math.pi / 2),
        ((0.0, 0.0), 0.0, 0.0),
    ],
)
def test_paper_mapping(a, v, w):
    np.testing.assert_allclose(
        paper_action_to_cmd(np.array(a, np.float32), ROBOT), [v, w], atol=1e-7
    )


def test_paper_mapping_clips_omega_to_robot_limit():
    slow = dataclasses.replace(ROBOT, max_v=1.0, max_w=2.0)
    np.testing.assert_allclose(paper_action_to_cmd((-1.0, 0.1), slow), [1.0, 2.0])
    np.testing.assert_allclose(paper_action_to_cmd((-1.0, -0.1), slow), [1.0, -2.0])


def test_vw_mode_passes_through_and_bounds():
    np.testing.assert_array_equal(vw_action_to_cmd((-2.0, 4.0), ROBOT), [-2.0, 4.0])
    lo, hi = action_bounds("vw", ROBOT)
    np.testing.assert_array_equal(hi, [2.0, 4.0])
    np.testing.assert_array_equal(lo, [-2.0, -4.0])
    np.testing.assert_array_equal(action_bounds("paper", ROBOT)[1], [1.5, 1.5])


@pytest.mark.parametrize(
    ("mode", "a", "msg"),
    [
        ("paper", (np.nan, 0.0), "not finite"),
        ("paper", (0.0, np.inf), "not finite"),
        ("paper", (1.6, 0.0), "outside the action space"),
        ("paper", (0.0, -1.50001), "outside the action space"),
        ("paper", (1.0, 0.0, 0.0), r"shape \(2,\)"),
        ("vw", (2.1, 0.0), "outside the action space"),
        ("vw", (0.0, -4.5), "outside the action space"),
        ("vw", (np.nan, np.nan), "not finite"),
    ],
)
def test_invalid_actions_raise(mode, a, msg):
    with pytest.raises(ValueError, match=msg):
        action_to_cmd(np.array(a), mode, ROBOT)


def test_unknown_mode():
    with pytest.raises(ValueError, match="unknown action mode"):
        action_to_cmd((0.0, 0.0), "xy", ROBOT)
