"""ClairvoyantPolicy ("oracle"): exact foresight of the pedestrians, beam search over commands."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import ssw.envs  # noqa: F401
from ssw.policies import make_policy
from ssw.policies.base import Policy
from ssw.policies.oracle import ClairvoyantPolicy
from ssw.policies.straight import StraightPolicy
from ssw.scenarios import generate
from ssw.scene import PedestrianSpec, RobotSpec, Scene

from .conftest import env_episode, wall_scene


def crossing_scene() -> Scene:
    """A pedestrian crosses the straight line to the goal just as the robot gets there."""
    ped = PedestrianSpec(start=(2.0, -2.5), waypoints=((2.0, 4.0),), radius=0.3, pref_speed=1.5)
    return Scene(
        robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=(6.0, 0.0)),
        pedestrians=(ped,),
        time_limit_s=15.0,
        name="crossing-one",
    )


def run_scene(env, policy, scene: Scene) -> tuple[str, float]:
    """One closed-loop episode of ``policy`` on ``scene``: (outcome, time [s])."""
    obs, info = env.reset(seed=0, options={"scene": scene})
    base = env.unwrapped
    policy.reset({"scene": scene, "robot": base.robot, "dt": scene.dt})
    while True:
        o = {**obs, "raw_scan": info["raw_scan"], "state": base.state}
        obs, _, term, trunc, info = env.step(np.asarray(policy.act(o), dtype=np.float32))
        if term or trunc:
            return info["outcome"], float(base.state.t)


def test_by_name_and_protocol():
    pol = make_policy("oracle")
    assert isinstance(pol, ClairvoyantPolicy) and isinstance(pol, Policy)
    assert pol.name == "oracle" and pol.privileged is True


def test_foresight_is_exact():
    """The pedestrians it predicts at reset are where the 2D world puts them, step by step."""
    scene = generate("crowd", 5_000_123, {"scenario": "random", "n_pedestrians": 12})
    env = gym.make("ssw/Crowd-v0", action_mode="vw")
    env.reset(seed=0, options={"scene": scene})
    base = env.unwrapped
    pol = ClairvoyantPolicy()
    pol.reset({"scene": scene, "robot": base.robot, "dt": scene.dt})
    worst = 0.0
    for k in range(1, 41):
        env.step(np.array([0.0, 0.0], dtype=np.float32))  # pedestrians ignore the robot anyway
        s = base.state
        assert pol.ped_act[2 * k].tolist() == s.ped_active.tolist()
        worst = max(worst, float(np.abs(pol.ped_pos[2 * k] - s.ped_pos).max()))
    assert worst == 0.0


def test_passes_a_crossing_pedestrian_that_the_straight_policy_hits():
    scene = crossing_scene()
    env = gym.make("ssw/Crowd-v0", action_mode="vw")
    assert run_scene(env, StraightPolicy(), scene)[0] == "collision"
    outcome, t = run_scene(env, ClairvoyantPolicy(), scene)
    assert outcome == "reached" and t < 6.0  # 6 m at <= 2 m/s: 3 s plus the detour


def test_goes_through_a_gap_in_a_wall():
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    scene = wall_scene(2.0, (-0.2, 1.2), goal=(4.0, 0.0))
    assert run_scene(env, ClairvoyantPolicy(), scene)[0] == "reached"


def test_bad_use_fails_clearly():
    with pytest.raises(ValueError, match="bad settings"):
        ClairvoyantPolicy(beam=0)
    with pytest.raises(ValueError, match="bad settings"):
        ClairvoyantPolicy(reverse_mps=-1.0)
    with pytest.raises(RuntimeError, match="before reset"):
        ClairvoyantPolicy().act({})
    pol = ClairvoyantPolicy()
    pol.reset({"scene": crossing_scene(), "dt": 0.05})
    with pytest.raises(ValueError, match="privileged"):
        pol.act({"goal": np.zeros(4)})


def test_env_episode_helper_runs_it():
    env = gym.make("ssw/Empty-v0", action_mode="vw")
    outcome, poses, t = env_episode(env, ClairvoyantPolicy(), 3)
    assert outcome == "reached" and len(poses) > 2


def test_commands_are_forward_only_unless_reverse_is_asked_for():
    scene = crossing_scene()
    fwd, rev = ClairvoyantPolicy(), ClairvoyantPolicy(reverse_mps=1.0)
    for pol in (fwd, rev):
        pol.reset({"scene": scene, "dt": scene.dt})
    assert fwd._cmd[:, 0].min() == 0.0 and fwd._cmd[:, 0].max() == 2.0
    assert sorted(set(rev._cmd[:, 0]) - set(fwd._cmd[:, 0])) == [-1.0, -0.5]


def test_paper_action_space_keeps_only_expressible_commands():
    """oracle-paper plans with what a = [a_x, a_y] in [-1.5, 1.5]^2 can command through
    v = |a|, omega = atan2(a_y, a_x): no turn on the spot, 2 m/s only at 0.72-0.85 rad/s."""
    from ssw.policies.oracle import PaperActionClairvoyantPolicy, paper_expressible
    from ssw.robot import jackal
    from ssw.task.action import paper_action_to_cmd

    pol = make_policy("oracle-paper")
    assert isinstance(pol, PaperActionClairvoyantPolicy) and pol.name == "oracle-paper"
    assert pol.privileged is True
    scene = crossing_scene()
    full, coarse = ClairvoyantPolicy(), ClairvoyantPolicy(action_space="paper")
    for p in (pol, full, coarse):
        p.reset({"scene": scene, "dt": scene.dt})
    cmds = {(round(v, 4), round(w, 4)) for v, w in coarse._cmd}
    # 5 speeds x 7 turn rates in the full set; v = 0 keeps omega = 0 only, 0.5 and 1 m/s
    # keep abs(omega) <= 2 (4 > pi), 1.5 m/s keeps 0, +-1, +-2, 2 m/s only the corner
    assert len(full._cmd) == 35 and len(coarse._cmd) == 1 + 5 + 5 + 5 + 2
    assert (0.0, 2.0) not in cmds and (2.0, 0.0) not in cmds and (1.0, 4.0) not in cmds
    assert (2.0, 0.7227) in cmds and (2.0, -0.7227) in cmds and (1.5, 2.0) in cmds
    # oracle-paper's finer grid: 0.25 m/s steps x 9 turn rates up to 3 rad/s; 1.75 m/s keeps
    # +-1 only, 2 m/s only the corner
    assert len(pol._cmd) == 1 + 6 * 9 + 2 + 2
    assert pol._cmd[:, 0].min() == 0.0 and np.isclose(pol._cmd[:, 0].max(), 2.0)
    robot = jackal()
    for v, w in np.concatenate((pol._cmd, coarse._cmd)):  # each is the image of an a in the box
        a = np.array([v * np.cos(w), v * np.sin(w)])
        assert np.abs(a).max() <= 1.5 + 1e-9
        assert np.allclose(paper_action_to_cmd(np.clip(a, -1.5, 1.5), robot), (v, w), atol=1e-6)
    assert not paper_expressible(0.0, 1.0) and paper_expressible(0.0, 0.0)
    assert not paper_expressible(2.0, 0.0) and paper_expressible(1.5, 0.0)
    assert paper_expressible(2.0, 0.8) and not paper_expressible(2.0, 0.9)
    assert not paper_expressible(0.5, 3.2) and not paper_expressible(-0.5, 0.0)
    with pytest.raises(ValueError, match="action_space"):
        ClairvoyantPolicy(action_space="box")


def test_paper_action_oracle_still_passes_the_crossing_pedestrian():
    env = gym.make("ssw/Crowd-v0", action_mode="vw")
    outcome, t = run_scene(env, make_policy("oracle-paper"), crossing_scene())
    assert outcome == "reached" and t < 7.0
