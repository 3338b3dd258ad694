"""Evaluation conditions (``ssw eval --perturb``): parsing, scene edits, and what the runner's
policies and robot actually get under a perturbation (ssw.envs.perturb through the env)."""

from __future__ import annotations

import numpy as np
import pytest

from ssw.envs.perturb import PERTURBATIONS, PerturbConfig
from ssw.eval.conditions import (
    NONE,
    Condition,
    parse_condition,
    parse_conditions,
    scale_ped_speed,
    sweep_conditions,
)
from ssw.eval.runner import EpisodeTask, make_env, run_episode, run_task
from ssw.eval.suites import custom_suite, episode_specs
from ssw.scene import PedestrianSpec, RobotSpec, Scene, Wall
from ssw.sim2d import LaserConfig

LASER = LaserConfig()

#: A corridor with one pedestrian crossing ahead: most beams return, some do not.
CORRIDOR = Scene(
    robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=(6.0, 0.0)),
    obstacles=(Wall((-1.0, -1.5), (8.0, -1.5)), Wall((-1.0, 1.5), (8.0, 1.5))),
    pedestrians=(PedestrianSpec(start=(4.0, 1.0), waypoints=((4.0, -1.0),), pref_speed=0.5),),
    bounds=(-2.0, -3.0, 9.0, 3.0),
    time_limit_s=1.0,
    seed=11,
)


class Fixed:
    """Sends one fixed command and remembers every observation."""

    name = "fixed"
    privileged = False

    def __init__(self, cmd=(0.5, 0.0), env=None):
        self.cmd = np.asarray(cmd, dtype=float)
        self.env = env  # when given: also remember the robot's odometry at each step
        self.seen: list[dict] = []
        self.odom: list[tuple[np.ndarray, np.ndarray]] = []

    def reset(self, scene_info):
        self.seen, self.odom = [], []

    def act(self, obs):
        self.seen.append({k: np.array(v, copy=True) for k, v in obs.items()})
        if self.env is not None:
            self.odom.append(self.env.unwrapped.world.odometry())
        return self.cmd


@pytest.fixture(scope="module")
def env():
    e = make_env("empty")
    yield e
    e.close()


# --------------------------------------------------------------------------- parsing


def test_presets_and_key_values_parse_to_the_env_configs():
    for name, cfg in PERTURBATIONS.items():
        c = parse_condition(name)
        assert (c.name, c.perturb, c.ped_speed) == (name, cfg, 1.0)
    c = parse_condition(" real , cmd_delay_steps=0 ")
    assert c.name == "real,cmd_delay_steps=0"
    assert c.perturb.cmd_delay_steps == 0 and c.perturb.range_noise_std_m == 0.02
    c = parse_condition("ped_speed=1.5,range_bias_m=0.1")
    assert c.ped_speed == 1.5 and c.perturb == PerturbConfig(range_bias_m=0.1)
    assert c.describe() == "ped_speed=1.5,range_bias_m=0.1 (range_bias_m=0.1,ped_speed=1.5)"
    assert parse_condition("none") == NONE and parse_condition("") == NONE and not NONE.active
    assert parse_condition("ped_speed=1").active is False
    assert parse_condition("range_noise_std_m=0:0.05").perturb.range_noise_std_m == (0.0, 0.05)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("wind=2", "bad perturbation key 'wind'; keys: range_noise_std_m"),
        ("windy", "bad perturbation 'windy': not a preset (none, range_noise"),
        ("ped_speed=fast", "ped_speed: not a number"),
        ("ped_speed=-1", "ped_speed must be a factor >= 0"),
        ("cmd_delay_steps=1.5", "integer"),
        ("dropout_prob=2", "dropout_prob"),
    ],
)
def test_bad_conditions_name_the_problem(text, needle):
    with pytest.raises(ValueError, match=needle.replace("(", r"\(")):
        parse_condition(text)


def test_several_conditions_and_the_sweep():
    assert parse_conditions(None) == (NONE,)
    cs = parse_conditions(["none;odom_drift", "ped_speed=1.5"])
    assert [c.name for c in cs] == ["none", "odom_drift", "ped_speed=1.5"]
    sweep = parse_conditions("ped_speed=2", sweep=True)
    assert [c.name for c in sweep] == [*PERTURBATIONS, "ped_speed=2"]
    assert sweep[0] == NONE and sweep_conditions() == list(sweep[:-1])
    with pytest.raises(ValueError, match="'odom_drift' is given twice"):
        parse_conditions("odom_drift;odom_drift")
    with pytest.raises(ValueError, match="'none' is given twice"):
        parse_conditions("none", sweep=True)


def test_condition_dict_round_trip_is_exact_and_strict():
    for c in (NONE, parse_condition("train_dr,ped_speed=0.5"), parse_condition("radius")):
        assert Condition.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="key 'extra'"):
        Condition.from_dict({**NONE.to_dict(), "extra": 1})
    with pytest.raises(ValueError, match="unknown perturbation key 'wind'"):
        Condition.from_dict({"name": "x", "perturb": {"wind": 1}, "ped_speed": 1.0})


def test_ped_speed_scales_preferred_speeds_only():
    out = scale_ped_speed(CORRIDOR, 3.0)
    assert out.pedestrians[0].pref_speed == pytest.approx(1.5)
    assert out.pedestrians[0].waypoints == CORRIDOR.pedestrians[0].waypoints
    assert out.robot == CORRIDOR.robot and out.obstacles == CORRIDOR.obstacles
    assert scale_ped_speed(CORRIDOR, 1.0) is CORRIDOR
    assert parse_condition("ped_speed=3").apply_to_scene(CORRIDOR) == out


# --------------------------------------------------------------------------- in the runner


def test_range_bias_reaches_the_policy_exactly(env):
    clean, biased = Fixed(), Fixed()
    rec_c = run_episode(env, clean, CORRIDOR, "fixed")
    rec_b = run_episode(env, biased, CORRIDOR, "fixed", perturb="range_bias")
    # Same commands, no actuation perturbation: the same world, and the inner laser noise is
    # untouched, so each perceived return is the clean one + 0.05 m (clipped), max range stays.
    assert [s.pose.tolist() for s in rec_b.states] == [s.pose.tolist() for s in rec_c.states]
    assert len(clean.seen) == len(biased.seen) == 20
    for a, b in zip(clean.seen, biased.seen, strict=True):
        raw = a["raw_scan"].astype(np.float64)
        want = np.where(raw < LASER.range_max, np.clip(raw + 0.05, 0.1, LASER.range_max), raw)
        np.testing.assert_array_equal(b["raw_scan"], want.astype(np.float32))
        np.testing.assert_array_equal(b["goal"], a["goal"])
    assert np.sum(clean.seen[0]["raw_scan"] < LASER.range_max) > 500  # the walls are seen


def test_odometry_drift_shifts_the_goal_feature_not_the_truth(env):
    from ssw.task.observation import goal_feature

    clean, drift = Fixed(), Fixed(env=env)
    rec_c = run_episode(env, clean, CORRIDOR, "fixed")
    rec_d = run_episode(env, drift, CORRIDOR, "fixed", perturb="odom_heading_drift_rad_s=0.5")
    # At the start the odometry pose is the truth; its turn rate reads the 0.5 rad/s bias.
    np.testing.assert_array_equal(drift.seen[0]["goal"][:3], clean.seen[0]["goal"][:3])
    assert drift.seen[0]["goal"][3] == 0.5 and clean.seen[0]["goal"][3] == 0.0
    # The robot drives straight (the truth) while its odometry turns at 0.5 rad/s, and the
    # goal feature the policy gets is the one of the odometry pose.
    assert [s.pose.tolist() for s in rec_d.states] == [s.pose.tolist() for s in rec_c.states]
    assert rec_d.states[-1].pose[2] == 0.0
    robot = env.unwrapped.robot
    for k, (obs, (pose, twist)) in enumerate(zip(drift.seen, drift.odom, strict=True)):
        assert pose[2] == pytest.approx(0.5 * k * CORRIDOR.dt, abs=1e-12)
        want = goal_feature(pose, twist, CORRIDOR.robot.goal, robot.max_v, robot.max_w)
        np.testing.assert_array_equal(obs["goal"], want)
    assert drift.seen[-1]["goal"][1] < clean.seen[-1]["goal"][1] - 0.45  # goal seen to the right


def test_actuation_delay_holds_the_robot_then_the_env_is_clean_again(env):
    rec = run_episode(env, Fixed(), CORRIDOR, "fixed", perturb="actuation_delay")
    v = [float(s.velocity[0]) for s in rec.states]
    assert v[1] == v[2] == 0.0 and v[3] > 0.0  # two zero commands first (2 x 50 ms)
    assert rec.commands[0].tolist() == [0.5, 0.0]  # the record keeps what the policy sent
    # the cached env is reused: the next unperturbed episode is the clean one, bit for bit
    after = run_episode(env, Fixed(), CORRIDOR, "fixed")
    fresh = make_env("empty")
    try:
        ref = run_episode(fresh, Fixed(), CORRIDOR, "fixed")
    finally:
        fresh.close()
    assert [s.pose.tolist() for s in after.states] == [s.pose.tolist() for s in ref.states]
    assert after.states[1].velocity[0] > 0.0


def test_ped_speed_zero_freezes_the_crowd():
    spec = episode_specs(custom_suite("tiny", "crowd", {"n_pedestrians": 4}, 1, seed_base=5))[0]
    still = run_task(
        EpisodeTask(spec, "greedy", condition=parse_condition("ped_speed=0"), keep="trajectory")
    )
    peds = still.trajectory.peds[:, still.trajectory.ped_active[0]]
    assert peds.shape[1] > 0 and np.all(peds == peds[0])
    moving = run_task(EpisodeTask(spec, "greedy", keep="trajectory"))
    assert not np.all(moving.trajectory.peds == moving.trajectory.peds[0])
    assert still.perturbation == "ped_speed=0" and moving.perturbation == "none"
    assert still.key[:5] == moving.key[:5] and still.key != moving.key


def test_a_perturbed_result_replays_to_the_same_episode(tmp_path):
    from ssw.eval.records import read_results, write_results
    from ssw.eval.runner import replay, task_of
    from ssw.metrics import episode_metrics

    spec = episode_specs(custom_suite("tiny", "crowd", {"n_pedestrians": 4}, 1, seed_base=3))[0]
    task = EpisodeTask(spec, "greedy", condition=parse_condition("train_dr,ped_speed=1.3"))
    res = run_task(task)
    write_results(tmp_path / "r.jsonl", [res])
    (back,) = read_results(tmp_path / "r.jsonl")
    assert back.condition == task.condition.to_dict()
    assert task_of(back) == task
    assert episode_metrics(replay(back)) == res.metrics
    clean = run_task(EpisodeTask(spec, "greedy"))
    assert clean.condition is None and clean.metrics != res.metrics
