"""Spread episode tasks over this process, local worker processes, or a Ray cluster.

Whatever the engine, the results come back in the order of the task list (never the order of
completion), and every episode is a pure function of its task (``ssw.eval.runner``), so
serial, ``workers=K`` and Ray runs give identical results. Workers pin torch to one thread, as
the serial path does while it runs.

Ray (optional extra ``ssw[ray]``): ``ray_address="local"`` starts a local cluster of
``workers`` CPUs; any other address (``"auto"``, ``"ray://host:10001"``) joins a running
cluster, whose nodes must have ``ssw`` installed (e.g. ``pip install -e .[ray]`` on each).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from ssw.eval.records import EpisodeResult
from ssw.eval.runner import EpisodeTask, close_cached, pin_threads, run_task

log = logging.getLogger(__name__)

#: Progress callback: called with the number of tasks just finished.
Progress = Callable[[int], None]


def _worker_init() -> None:
    # Before any policy loads torch: keep every process on one intra-op thread.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass


def _run_batch(tasks: Sequence[EpisodeTask]) -> list[EpisodeResult]:
    _worker_init()
    return [run_task(t) for t in tasks]


def _batches(tasks: Sequence[EpisodeTask], size: int) -> list[list[EpisodeTask]]:
    return [list(tasks[i : i + size]) for i in range(0, len(tasks), size)]


def run_serial(
    tasks: Sequence[EpisodeTask], progress: Progress | None = None
) -> list[EpisodeResult]:
    out = []
    prev = pin_threads()
    try:
        for t in tasks:
            out.append(run_task(t))
            if progress:
                progress(1)
    finally:
        if prev is not None:
            import torch

            torch.set_num_threads(prev)
    return out


def run_local(
    tasks: Sequence[EpisodeTask],
    workers: int,
    progress: Progress | None = None,
    start_method: str = "spawn",
    batch_size: int = 1,
) -> list[EpisodeResult]:
    """``workers`` processes (spawned by default: safe with torch and numba threads)."""
    by_key: dict[tuple, EpisodeResult] = {}
    ctx = mp.get_context(start_method)
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init) as pool:
        pending = {pool.submit(_run_batch, b) for b in _batches(tasks, batch_size)}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    rs = f.result()  # re-raises a worker's error with the task label
                    for r in rs:
                        by_key[r.key] = r
                    if progress:
                        progress(len(rs))
        except BaseException:
            for f in pending:
                f.cancel()
            raise
    return [by_key[t.key] for t in tasks]


def run_ray(
    tasks: Sequence[EpisodeTask],
    address: str,
    workers: int = 2,
    progress: Progress | None = None,
    batch_size: int = 4,
) -> list[EpisodeResult]:
    """Spread ``tasks`` over a Ray cluster (see module doc for ``address``)."""
    try:
        import ray
    except ImportError:
        raise RuntimeError(
            "--ray needs Ray: pip install 'ssw[ray]' (or pip install 'ray[default]')"
        ) from None
    started = False
    if not ray.is_initialized():
        if address == "local":
            ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(_run_batch)
        refs = [remote.remote(b) for b in _batches(tasks, batch_size)]
        by_key: dict[tuple, EpisodeResult] = {}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            rs = ray.get(done[0])
            for r in rs:
                by_key[r.key] = r
            if progress:
                progress(len(rs))
    finally:
        if started:
            ray.shutdown()
    return [by_key[t.key] for t in tasks]


def run_tasks(
    tasks: Sequence[EpisodeTask],
    workers: int = 1,
    ray_address: str | None = None,
    progress: Progress | None = None,
) -> list[EpisodeResult]:
    """Run every task; results in task order. workers <= 1 and no Ray: in this process."""
    tasks = list(tasks)
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise ValueError("duplicate episode tasks (same suite, group, index, method, backend)")
    if ray_address:
        return run_ray(tasks, ray_address, workers, progress)
    if workers <= 1 or len(tasks) <= 1:
        try:
            return run_serial(tasks, progress)
        finally:
            close_cached()
    return run_local(tasks, min(workers, len(tasks)), progress)
