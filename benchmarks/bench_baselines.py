"""Per-step cost of the baselines' ``act`` (the eval harness runs hundreds of episodes).

    python benchmarks/bench_baselines.py

Prints milliseconds per call for greedy, DWA and straight on a worst-case scan (every beam
hits at 1.5 m) and on real scans of a mapless scene, and for CADRL with 4 and 12 pedestrians.
"""

from __future__ import annotations

import sys
import time

import numpy as np


def per_call_ms(fn, n: int = 200) -> float:
    fn()  # warm-up (numba compilation, caches)
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n * 1e3


def main() -> int:
    import gymnasium as gym

    import ssw.envs  # noqa: F401
    from ssw.policies.cadrl import CADRLPolicy, ValueNetwork
    from ssw.policies.dwa import DWAPolicy
    from ssw.policies.greedy import GreedyPolicy
    from ssw.policies.straight import StraightPolicy

    env = gym.make("ssw/Mapless-v0", action_mode="vw")
    obs, info = env.reset(seed=3)
    mapless = {"raw_scan": info["raw_scan"], "goal": np.array([5.0, 0.3, 0.8, 0.1])}
    dense = {"raw_scan": np.full(1081, 1.5, np.float32), "goal": mapless["goal"]}
    for pol in (GreedyPolicy(), DWAPolicy(), StraightPolicy()):
        for label, o in (("dense scan", dense), ("mapless scan", mapless)):
            print(f"{pol.name:9s} {label:13s} {per_call_ms(lambda p=pol, o=o: p.act(o)):7.3f} ms")
    cadrl = CADRLPolicy(net=ValueNetwork())
    for n in (4, 12):
        env = gym.make("ssw/Crowd-v0", action_mode="vw", generator_cfg={"n_pedestrians": n})
        env.reset(seed=0)
        base = env.unwrapped
        cadrl.reset({"scene": base.scene, "dt": base.scene.dt})
        o = {"state": base.state, "goal": None}
        print(f"cadrl     {n:2d} pedestrians {per_call_ms(lambda o=o: cadrl.act(o)):7.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
