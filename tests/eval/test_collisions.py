"""Collision geometry (ssw.eval.collisions) and the report over an eval run (eval/collision_report)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ssw.eval.collisions import collision_table, contact_of, summarize
from ssw.eval.records import write_results
from ssw.scene import RobotSpec, Scene
from ssw.types import EpisodeRecord, Outcome, WorldState

ROOT = Path(__file__).resolve().parents[2]


def _state(v: float, ped_xy, ped_v, with_: str | None, theta: float = 0.0) -> WorldState:
    return WorldState(
        t=0.0,
        pose=np.array([1.0, 2.0, theta]),
        velocity=np.array([v, 0.0]),
        ped_pos=np.array([ped_xy], dtype=float),
        ped_vel=np.array([ped_v], dtype=float),
        ped_radius=np.array([0.3]),
        ped_active=np.array([True]),
        collision=with_ is not None,
        collided_with=with_,
        nearest_obstacle_m=5.0,
        nearest_pedestrian_m=0.0,
        robot_radius=0.3,
    )


def _record(states, outcome=Outcome.COLLISION) -> EpisodeRecord:
    scene = Scene(robot=RobotSpec((1.0, 2.0, 0.0), (8.0, 2.0)), name="t")
    return EpisodeRecord(scene, "m", list(states), np.zeros((len(states) - 1, 2)), outcome)


def test_a_pedestrian_hit_ahead_left_by_a_fast_robot():
    # Pedestrian at 60 deg left, 0.6 m away, standing; the robot drives at 2 m/s along +x.
    p = (1.0 + 0.6 * math.cos(math.radians(60)), 2.0 + 0.6 * math.sin(math.radians(60)))
    states = [_state(1.0, p, (0.0, 0.0), None)] * 10 + [_state(2.0, p, (0.0, 0.0), "pedestrian")]
    c = contact_of(_record(states))
    assert c.with_ == "pedestrian"
    assert c.bearing_deg == pytest.approx(60.0)
    assert not c.blind
    assert c.speed_mps == 2.0
    assert c.mean_speed_mps == pytest.approx((9 * 1.0 + 2.0) / 10)  # the last 0.5 s = 10 states
    assert c.robot_closing_mps == pytest.approx(1.0)  # 2 cos 60
    assert c.ped_closing_mps == pytest.approx(0.0)
    assert not c.ped_driven


def test_a_pedestrian_walking_into_a_stopped_robot_from_behind_is_blind_and_theirs():
    # Robot heading +y (90 deg), pedestrian 170 deg from that heading, walking at it at 1 m/s.
    th = math.pi / 2
    b = th + math.radians(170)
    p = (1.0 + 0.6 * math.cos(b), 2.0 + 0.6 * math.sin(b))
    v = (-math.cos(b), -math.sin(b))
    c = contact_of(_record([_state(0.0, p, v, "pedestrian", th)] * 3))
    assert c.bearing_deg == pytest.approx(170.0)
    assert c.blind  # |170| > 135 (the 270 deg laser)
    assert not contact_of(_record([_state(0.0, p, v, "pedestrian", th)] * 3), fov_deg=360.0).blind
    assert c.ped_closing_mps == pytest.approx(1.0)
    assert c.robot_closing_mps == pytest.approx(0.0)
    assert c.ped_driven


def test_no_contact_without_a_collision_and_obstacles_have_no_bearing():
    p = (5.0, 5.0)
    assert contact_of(_record([_state(1.0, p, (0, 0), None)] * 2, Outcome.REACHED)) is None
    c = contact_of(_record([_state(1.5, p, (0, 0), "obstacle")] * 2))
    assert c.with_ == "obstacle" and math.isnan(c.bearing_deg) and c.speed_mps == 1.5


def test_summary_counts_and_fractions():
    ahead = (1.0 + 0.6 * math.cos(math.radians(60)), 2.0 + 0.6 * math.sin(math.radians(60)))
    behind = (1.0 - 0.6, 2.0)  # 180 deg
    a = contact_of(_record([_state(2.0, ahead, (0, 0), "pedestrian")] * 2))
    b = contact_of(_record([_state(0.0, behind, (1.0, 0.0), "pedestrian")] * 2))
    o = contact_of(_record([_state(0.5, (9, 9), (0, 0), "obstacle")] * 2))
    s = summarize(5, [a, None, b, o, None])
    assert (s.episodes, s.collisions, s.with_pedestrians) == (5, 3, 2)
    assert s.blind == 0.5 and s.side == 0.5 and s.ped_driven == 0.5
    assert s.median_speed_mps == 0.5 and s.fast == pytest.approx(1 / 3)
    assert s.row()[:4] == ["5", "3", "2", "50 %"]
    empty = summarize(2, [None, None])
    assert empty.collisions == 0 and math.isnan(empty.blind) and empty.row()[3] == "–"


def test_report_replays_the_collisions_of_an_eval_run(serial_results, tmp_path):
    # Maps first: the report keeps the file's order of groups, not the alphabetical one.
    results = sorted(serial_results, key=lambda r: r.suite != "tiny-maps")
    write_results(tmp_path / "records.jsonl", results)
    text = collision_table(tmp_path, ["straight"], "group")
    rows = [line.split(" | ") for line in text.splitlines()[2:]]
    expect = {}
    for r in serial_results:
        if r.method == "straight":
            key = f"{r.suite}/{r.group}"
            n, k = expect.get(key, (0, 0))
            expect[key] = (n + 1, k + int(r.metrics.collision))
    got = {row[2]: (int(row[3]), int(row[4])) for row in rows}
    assert got == expect
    order = [f"{r.suite}/{r.group}" for r in results if r.method == "straight"]
    assert [row[2] for row in rows] == list(dict.fromkeys(order))
    assert rows[0][2].startswith("tiny-maps/")
    assert sum(k for _, k in got.values()) > 0  # the straight line meets the tiny crowd


def test_stop_counterfactual_replays_the_commands(serial_results, tmp_path):
    from ssw.eval.collisions import stop_avoids
    from ssw.eval.runner import replay

    hits = [r for r in serial_results if r.method == "straight" and r.metrics.collision]
    assert hits
    r = hits[0]
    record = replay(r)
    n = len(record.commands)
    assert stop_avoids(r, record, 0) is False  # all its commands again: the same contact
    assert stop_avoids(r, record, n) is None  # nothing to replay before the stop
    # a stop from the first step: the robot never moves, so only a pedestrian can reach it
    assert stop_avoids(r, record, n - 1) in (True, False)
    with pytest.raises(ValueError, match="steps_before"):
        stop_avoids(r, record, -1)
    write_results(tmp_path / "records.jsonl", serial_results)
    text = collision_table(tmp_path, ["straight"], "group", stop_before=[0, 3])
    lines = text.splitlines()
    assert lines[0].endswith(
        "| avoided by a stop 0 steps before | avoided by a stop 3 steps before |"
    )
    for row in (line.split(" | ") for line in lines[2:]):
        k = int(row[4])
        if k == 0:
            assert row[-2:] == ["–", "– |"]
        else:
            assert row[-2] == f"0 of {k}"  # a stop at the contact step avoids nothing
            m, _, of = row[-1].rstrip(" |").partition(" of ")
            assert 0 <= int(m) <= int(of) <= k


def test_report_errors_name_the_file(tmp_path, capsys, eval_script):
    mod = eval_script("collision_report")
    assert mod.main([str(tmp_path / "nowhere")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("collision_report: error:") and "records.jsonl" in err
    assert len(err.splitlines()) == 1
