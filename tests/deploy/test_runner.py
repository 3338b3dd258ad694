"""PolicyRunner: frame selection, heading calibration from odometry, staleness stop, clipping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.deploy.runner import PolicyRunner, RunnerConfig
from ssw.deploy.scan_adapter import ScanMsg
from ssw.sim2d import LaserConfig
from ssw.task.observation import MotionHistory, pool_scan

LASER = LaserConfig()
BEAM_STEP = LASER.fov_rad / 216  # pooled beam step [rad]


def utm_scan(ranges) -> ScanMsg:
    return ScanMsg(
        -LASER.fov_rad / 2, LASER.fov_rad / 2, LASER.angle_increment, 0.1, 30.0, np.asarray(ranges)
    )


def marked(j: int, near: float = 1.0) -> np.ndarray:
    """A 1081-beam frame at 8 m with pooled beam j (raw beams 5j .. 5j + 4) at ``near``."""
    r = np.full(1081, 8.0, dtype=np.float32)
    r[5 * j : 5 * j + 5] = near
    return r


def feed(runner, t, ranges, pose=(0.0, 0.0, 0.0), twist=(0.0, 0.0)):
    runner.on_scan(utm_scan(ranges), t)
    runner.on_odom(pose, twist, t)


def test_goal_feature_from_odometry(make_fixed_policy):
    pol = make_fixed_policy()
    run = PolicyRunner(pol)
    run.set_goal(1.0, 3.0)
    feed(run, 0.0, marked(100), pose=(1.0, 1.0, math.pi / 2), twist=(0.5, -0.2))
    run.step(0.0)
    np.testing.assert_allclose(pol.seen[-1]["goal"], [2.0, 0.0, 0.5, -0.2], atol=1e-6)
    assert pol.seen[-1]["scan"].shape == (40, 216)
    assert pol.seen[-1]["raw_scan"].shape == (1081,)


def test_commands_are_clipped_and_bad_ones_stop(make_fixed_policy):
    pol = make_fixed_policy((5.0, -10.0))
    run = PolicyRunner(pol)
    run.set_goal(5.0, 0.0)
    feed(run, 0.0, marked(100))
    np.testing.assert_array_equal(run.step(0.0), [2.0, -4.0])  # the Jackal's 2 m/s, 4 rad/s
    pol.cmd = np.array([np.nan, 0.0])
    np.testing.assert_array_equal(run.step(0.05), [0.0, 0.0])
    assert "non-finite" in run.last_reason


def test_no_goal_and_goal_reached_stop(make_fixed_policy):
    pol = make_fixed_policy()
    run = PolicyRunner(pol)
    feed(run, 0.0, marked(100))
    np.testing.assert_array_equal(run.step(0.0), [0.0, 0.0])
    assert run.last_reason == "no goal"
    run.set_goal(0.29, 0.0)  # within the 0.3 m tolerance
    np.testing.assert_array_equal(run.step(0.0), [0.0, 0.0])
    assert run.last_reason == "goal reached"
    run.set_goal(0.31, 0.0)
    np.testing.assert_array_equal(run.step(0.0), [1.0, 0.5])
    run.clear_goal()
    np.testing.assert_array_equal(run.step(0.0), [0.0, 0.0])


@pytest.mark.parametrize("what", ["scan", "odometry"])
def test_stale_input_gives_zero_and_restarts_the_history(make_fixed_policy, what):
    pol = make_fixed_policy()
    run = PolicyRunner(pol)
    run.set_goal(5.0, 0.0)
    for k in range(9):  # 40 Hz up to t = 0.2 s, pooled beam 10 marked
        feed(run, 0.025 * k, marked(10))
    run.step(0.2)
    # From now on only one stream goes on.
    for k in range(9, 40):
        t = 0.025 * k
        if what == "scan":
            run.on_odom((0.0, 0.0, 0.0), (0.0, 0.0), t)
        else:
            run.on_scan(utm_scan(marked(10)), t)
    np.testing.assert_array_equal(run.step(0.2 + 0.25), [1.0, 0.5])  # 0.25 s old: not stale
    np.testing.assert_array_equal(run.step(0.2 + 0.26), [0.0, 0.0])  # > 0.25 s: stop
    assert run.last_reason.startswith(f"stale {what}")
    n_seen = len(pol.seen)
    np.testing.assert_array_equal(run.step(0.9), [0.0, 0.0])
    assert len(pol.seen) == n_seen  # the policy is not asked while stale
    # Both streams come back with another scene: the history restarts from it alone.
    feed(run, 1.0, marked(150))
    np.testing.assert_array_equal(run.step(1.0), [1.0, 0.5])
    feat = pol.seen[-1]["scan"]
    np.testing.assert_array_equal(feat, np.broadcast_to(pool_scan(marked(150)), (40, 216)))


def test_no_input_at_all_is_stale(make_fixed_policy):
    run = PolicyRunner(make_fixed_policy())
    run.set_goal(5.0, 0.0)
    np.testing.assert_array_equal(run.step(0.0), [0.0, 0.0])
    assert "none received" in run.last_reason
    run.on_scan(utm_scan(marked(3)), 0.0)
    np.testing.assert_array_equal(run.step(0.0), [0.0, 0.0])
    assert run.last_reason.startswith("stale odometry")


def test_two_frames_per_tick_with_heading_calibration(make_fixed_policy):
    """A robot turning one pooled beam step per frame; frame k marks pooled beam 100 + k. The
    runner's feature equals MotionHistory's on the same frames and headings, and frame i lands
    rolled by round((h_i - h_10) / step) = i - 10 beams."""
    pol = make_fixed_policy()
    run = PolicyRunner(pol)
    run.set_goal(5.0, 0.0)
    headings, frames = [], []
    for k in range(11):  # 0 .. 0.25 s at 40 Hz
        h = k * BEAM_STEP
        f = marked(100 + k)
        feed(run, 0.025 * k, f, pose=(0.0, 0.0, h), twist=(0.0, BEAM_STEP / 0.025))
        headings.append(h)
        frames.append(f)
        if k % 2 == 0:
            run.step(0.025 * k)
    feat = pol.seen[-1]["scan"]
    # Reference: the env's MotionHistory on the same frames and headings (reset + 5 pushes).
    ref = MotionHistory(fov_rad=LASER.fov_rad, max_range=LASER.range_max)
    poses = np.array([(0.0, 0.0, h) for h in headings])
    ref.reset(np.stack(frames[:1]), poses[:1])
    for k in range(1, 11, 2):
        ref.push(np.stack(frames[k : k + 2]), poses[k : k + 2])
    np.testing.assert_array_equal(feat, ref.feature())
    # Frame i's mark at beam 100 + i lands at beam 100 + i + (i - 10).
    for row, i in zip(range(30, 40), range(1, 11), strict=True):
        assert feat[row, 100 + 2 * i - 10] == 1.0


def test_slow_scanner_repeats_frames_and_jitter_is_tolerated(make_fixed_policy):
    pol = make_fixed_policy()
    run = PolicyRunner(pol)
    run.set_goal(5.0, 0.0)
    # 10 Hz scanner: at each tick the two frames are the same newest scan.
    for k in range(4):
        feed(run, 0.1 * k, marked(20 + k))
    run.step(0.3)
    run.step(0.35)
    np.testing.assert_array_equal(pol.seen[-1]["scan"][-2:], pool_scan(np.stack([marked(23)] * 2)))
    # 40 Hz with 6 ms jitter: the tick at 1.0 s takes the scans stamped 0.969 and 0.994.
    for t, j in ((0.944, 30), (0.969, 31), (0.994, 32)):
        feed(run, t, marked(j))
    run.step(1.0)
    np.testing.assert_array_equal(
        pol.seen[-1]["scan"][-2:], pool_scan(np.stack([marked(31), marked(32)]))
    )
    # A scan stamped after "now" waits for the next tick.
    feed(run, 1.029, marked(40))
    run.step(1.025)
    np.testing.assert_array_equal(pol.seen[-1]["scan"][-1], pool_scan(marked(32)))
    run.step(1.05)
    np.testing.assert_array_equal(pol.seen[-1]["scan"][-1], pool_scan(marked(40)))
    # Every scan stamped after "now" (a clock offset): the oldest is used, not none.
    skew = PolicyRunner(make_fixed_policy())
    skew.set_goal(5.0, 0.0)
    feed(skew, 10.004, marked(50))
    feed(skew, 10.029, marked(51))
    np.testing.assert_array_equal(skew.step(10.0), [1.0, 0.5])
    np.testing.assert_array_equal(skew.policy.seen[-1]["scan"][-1], pool_scan(marked(50)))


def test_odometry_is_interpolated_at_the_scan_stamp():
    run = PolicyRunner(FixedPolicy_stub())
    run.on_odom((0.0, 0.0, math.pi - 0.1), (0.0, 0.0), 0.0)
    run.on_odom((1.0, 2.0, -math.pi + 0.1), (0.0, 0.0), 0.1)  # crossed +-pi: +0.2 rad
    p = run._pose_at(0.025)
    np.testing.assert_allclose(p[:2], [0.25, 0.5])
    assert math.remainder(p[2] - (math.pi - 0.05), 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_array_equal(run._pose_at(0.1), [1.0, 2.0, -math.pi + 0.1])  # exact sample
    np.testing.assert_array_equal(run._pose_at(-1.0), [0.0, 0.0, math.pi - 0.1])  # held


def FixedPolicy_stub():  # noqa: N802 - a tiny stand-in where no fixture is needed
    class _P:
        name, privileged = "stub", False

        def reset(self, info):
            pass

        def act(self, obs):
            return np.zeros(2)

    return _P()


def test_config_is_validated():
    with pytest.raises(ValueError, match="stale_after_s"):
        RunnerConfig(stale_after_s=-1.0)
    with pytest.raises(ValueError, match="goal must be finite"):
        PolicyRunner(FixedPolicy_stub()).set_goal(math.nan, 0.0)
