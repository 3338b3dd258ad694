"""Env throughput with a random policy, and where the time goes.

Scenes: 12 pedestrians and 10 static obstacles. ``TrainConfig`` cannot force the obstacle
count (its combined draw has at most 8), so the scenes are drawn by the ``combined`` generator
with a config that pins both counts and handed to ``ssw/Train-v0`` through
``reset(options={"scene": ...})``; the env itself is the Train-v0 env (same class and task).

Figures printed:
- laser [us/scan]: one 1081-beam cast of the sim2d laser in such a scene;
- single env [steps/s]: env.step() only, and including resets (episodes end on collision);
  split into the backend's World.step (crowd + 2 scans + collisions) and the rest (task layer:
  action mapping, history push + calibrated gather, reward, outcome, info; plus the gymnasium
  wrappers of gym.make);
- ssw/Train-v0 with its default scene distribution, including scene generation on reset;
- SyncVectorEnv of 4 and AsyncVectorEnv of 2 [env steps/s, summed over the sub-envs],
  autoresets included (a random policy collides after ~1 s, so resets weigh in).

Actions are sampled before timing.

Run: ``python benchmarks/bench_env.py [--steps 4000]`` (single core for the single env; the
async figure needs a second core).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import ssw.envs  # noqa: F401  (registers the ids)
from ssw import scenarios

SCENE_CFG = {
    "crowd": {"n_pedestrians": 12, "p_walk_in": 0.0},
    "obstacles": {
        "n_obstacles_min": 10,
        "n_obstacles_max": 10,
        "p_walls": 0.0,
        "p_corridor": 0.0,
        "p_bound_walls": 0.0,
    },
}


def bench_scenes(n: int) -> list:
    scenes = [scenarios.generate("combined", 1000 + i, SCENE_CFG) for i in range(n)]
    for s in scenes:
        assert len(s.pedestrians) == 12 and len(s.obstacles) == 10, s.name
    return scenes


class TimedWorld:
    """Wraps a Backend and accumulates the time spent in step()."""

    def __init__(self, world):
        self.world = world
        self.step_s = 0.0
        self.steps = 0

    def step(self, cmd):
        t0 = time.perf_counter()
        st = self.world.step(cmd)
        self.step_s += time.perf_counter() - t0
        self.steps += 1
        return st

    def __getattr__(self, name):
        return getattr(self.world, name)


def bench_laser(scene, reps: int) -> float:
    from ssw.sim2d import World

    w = World()
    w.load(scene, np.random.default_rng(0))
    for _ in range(20):
        w.step(np.array([0.5, 0.3]))
    out = np.empty(w.laser_cfg.n_beams)
    c = w.crowd
    pose = w.state().pose
    args = (w.obstacles, c.positions, w._ped_heading, c.radii, w._ped_shape, c.active)
    w.laser.cast(out, pose, *args)  # compiled already; warm the cache
    t0 = time.perf_counter()
    for _ in range(reps):
        w.laser.cast(out, pose, *args)
    return (time.perf_counter() - t0) / reps * 1e6


def bench_single(scenes, steps: int) -> dict[str, float]:
    env = gym.make("ssw/Train-v0")
    timed = TimedWorld(env.unwrapped.world)
    env.unwrapped.world = timed
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    k = 0
    env.reset(seed=0, options={"scene": scenes[0]})
    env.step(actions[0])  # warm up
    timed.step_s, timed.steps = 0.0, 0
    step_s = reset_s = 0.0
    episodes = 0
    for i in range(steps):
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(actions[i])
        t1 = time.perf_counter()
        step_s += t1 - t0
        if term or trunc:
            k += 1
            episodes += 1
            env.reset(options={"scene": scenes[k % len(scenes)]})
            reset_s += time.perf_counter() - t1
    return {
        "steps_per_s": steps / step_s,
        "steps_per_s_with_resets": steps / (step_s + reset_s),
        "world_us": timed.step_s / timed.steps * 1e6,
        "task_us": (step_s - timed.step_s) / steps * 1e6,
        "episodes": episodes,
    }


def bench_train_default(steps: int) -> float:
    env = gym.make("ssw/Train-v0")
    env.action_space.seed(1)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.reset(seed=1)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def _make(scenes):
    def fn():
        env = gym.make("ssw/Train-v0")
        return _SceneCycler(env, scenes)

    return fn


class _SceneCycler(gym.Wrapper):
    """Resets from a fixed list of scenes (the 12-pedestrian / 10-obstacle ones)."""

    def __init__(self, env, scenes):
        super().__init__(env)
        self._scenes = scenes
        self._k = 0

    def reset(self, *, seed=None, options=None):
        self._k += 1
        return self.env.reset(
            seed=seed, options={"scene": self._scenes[self._k % len(self._scenes)]}
        )


def bench_vector(scenes, kind: str, n_envs: int, steps: int) -> float:
    fns = [_make(scenes) for _ in range(n_envs)]
    venv = gym.vector.SyncVectorEnv(fns) if kind == "sync" else gym.vector.AsyncVectorEnv(fns)
    try:
        venv.action_space.seed(0)
        actions = [venv.action_space.sample() for _ in range(steps + 1)]
        venv.reset(seed=0)
        venv.step(actions[-1])
        t0 = time.perf_counter()
        for a in actions[:steps]:
            venv.step(a)
        return steps * n_envs / (time.perf_counter() - t0)
    finally:
        venv.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000, help="env steps per measurement")
    ap.add_argument("--no-vector", action="store_true", help="skip the vector-env figures")
    args = ap.parse_args()
    scenes = bench_scenes(8)
    print(f"scenes: {len(scenes)} x (12 pedestrians, 10 obstacles), combined generator")
    print(f"laser: {bench_laser(scenes[0], 2000):.1f} us/scan (1081 beams)")
    r = bench_single(scenes, args.steps)
    print(
        f"single env (ssw/Train-v0, 12 peds, 10 obstacles): {r['steps_per_s']:.0f} steps/s "
        f"(step only), {r['steps_per_s_with_resets']:.0f} steps/s with {r['episodes']} resets"
    )
    print(
        f"  per step: World.step {r['world_us']:.1f} us, task layer + wrappers "
        f"{r['task_us']:.1f} us"
    )
    print(
        f"ssw/Train-v0 default scenes incl. generation: {bench_train_default(args.steps):.0f} steps/s"
    )
    if not args.no_vector:
        n = max(args.steps // 4, 200)
        print(f"SyncVectorEnv x4: {bench_vector(scenes, 'sync', 4, n):.0f} env steps/s")
        print(f"AsyncVectorEnv x2: {bench_vector(scenes, 'async', 2, n):.0f} env steps/s")


if __name__ == "__main__":
    main()
