"""Local workers give exactly the serial results, whatever the order of the tasks."""

from __future__ import annotations

from ssw.eval.parallel import run_tasks
from ssw.eval.records import dumps_results
from ssw.eval.report import summary_csv, summary_rows


def test_two_workers_equal_serial_and_order_does_not_matter(serial_results, tasks):
    tasks = tasks()
    par = run_tasks(list(reversed(tasks)), workers=2)
    assert [r.key for r in par] == [t.key for t in reversed(tasks)]
    par = list(reversed(par))
    assert dumps_results(par) == dumps_results(serial_results)
    assert summary_csv(summary_rows(par)) == summary_csv(summary_rows(serial_results))
    # the suite is not trivial: both outcomes and some social violations occur
    outcomes = {r.metrics.outcome for r in serial_results}
    assert len(outcomes) >= 2
    assert any(r.metrics.social_violation_steps > 0 for r in serial_results)
    # the perturbed episodes are recorded as such and differ from their clean twins
    pert = [r for r in serial_results if r.perturbation != "none"]
    assert [r.perturbation for r in pert] == ["real", "train_dr,ped_speed=1.2"] * 2
    clean = {r.key[:5]: r for r in serial_results if r.perturbation == "none"}
    assert all(r.metrics != clean[r.key[:5]].metrics for r in pert)


def test_duplicate_tasks_are_rejected(tasks):
    import pytest

    t = tasks()[0]
    with pytest.raises(ValueError, match="duplicate"):
        run_tasks([t, t])
