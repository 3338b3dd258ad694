"""Perturbations: parsing, scene edits, seeded observation noise, command delay."""

from __future__ import annotations

import numpy as np
import pytest

from ssw.eval.perturb import ObsPerturber, Perturbation, parse_perturbation, perturb_scene
from ssw.scene import PedestrianSpec, RobotSpec, Scene


def test_parse_and_label():
    p = parse_perturbation("scan_noise=0.05, cmd_delay=2")
    assert p == Perturbation(scan_noise=0.05, cmd_delay=2)
    assert isinstance(p.cmd_delay, int)
    assert p.label() == "scan_noise=0.05,cmd_delay=2"
    assert parse_perturbation(None) == Perturbation() and not Perturbation().active
    with pytest.raises(ValueError, match="keys: scan_noise"):
        parse_perturbation("wind=3")
    with pytest.raises(ValueError, match="not a number"):
        parse_perturbation("scan_noise=lots")
    with pytest.raises(ValueError, match="scan_dropout"):
        Perturbation(scan_dropout=1.5)


def test_ped_speed_scales_preferred_speeds_only():
    ped = PedestrianSpec(start=(1.0, 1.0), waypoints=((2.0, 2.0),), pref_speed=1.2)
    scene = Scene(robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=(3.0, 0.0)), pedestrians=(ped,))
    out = perturb_scene(scene, Perturbation(ped_speed=0.5))
    assert out.pedestrians[0].pref_speed == pytest.approx(0.6)
    assert out.pedestrians[0].start == ped.start
    assert perturb_scene(scene, Perturbation()) is scene


def test_observation_noise_is_seeded_and_clipped():
    obs = {
        "scan": np.full((40, 216), 9.99, np.float32),
        "goal": np.array([3.0, 0.5, 0, 0], np.float32),
        "raw_scan": np.full(1081, 0.05, np.float32),
    }
    p = Perturbation(scan_noise=0.5, goal_noise=0.2)
    a = ObsPerturber(p, 42, 10.0).obs(obs)
    b = ObsPerturber(p, 42, 10.0).obs(obs)
    np.testing.assert_array_equal(a["scan"], b["scan"])
    assert a["scan"].max() <= 10.0 and a["raw_scan"].min() >= 0.0
    assert not np.array_equal(a["scan"], obs["scan"])
    assert a["goal"][0] != 3.0 and a["goal"][2] == 0.0
    c = ObsPerturber(p, 43, 10.0).obs(obs)
    assert not np.array_equal(a["scan"], c["scan"])


def test_dropout_one_reads_max_range_and_delay_shifts_commands():
    obs = {"scan": np.ones((2, 3), np.float32), "goal": np.zeros(4, np.float32)}
    out = ObsPerturber(Perturbation(scan_dropout=1.0), 0, 10.0).obs(obs)
    assert np.all(out["scan"] == 10.0)
    d = ObsPerturber(Perturbation(cmd_delay=2), 0, 10.0)
    sent = [d.cmd(np.array([float(i), 0.0]))[0] for i in range(1, 5)]
    assert sent == [0.0, 0.0, 1.0, 2.0]
