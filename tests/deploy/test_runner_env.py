"""The runner and the env build the same observation and action from the same scan history.

An env episode (crowd scene, laser noise on, a random-weight DDPG actor driving) is replayed
into a PolicyRunner: each step's two raw frames (``world.scans()``) as UTM-30LX ScanMsgs
stamped k * 25 ms, and the frame poses (``world.scan_poses()``) with the achieved velocity as
odometry at the same stamps. The runner's observation must equal the env's bit for bit and
its command the env-side policy's to 1e-6.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import ssw.envs  # noqa: F401  (registers the ids)
from ssw.deploy.runner import PolicyRunner
from ssw.deploy.scan_adapter import BeamLayout, ScanMsg

FRAME_DT = 0.025


def replay(env, runner, env_policy, steps: int, seed: int):
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    world, laser = base.world, base.laser
    goal = base.scene.robot.goal
    runner.set_goal(float(goal[0]), float(goal[1]))

    def feed(first_frame: int) -> None:
        scans, poses = world.scans(), world.scan_poses()
        vel = base.state.velocity
        for i, (r, p) in enumerate(zip(scans, poses, strict=True)):
            t = (first_frame + i) * FRAME_DT
            msg = ScanMsg(
                -laser.fov_rad / 2,
                laser.fov_rad / 2,
                laser.angle_increment,
                laser.range_min,
                30.0,
                r,
            )
            runner.on_scan(msg, t)
            runner.on_odom(p, vel, t)

    feed(-1)  # the two load frames, at t = -0.025 and 0
    compared = 0
    for step in range(steps + 1):
        now = step * 2 * FRAME_DT
        cmd_runner = runner.step(now)
        seen = runner.policy.seen[-1]
        np.testing.assert_array_equal(seen["scan"], obs["scan"])
        np.testing.assert_array_equal(seen["goal"], obs["goal"])
        cmd_env = env_policy.act(dict(obs))
        np.testing.assert_allclose(cmd_runner, cmd_env, atol=1e-6, rtol=0)
        compared += 1
        obs, _, term, trunc, _ = env.step(np.asarray(cmd_env, dtype=np.float32))
        if term or trunc:
            break
        feed(2 * step + 1)
    return compared


def test_runner_observation_and_action_equal_the_envs(make_actor_policy):
    from ssw.sim2d import LaserConfig

    env = gym.make("ssw/Crowd-v0", action_mode="vw")
    runner_policy, actor = make_actor_policy(3)
    env_policy, _ = make_actor_policy(3)
    layout = BeamLayout.from_laser(LaserConfig())
    runner = PolicyRunner(runner_policy, layout=layout)
    n = replay(env, runner, env_policy, steps=40, seed=11)
    assert n >= 20
    # The episode exercised the calibration: the robot turned, frames were rolled.
    omega = np.array([o["goal"][3] for o in runner_policy.seen])
    assert np.sum(np.abs(omega)) * 0.05 > 10 * runner.history.beam_step_rad
    env.close()
