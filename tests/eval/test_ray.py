"""A local Ray cluster gives exactly the serial results."""

from __future__ import annotations

import pytest

from ssw.eval.parallel import run_tasks
from ssw.eval.records import dumps_results
from ssw.eval.report import summary_csv, summary_rows

ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'ssw[ray]')")


def test_local_ray_cluster_equals_serial(serial_results, tasks):
    # Part of the small list keeps the test short (starting Ray alone takes ~10 s on 2 cores):
    # four clean episodes and two perturbed ones.
    pick = [0, 1, 2, 3, -2, -1]
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        res = run_tasks([tasks()[i] for i in pick], workers=2, ray_address="local")
    finally:
        ray.shutdown()
    want = [serial_results[i] for i in pick]
    assert summary_csv(summary_rows(res)) == summary_csv(summary_rows(want))
    assert dumps_results(res) == dumps_results(want)
