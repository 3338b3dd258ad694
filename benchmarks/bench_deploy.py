"""Deploy latency: ms per action of ``PolicyRunner`` on one core (target <= 2 ms).

    python benchmarks/bench_deploy.py [--ticks 2000] [--scanner ust10|utm30|360]

One control tick, as the ROS node runs it: two scans arrive as ``sensor_msgs/LaserScan``-like
messages (ranges a tuple of floats, as rospy delivers them; by default a 720-beam 270 deg
UST-10-like scanner, with inf/NaN beams) and are resampled to the UTM-30LX's 1081 beams, two
odometry messages arrive, then ``step(now)``: history push (pool + calibration), goal feature,
the actor, the (v, omega) mapping and clipping. The actor is the paper's network (random
weights) run eagerly in PyTorch (``DDPGPolicy``), as TorchScript and as ONNX (onnxruntime, if installed).
Also timed apart: the resampling of one scan, the observation alone, each actor alone.
torch and onnxruntime are limited to 1 thread; numba compilation happens before timing.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

from ssw.deploy.export import ExportedPolicy, export_onnx, export_torchscript
from ssw.deploy.runner import PolicyRunner
from ssw.deploy.scan_adapter import ScanAdapter, ScanMsg
from ssw.policies.ddpg import DDPGPolicy
from ssw.rl.networks import Actor, NetConfig

SCANNERS = {  # name -> (angle_min, angle_increment, n beams)
    "ust10": (-0.75 * math.pi, 1.5 * math.pi / 719, 720),
    "utm30": (-0.75 * math.pi, 1.5 * math.pi / 1080, 1081),
    "360": (-math.pi, 2 * math.pi / 360, 360),
}


def messages(scanner: str, n_msgs: int, seed: int = 0) -> list[SimpleNamespace]:
    a0, inc, n = SCANNERS[scanner]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_msgs):
        r = rng.uniform(0.3, 12.0, n)
        r[rng.random(n) < 0.02] = np.inf
        r[rng.random(n) < 0.01] = np.nan
        out.append(
            SimpleNamespace(
                angle_min=a0,
                angle_max=a0 + (n - 1) * inc,
                angle_increment=inc,
                range_min=0.06,
                range_max=30.0,
                ranges=tuple(float(v) for v in r),
            )
        )
    return out


def per_call_ms(fn, n: int) -> str:
    """'median .. p90 .. p99 ..' [ms] of n calls of fn(i) (the tail includes preemption by
    other processes on a loaded machine)."""
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - t0)
    times.sort()
    q = [1e3 * times[int(f * (len(times) - 1))] for f in (0.9, 0.99)]
    return f"median {1e3 * statistics.median(times):.3f} ms  p90 {q[0]:.3f}  p99 {q[1]:.3f}"


def tick_bench(policy, msgs, ticks: int) -> str:
    run = PolicyRunner(policy)
    run.set_goal(5.0, 1.0)

    def tick(i: int) -> None:
        t = 0.05 * i
        run.on_scan(msgs[(2 * i) % len(msgs)], t - 0.025)
        run.on_odom((0.01 * i, 0.0, 0.001 * i), (0.5, 0.04), t - 0.025)
        run.on_scan(msgs[(2 * i + 1) % len(msgs)], t)
        run.on_odom((0.01 * i, 0.0, 0.001 * i), (0.5, 0.04), t)
        cmd = run.step(t)
        assert run.last_reason == "running", run.last_reason
        assert np.all(np.isfinite(cmd))

    for i in range(50):  # warm-up: numba, allocator, first-call paths
        tick(i)
    return per_call_ms(lambda i: tick(50 + i), ticks)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--scanner", choices=list(SCANNERS), default="ust10")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    actor = Actor(NetConfig()).eval()
    msgs = messages(args.scanner, 64)
    a0, inc, n = SCANNERS[args.scanner]
    print(f"scanner {args.scanner}: {n} beams, {math.degrees(n * inc):.0f} deg -> 1081 beams")

    adapter = ScanAdapter()
    scans = [ScanMsg.from_ros(m) for m in msgs]
    adapter(scans[0])
    res = per_call_ms(lambda i: ScanMsg.from_ros(msgs[i % 64]), args.ticks)
    print(f"  ScanMsg.from_ros (tuple -> array)                  {res}")
    res = per_call_ms(lambda i: adapter(scans[i % 64]), args.ticks)
    print(f"  resample one scan                                  {res}")

    policies = {"DDPGPolicy": DDPGPolicy(actor)}
    with tempfile.TemporaryDirectory() as tmp:
        policies["TorchScript"] = ExportedPolicy(export_torchscript(actor, Path(tmp) / "a.ts"))
        try:
            policies["ONNX Runtime"] = ExportedPolicy(export_onnx(actor, Path(tmp) / "a.onnx"))
        except Exception as e:  # onnx / onnxruntime missing
            print(f"  (ONNX skipped: {e})")
        obs = {
            "scan": np.random.default_rng(1).uniform(0.1, 10, (40, 216)).astype(np.float32),
            "goal": np.array([5.0, 0.2, 0.5, 0.1], np.float32),
        }
        for name, pol in policies.items():
            pol.act(obs)
            res = per_call_ms(lambda i, pol=pol: pol.act(obs), args.ticks)
            print(f"  actor + (v, omega) alone, {name:<24} {res}")

        class NullPolicy:
            name, privileged = "null", False

            def reset(self, info) -> None:
                pass

            def act(self, obs):
                return np.zeros(2)

        res = tick_bench(NullPolicy(), msgs, args.ticks)
        print(f"  tick without the actor (2 scans, history, goal)    {res}")
        for name, pol in policies.items():
            res = tick_bench(pol, msgs, args.ticks)
            print(f"  full tick, {name:<39} {res}  (target <= 2 ms)")


if __name__ == "__main__":
    main()
