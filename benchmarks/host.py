"""What host a benchmark ran on, so figures from different machines can be compared.

The project's VMs differ by 2x in single-core speed between sessions (the same code gave a
bullet real-time factor of ~18x on one and ~8x on another), so the benchmarks print this line
next to their figures: the CPU model, and the time of a fixed pure-Python loop (the reference
loop) on this process's core; a target measured on a slower host says so.
"""

from __future__ import annotations

import os
import platform
import time


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (else the platform's processor string)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def reference_loop_ms(repeats: int = 5) -> float:
    """Best wall time of ``sum(range(10**6))`` [ms] (the same loop as ``python -m timeit``)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        sum(range(10**6))
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def host_line() -> str:
    """One line: CPU model, cores, the reference loop's time, the load average."""
    return (
        f"host: {cpu_model()}, {os.cpu_count()} cores; reference loop sum(range(10**6)) "
        f"{reference_loop_ms():.1f} ms (lower is faster); load average {os.getloadavg()[0]:.1f}"
    )


if __name__ == "__main__":
    print(host_line())
