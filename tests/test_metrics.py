"""Metrics on hand-made EpisodeRecords: exact scores, intervals, summaries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.metrics import (
    EpisodeMetrics,
    bootstrap_ci,
    episode_metrics,
    mean,
    rate,
    summarize,
    wilson_interval,
)
from ssw.scene import RobotSpec, Scene
from ssw.types import EpisodeRecord, Outcome, WorldState

R_I = 0.309  # robot radius used in these records [m]
DT = 0.05


def state(
    t: float,
    xy=(0.0, 0.0),
    theta: float = 0.0,
    v: float = 1.0,
    obstacle_m: float = 5.0,
    peds=(),
    collision: bool = False,
) -> WorldState:
    """peds: rows (x, y, vx, vy, radius, active)."""
    p = np.asarray(peds, dtype=float).reshape(-1, 6)
    centre = np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1]) - R_I - p[:, 4]
    act = p[:, 5].astype(bool)
    return WorldState(
        t=t,
        pose=np.array([xy[0], xy[1], theta]),
        velocity=np.array([v, 0.0]),
        ped_pos=p[:, :2].copy(),
        ped_vel=p[:, 2:4].copy(),
        ped_radius=p[:, 4].copy(),
        ped_active=act,
        collision=collision,
        collided_with="obstacle" if collision else None,
        nearest_obstacle_m=obstacle_m,
        nearest_pedestrian_m=float(centre[act].min()) if act.any() else math.inf,
        robot_radius=R_I,
    )


def record(states: list[WorldState], outcome: Outcome, social=None) -> EpisodeRecord:
    scene = Scene(robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=(5.0, 0.0)), dt=DT)
    n = len(states) - 1
    return EpisodeRecord(
        scene=scene,
        method="hand",
        states=states,
        commands=np.zeros((n, 2)),
        outcome=outcome,
        social_violations=None if social is None else np.asarray(social),
    )


def straight_states(n: int, **per_step) -> list[WorldState]:
    """n + 1 states along x at 1 m/s; per_step values are lists of length n (after commands)."""
    out = [state(0.0)]
    for i in range(n):
        kw = {k: v[i] for k, v in per_step.items()}
        out.append(state((i + 1) * DT, xy=((i + 1) * DT, 0.0), **kw))
    return out


def test_success_with_k_ego_violations_gives_exact_score():
    # N = 20 steps; 5 steps closer than 0.4 m to an obstacle surface; one step at exactly 0.4 m
    # (on the zone boundary: not a violation, d < r_i + 0.4 is strict).
    clear = [1.0] * 20
    for i in (2, 3, 7, 11, 19):
        clear[i] = 0.2
    clear[5] = 0.4
    m = episode_metrics(record(straight_states(20, obstacle_m=clear), Outcome.REACHED))
    assert m.steps == 20
    assert m.ego_violation_steps == 5
    assert m.ego_score == pytest.approx(75.0, abs=1e-12)
    assert m.success and not m.collision
    assert m.arriving_time_s == pytest.approx(20 * DT)
    assert m.social_score == 100.0


def test_collision_step_counts_as_ego_violation():
    coll = [False] * 9 + [True]
    m = episode_metrics(record(straight_states(10, collision=coll), Outcome.COLLISION))
    assert m.ego_violation_steps == 1
    assert m.ego_score == pytest.approx(90.0)
    assert m.collision and math.isnan(m.arriving_time_s)


def test_social_score_counts_steps_not_violations():
    # 3 of 10 steps have violations (2 at once in one step): m = 3 -> 70.
    social = [0, 2, 0, 1, 0, 0, 1, 0, 0, 0]
    m = episode_metrics(record(straight_states(10), Outcome.TIMEOUT, social=social))
    assert m.social_violation_steps == 3
    assert m.social_score == pytest.approx(70.0)
    assert m.timeout


def test_social_violations_recomputed_from_states_when_absent():
    # A pedestrian 1 m ahead walking at the robot (its zone reaches back 1.42 m): a violation.
    # Far away and walking off: none. 3 of 10 steps have the near pedestrian.
    near = [(1.0, 0.0, -1.0, 0.0, 0.3, 1)]
    far = [(4.5, 3.0, 1.0, 0.0, 0.3, 1)]
    st = [state(0.0, v=0.0, peds=far)]
    for i in range(10):
        st.append(state((i + 1) * DT, v=0.0, peds=near if i in (0, 4, 9) else far))
    m = episode_metrics(record(st, Outcome.TIMEOUT))
    assert m.social_violation_steps == 3
    assert m.social_score == pytest.approx(70.0)


def test_path_length_of_an_l_shape():
    pts = [(0, 0), (1, 0), (3, 0), (3, 2), (3, 4)]
    st = [state(i * DT, xy=p) for i, p in enumerate(pts)]
    m = episode_metrics(record(st, Outcome.REACHED))
    assert m.path_length_m == pytest.approx(7.0)


def test_pedestrian_clearance_intrusions_and_freezing():
    # Ped (radius 0.3) centres at distances giving surface clearances 0.3, 1.0, 2.0 and 0.44.
    def ped_at(c):
        return [(c + R_I + 0.3, 0.0, 0.0, 0.0, 0.3, 1)]

    clears = [0.3, 1.0, 2.0, 0.44, 2.0, 1.19, 2.0, 2.0]
    speeds = [1.0, 0.0, 0.049, -0.01, 1.0, 0.05, 0.5, -0.2]
    st = [state(0.0, peds=ped_at(5.0))]
    for i, (c, v) in enumerate(zip(clears, speeds, strict=True)):
        st.append(state((i + 1) * DT, v=v, peds=ped_at(c)))
    m = episode_metrics(record(st, Outcome.TIMEOUT))
    assert m.min_ped_clearance_m == pytest.approx(0.3)
    assert m.intrusion_045_steps == 2  # 0.3, 0.44
    assert m.intrusion_120_steps == 4  # 0.3, 1.0, 0.44, 1.19
    assert m.intrusion_045 == pytest.approx(2 / 8)
    assert m.still_steps == 3  # 0.0, 0.049, -0.01 (0.05 is not below the threshold)
    assert m.still_time_s == pytest.approx(3 * DT)


def test_inactive_pedestrians_are_ignored_and_no_pedestrians_gives_nan():
    inactive = [(0.5, 0.0, 0.0, 0.0, 0.3, 0)]
    st = [state(i * DT, peds=inactive) for i in range(5)]
    m = episode_metrics(record(st, Outcome.TIMEOUT))
    assert math.isnan(m.min_ped_clearance_m)
    assert m.intrusion_045_steps == m.intrusion_120_steps == 0


def test_record_with_inconsistent_lengths_is_rejected():
    rec = record(straight_states(4), Outcome.TIMEOUT)
    rec.commands = np.zeros((5, 2))
    with pytest.raises(ValueError, match="states"):
        episode_metrics(rec)


def test_metrics_round_trip_through_dict_with_nan():
    st = [state(i * DT) for i in range(4)]
    m = episode_metrics(record(st, Outcome.TIMEOUT))
    d = m.to_dict()
    assert d["min_ped_clearance_m"] is None
    back = EpisodeMetrics.from_dict(d)
    assert back.to_dict() == d
    with pytest.raises(ValueError, match="unknown"):
        EpisodeMetrics.from_dict({**d, "bogus": 1})


# --------------------------------------------------------------------------- intervals


def test_wilson_interval_hand_computed():
    # 8 of 10, z = 1.96: centre (0.8 + z^2/20) / (1 + z^2/10), half-width below.
    z = 1.959963984540054
    p, n = 0.8, 10
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(centre - half, abs=1e-12)
    assert hi == pytest.approx(centre + half, abs=1e-12)
    assert (round(lo, 4), round(hi, 4)) == (0.4902, 0.9433)  # the published 8/10 interval


def test_wilson_interval_edges_closed_form():
    z2 = 1.959963984540054**2
    assert wilson_interval(0, 10) == (0.0, pytest.approx(z2 / (10 + z2)))
    lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(10 / (10 + z2)) and hi == 1.0
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def test_bootstrap_is_seeded_order_free_and_close_to_normal_theory():
    x = np.arange(100, dtype=float)
    a = bootstrap_ci(x, seed=3)
    rng = np.random.default_rng(0)
    assert bootstrap_ci(rng.permutation(x), seed=3) == a
    se = x.std() / 10.0
    assert a[0] == pytest.approx(49.5 - 1.96 * se, abs=0.6)
    assert a[1] == pytest.approx(49.5 + 1.96 * se, abs=0.6)
    assert bootstrap_ci([2.5] * 7) == (2.5, 2.5)
    assert bootstrap_ci([4.0]) == (4.0, 4.0)
    assert all(math.isnan(v) for v in bootstrap_ci([]))


def test_rate_and_mean_estimates():
    r = rate([True] * 8 + [False] * 2)
    assert (r.value, r.n) == (0.8, 10)
    assert (r.lo, r.hi) == wilson_interval(8, 10)
    e = mean([1.0, 2.0, math.nan, 3.0])
    assert (e.value, e.n) == (2.0, 3)
    assert e.std == pytest.approx(1.0)
    assert e.lo <= 2.0 <= e.hi


def test_summarize_averages_times_over_successes_only():
    ok = episode_metrics(record(straight_states(40), Outcome.REACHED))  # 2.0 s
    ok2 = episode_metrics(record(straight_states(60), Outcome.REACHED))  # 3.0 s
    coll = [False] * 9 + [True]
    bad = episode_metrics(record(straight_states(10, collision=coll), Outcome.COLLISION))
    s = summarize([ok, bad, ok2])
    assert s["success_rate"].value == pytest.approx(2 / 3)
    assert s["collision_rate"].value == pytest.approx(1 / 3)
    assert s["timeout_rate"].value == 0.0
    assert s["arriving_time_s"].value == pytest.approx(2.5)
    assert s["arriving_time_s"].n == 2
    assert s["arriving_time_s"].std == pytest.approx(math.sqrt(0.5))
    assert s["ego_score"].value == pytest.approx((100 + 90 + 100) / 3)
    assert s["path_length_m"].value == pytest.approx(2.5)  # 2.0 m and 3.0 m
    assert summarize([bad, ok2, ok]) == s  # order does not matter


def test_straight_line_time_is_reported_next_to_the_arriving_time():
    # start (0, 0), goal (5, 0), tolerance 0.3 m: 4.7 m at 2.0 m/s = 2.35 s (the hand-made
    # records do not reach the goal; the bound reads the scene only); a success and a collision
    ok = episode_metrics(record(straight_states(20), Outcome.REACHED))
    assert ok.straight_time_s == pytest.approx(2.35, abs=1e-12)
    assert episode_metrics(
        record(straight_states(20), Outcome.REACHED), max_speed_mps=1.0
    ).straight_time_s == pytest.approx(4.7, abs=1e-12)
    bad = episode_metrics(
        record(straight_states(10, collision=[False] * 9 + [True]), Outcome.COLLISION)
    )
    s = summarize([ok, bad])
    assert s["straight_time_s"].value == pytest.approx(2.35) and s["straight_time_s"].n == 1
    assert s["arriving_time_s"].n == 1  # the same successes
    # round trip, and records written before the field existed read as NaN
    assert EpisodeMetrics.from_dict(ok.to_dict()) == ok
    old = ok.to_dict()
    del old["straight_time_s"]
    assert math.isnan(EpisodeMetrics.from_dict(old).straight_time_s)
