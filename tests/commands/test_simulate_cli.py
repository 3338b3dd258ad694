"""``ssw simulate`` and its measurement function on analytic and generated scenes."""

from __future__ import annotations

import contextlib
import io
import math
import re

import numpy as np
import pytest

import ssw.scenarios as scenarios
from ssw.cli import main
from ssw.commands.simulate import simulate_crowd
from ssw.scene import Circle, PedestrianSpec, RobotSpec, Scene


def run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


def two_walkers(**kw) -> Scene:
    """Two pedestrians 4 m apart walking in parallel to one waypoint 2 m ahead each."""
    return Scene(
        robot=RobotSpec(start=(-4.0, -4.0, 0.0), goal=(-4.0, 4.0)),
        pedestrians=(
            PedestrianSpec(start=(0.0, 0.0), waypoints=((2.0, 0.0),), radius=0.3, pref_speed=1.0),
            PedestrianSpec(start=(0.0, 4.0), waypoints=((2.0, 4.0),), radius=0.3, pref_speed=1.0),
        ),
        time_limit_s=5.0,
        **kw,
    )


def test_parallel_walkers_analytic_summary():
    s = simulate_crowd(two_walkers())
    assert s.n_pedestrians == 2 and s.steps == 100 and s.duration_s == pytest.approx(5.0)
    assert s.arrivals == 2  # one waypoint each, not looping
    assert s.min_pair_distance_m == pytest.approx(4.0 - 0.6, abs=1e-9)  # they never converge
    assert s.max_speed_mps == pytest.approx(1.0, abs=1e-9)
    assert s.max_penetration_m == 0.0 and s.step_seconds > 0
    s2 = simulate_crowd(two_walkers(), duration_s=1.0, dt=0.1)
    assert s2.steps == 10 and s2.arrivals == 0  # 1 m walked of 2


def test_penetration_of_a_pedestrian_standing_in_an_obstacle():
    scene = Scene(
        robot=RobotSpec(start=(-4.0, 0.0, 0.0), goal=(4.0, 0.0)),
        obstacles=(Circle(center=(0.0, 3.0), radius=0.4),),
        pedestrians=(PedestrianSpec(start=(0.0, 2.5), waypoints=((0.0, 2.5),), pref_speed=0.0),),
        time_limit_s=1.0,
    )
    s = simulate_crowd(scene)
    # signed distance 0.5 - 0.4 = 0.1 to a disc of radius 0.3: 0.2 m deep, standing still
    assert s.max_penetration_m == pytest.approx(0.2, abs=1e-9)
    assert math.isinf(s.min_pair_distance_m)  # one pedestrian: no pair
    assert s.max_speed_mps == 0.0


def test_walk_in_is_ignored_until_it_enters():
    base = two_walkers()
    late = base.replace(
        pedestrians=(base.pedestrians[0], base.pedestrians[1].__class__(
            start=(0.0, 4.0), waypoints=((2.0, 4.0),), radius=0.3, enter_time_s=100.0,
        )),
    )  # fmt: skip
    s = simulate_crowd(late)
    assert s.arrivals == 1 and math.isinf(s.min_pair_distance_m)


def parse(out: str) -> dict[str, float]:
    def num(pattern: str) -> float:
        m = re.search(pattern, out, re.MULTILINE)
        assert m, (pattern, out)
        return float(m.group(1).replace(",", ""))

    return {
        "peds": num(r"^pedestrians: (\d+)  arrivals"),
        "arrivals": num(r"arrivals: (\d+) waypoints reached"),
        "pair": num(r"min pairwise distance: (-?[\d.]+) m"),
        "pen": num(r"max obstacle penetration: ([\d.]+) m"),
        "sps": num(r"speed: ([\d,]+) steps/s"),
        "steps": num(r"simulated: [\d.]+ s in (\d+) steps"),
    }


def test_cli_summary_matches_the_library_for_a_generated_crowd():
    rc, out, err = run_cli("simulate", "--seed", "2", "--set", "n_pedestrians=4")
    assert rc == 0 and err == ""
    got = parse(out)
    ref = simulate_crowd(scenarios.generate("crowd", 2, {"n_pedestrians": 4}))
    assert got["peds"] == 4 and got["steps"] == 500
    assert got["arrivals"] == ref.arrivals and got["arrivals"] >= 4  # they keep moving
    assert got["pair"] == pytest.approx(ref.min_pair_distance_m, abs=5e-5)
    assert got["pen"] == 0.0 and got["sps"] > 0


def test_cli_on_a_scene_file_and_with_obstacles(tmp_path):
    f = tmp_path / "c.json"
    scenarios.generate("combined", 1, {"crowd": {"n_pedestrians": 3}}).save(f)
    rc, out, _ = run_cli("simulate", "--scene", str(f), "--duration", "5")
    assert rc == 0
    got = parse(out)
    assert got["peds"] == 3 and got["steps"] == 100
    assert got["pen"] <= 0.01  # ORCA keeps them out of the obstacles (DESIGN.md §5)
    rc, _, err = run_cli("simulate", "--scenario", "maze")
    assert rc == 1 and "unknown scenario 'maze'" in err and err.count("\n") == 1
    rc, _, err = run_cli("simulate", "--duration", "nan")
    assert rc == 1 and "need dt > 0 and duration >= 0" in err


def test_generated_crowds_keep_moving():
    """Looping routes keep pedestrians walking through the episode (not stuck, not done)."""
    from ssw.crowd import Crowd

    for seed in range(3):
        scene = scenarios.generate("crowd", seed, {"n_pedestrians": 8, "p_walk_in": 0.0})
        crowd = Crowd(scene)
        moving = []
        for k in range(round(scene.time_limit_s / scene.dt)):
            crowd.step(scene.dt)
            if k >= 300:  # the last 10 s
                moving.append(np.mean(np.hypot(*crowd.velocities.T) > 0.1))
        assert np.mean(moving) > 0.5, seed
