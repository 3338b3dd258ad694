"""CADRL: rotation-invariant joint state, unicycle action set, lookahead rewards, checkpoints,
and (trained briefly) better success than driving straight through a crowd of 4."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import ssw.envs  # noqa: F401
from ssw.assets import asset_path
from ssw.policies.cadrl import (
    CADRLConfig,
    CADRLPolicy,
    CheckpointError,
    ValueNetwork,
    joint_features,
)
from ssw.robot import jackal
from ssw.types import WorldState

SHIPPED = asset_path("policies", "cadrl", "policy.pt")


def make_state(pose, vel, ped_pos, ped_vel, active=None, ped_r=None) -> WorldState:
    ped_pos = np.asarray(ped_pos, float).reshape(-1, 2)
    n = len(ped_pos)
    return WorldState(
        t=0.0,
        pose=np.asarray(pose, float),
        velocity=np.asarray(vel, float),
        ped_pos=ped_pos,
        ped_vel=np.asarray(ped_vel, float).reshape(-1, 2),
        ped_radius=np.full(n, 0.3) if ped_r is None else np.asarray(ped_r, float),
        ped_active=np.ones(n, bool) if active is None else np.asarray(active, bool),
        collision=False,
        collided_with=None,
        nearest_obstacle_m=math.inf,
        nearest_pedestrian_m=math.inf,
        robot_radius=jackal().radius_m,
    )


def rotate_scene(state: WorldState, goal, angle: float, centre, shift):
    """The same scene rotated by ``angle`` about ``centre`` and translated by ``shift``."""
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s], [s, c]])
    ctr = np.asarray(centre, float)

    def p(x):
        return (np.asarray(x, float) - ctr) @ R.T + ctr + shift

    pose = np.append(p(state.pose[:2]), state.pose[2] + angle)
    st = make_state(pose, state.velocity, p(state.ped_pos), state.ped_vel @ R.T, state.ped_active)
    return st, p(goal)


@pytest.fixture
def random_policy():
    torch.manual_seed(3)
    return CADRLPolicy(net=ValueNetwork())


def crowd_state(rng, n=5):
    return make_state(
        pose=(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-3, 3)),
        vel=(rng.uniform(0, 1), rng.uniform(-1, 1)),
        ped_pos=rng.uniform(-3, 3, (n, 2)),
        ped_vel=rng.uniform(-1, 1, (n, 2)),
        active=rng.random(n) < 0.8,
    )


@pytest.mark.parametrize("seed", range(5))
def test_value_is_rotation_and_translation_invariant(random_policy, seed):
    rng = np.random.default_rng(seed)
    state, goal = crowd_state(rng), rng.uniform(-4, 4, 2)
    angle = rng.uniform(-math.pi, math.pi)
    rot, rgoal = rotate_scene(state, goal, angle, rng.uniform(-5, 5, 2), rng.uniform(-3, 3, 2))
    pol = random_policy
    f0, f1 = pol.state_features(state, goal), pol.state_features(rot, rgoal)
    assert np.abs(f0 - f1).max() < 1e-9
    v0, v1 = pol.state_value(state, goal), pol.state_value(rot, rgoal)
    assert abs(v0 - v1) < 1e-6
    _, q0 = pol.lookahead(state, goal)
    _, q1 = pol.lookahead(rot, rgoal)
    assert np.abs(q0 - q1).max() < 1e-6
    # ... while the value does depend on the scene (the test could fail).
    moved = make_state(state.pose, state.velocity, state.ped_pos + 0.5, state.ped_vel)
    assert abs(pol.state_value(moved, goal) - v0) > 1e-6


def test_joint_features_in_the_goal_frame():
    r = jackal().radius_m
    # Robot at (1, 1) heading +y; goal at (1, 4) -> goal frame x = world +y.
    f = joint_features(
        np.array([1.0, 1.0]),
        math.pi / 2,
        0.5,
        0.2,
        np.array([1.0, 4.0]),
        1.0,
        r,
        np.array([[0.0, 3.0]]),
        np.array([[1.0, 0.0]]),
        np.array([0.25]),
    )[0]
    expect = [3.0, 1.0, 0.5, 0.2, 1.0, 0.0, r, 2.0, 1.0, 0.0, -1.0, 0.25, math.sqrt(5), 0.25 + r]
    assert f == pytest.approx(expect, abs=1e-12)


def test_action_set_is_the_unicycle_dynamic_window(random_policy):
    pol = random_policy
    r = jackal()
    for v0, w0 in [(0.0, 0.0), (1.0, 3.9), (0.3, -4.0), (2.0, 0.5)]:
        acts = pol.action_set(v0, w0)
        assert len(acts) == len(pol.cfg.speed_fractions) * (pol.cfg.n_omega + 1)
        v, w = acts[:, 0], acts[:, 1]
        assert np.all(
            (v >= max(0.0, v0 - 1.0) - 1e-12) & (v <= min(pol.cfg.v_pref_mps, v0 + 1.0) + 1e-12)
        )
        assert np.all(
            (w >= max(-r.max_w, w0 - 1.25) - 1e-12) & (w <= min(r.max_w, w0 + 1.25) + 1e-12)
        )
    acts = pol.action_set(0.0, 0.0)
    assert set(np.round(acts[:, 0], 12)) == {0.0, 0.25, 0.5, 0.75, 1.0}
    assert 0.0 in acts[:, 1] and acts[:, 1].max() == pytest.approx(1.25)


def test_lookahead_rewards():
    torch.manual_seed(3)
    pol = CADRLPolicy(CADRLConfig(lookahead_s=0.25), net=ValueNetwork())
    pol.reset({"dt": 0.05})
    # A pedestrian (r = 0.3) 0.9 m ahead walking at the robot at 1 m/s: the gap is
    # 0.9 - 0.3 - 0.309 = 0.291 m. Driving on at 1 m/s closes 2 m/s * 0.25 s = 0.5 m -> a
    # collision; standing still closes 0.25 m -> none.
    st = make_state((0, 0, 0), (1.0, 0.0), [[0.9, 0.0]], [[-1.0, 0.0]])
    acts, q = pol.lookahead(st, np.array([5.0, 0.0]))
    fast = (acts[:, 0] == 1.0) & (acts[:, 1] == 0.0)
    stop = (acts[:, 0] == 0.0) & (acts[:, 1] == 0.0)
    assert q[fast] == pytest.approx(pol.cfg.collision_reward, abs=1e-5)
    assert np.all(q[stop] > pol.cfg.collision_reward + 0.01)
    # The stop's discomfort: d_min = 0.291 - 0.25 = 0.041 < 0.2 over the 0.25 s lookahead.
    d_min = 0.9 - 0.25 - 0.3 - jackal().radius_m
    disc = pol.cfg.discomfort_factor * (d_min - 0.2) * 0.25
    nxt = joint_features(
        np.zeros(2),
        0.0,
        0.0,
        0.0,
        np.array([5.0, 0.0]),
        1.0,
        jackal().radius_m,
        np.array([[0.65, 0.0]]),
        np.array([[-1.0, 0.0]]),
        np.array([0.3]),
    )
    expect = disc + pol.gamma_bar * pol.values(nxt).min() - 1e-6 * 5.0  # the tie-break
    assert q[stop] == pytest.approx(expect, abs=1e-6)
    assert pol.gamma_bar == pytest.approx(0.9**0.25)
    # The goal within reach in one lookahead: reaching it is worth the goal reward.
    st = make_state((0, 0, 0), (1.0, 0.0), np.zeros((0, 2)), np.zeros((0, 2)))
    pol.goal_tolerance_m = 0.3
    acts, q = pol.lookahead(st, np.array([0.4, 0.0]))
    assert q[fast] == pytest.approx(pol.cfg.goal_reward, abs=1e-5)


def test_checkpoint_round_trip(tmp_path, random_policy):
    pol = random_policy
    pol.save(tmp_path / "policy.pt", card={"name": "cadrl-test"})
    back = CADRLPolicy.load(tmp_path)
    assert back.cfg == pol.cfg
    rng = np.random.default_rng(0)
    st, goal = crowd_state(rng), np.array([3.0, 1.0])
    assert back.state_value(st, goal) == pol.state_value(st, goal)
    assert (tmp_path / "model_card.json").is_file()
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="bad.pt"):
        CADRLPolicy.load(tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match="no such"):
        CADRLPolicy.load(tmp_path / "missing.pt")


def test_config_rejects_unknown_keys():
    with pytest.raises(CheckpointError, match="bogus"):
        CADRLConfig.from_dict({"bogus": 1})


def test_needs_the_state():
    with pytest.raises(ValueError, match="privileged"):
        CADRLPolicy(net=ValueNetwork()).act({"goal": np.zeros(4)})


@pytest.mark.skipif(not SHIPPED.is_file(), reason="no shipped CADRL checkpoint")
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_shipped_checkpoint_reaches_the_goal_in_an_empty_scene(run_env_episode, seed):
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    outcome, _, _ = run_env_episode(env, CADRLPolicy.load(SHIPPED), seed)
    assert outcome == "reached"


@pytest.mark.skipif(not SHIPPED.is_file(), reason="no shipped CADRL checkpoint")
def test_shipped_checkpoint_beats_straight_on_a_crowd_of_4():
    from ssw.policies.cadrl_train import evaluate
    from ssw.policies.straight import StraightPolicy

    cadrl = evaluate(CADRLPolicy.load(SHIPPED), (4,), 30, "val", seed_base=500)["4"]
    straight = evaluate(StraightPolicy(), (4,), 30, "val", seed_base=500)["4"]
    assert cadrl["success"] > straight["success"] + 0.15


def test_overestimated_values_never_beat_reaching_the_goal():
    net = ValueNetwork()
    with torch.no_grad():
        last = net.mlp[-1]
        last.weight.zero_()
        last.bias.fill_(5.0)  # V = 5 everywhere, far above the goal reward
    pol = CADRLPolicy(net=net)
    pol.reset({"dt": 0.05})
    st = make_state((0, 0, 0), (1.0, 0.0), np.zeros((0, 2)), np.zeros((0, 2)))
    acts, q = pol.lookahead(st, np.array([0.6, 0.0]))
    assert q.max() == pytest.approx(pol.cfg.goal_reward, abs=1e-5)
    stop = (acts[:, 0] == 0.0) & (acts[:, 1] == 0.0)
    assert np.all(q[stop] == pytest.approx(pol.gamma_bar * pol.cfg.goal_reward, abs=1e-5))
    v, _ = pol.choose(st, np.array([0.6, 0.0]))
    assert v > 0.0
