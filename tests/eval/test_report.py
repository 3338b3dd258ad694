"""Summary rows, CSV and Markdown from hand-made results (no simulator)."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from ssw.eval.records import EpisodeResult, dumps_results, read_results, write_results
from ssw.eval.report import (
    ALL,
    ReportInfo,
    csv_columns,
    format_cell,
    markdown_report,
    summary_csv,
    summary_rows,
)
from ssw.metrics import EpisodeMetrics, Estimate


def metrics(outcome: str, steps: int = 100, ego: int = 0, social: int = 0) -> EpisodeMetrics:
    return EpisodeMetrics(
        outcome=outcome,
        steps=steps,
        dt_s=0.05,
        duration_s=steps * 0.05,
        ego_violation_steps=ego,
        social_violation_steps=social,
        path_length_m=steps * 0.05,
        min_ped_clearance_m=0.5,
        still_steps=0,
        intrusion_045_steps=0,
        intrusion_120_steps=steps // 2,
    )


def result(suite, group, i, method, backend, m) -> EpisodeResult:
    return EpisodeResult(
        suite=suite,
        group=group,
        index=i,
        seed=2_000_000_000 + i,
        generator="crowd",
        method=method,
        backend=backend,
        metrics=m,
        path=np.zeros((2, 2)),
        extra={"scenario": group.split("-")[0], "size": int(group.split("-")[1])},
    )


def hand_results() -> list[EpisodeResult]:
    out = []
    # in the runner's task order: group, index, method, backend
    for g in ("crossing-4", "ahead-8"):
        for i in range(10):
            for backend in ("2d", "bullet"):
                ok = i < (8 if g == "crossing-4" else 5)
                m = metrics("reached" if ok else "collision", 60 + i, ego=i, social=2 * i)
                out.append(result("crowd", g, i, "greedy", backend, m))
    return out


def test_rows_per_group_and_pooled_per_backend():
    rows = summary_rows(hand_results())
    keys = [(r.backend, r.group) for r in rows]
    assert keys == [
        ("2d", "crossing-4"),
        ("bullet", "crossing-4"),
        ("2d", "ahead-8"),
        ("bullet", "ahead-8"),
        ("2d", ALL),
        ("bullet", ALL),
    ]
    by = {(r.backend, r.group): r for r in rows}
    assert by[("2d", "crossing-4")].estimates["success_rate"].value == 0.8
    assert by[("2d", ALL)].estimates["success_rate"].value == pytest.approx(13 / 20)
    assert by[("2d", ALL)].n_episodes == 20
    assert (by[("2d", "ahead-8")].scenario, by[("2d", "ahead-8")].size) == ("ahead", 8)
    # ego score of episode i: (1 - i / (60 + i)) * 100
    want = np.mean([(1 - i / (60 + i)) * 100 for i in range(10)])
    assert by[("2d", "crossing-4")].estimates["ego_score"].value == pytest.approx(want)


def test_csv_has_every_metric_and_reads_back():
    rows = summary_rows(hand_results())
    text = summary_csv(rows)
    table = list(csv.DictReader(io.StringIO(text)))
    assert list(table[0]) == csv_columns()
    assert len(table) == len(rows)
    first = table[0]
    assert float(first["success_rate"]) == 0.8
    assert float(first["success_rate_lo"]) == pytest.approx(0.4901625, abs=1e-6)
    assert first["success_rate_n"] == "10"


def test_cells_are_formatted_as_documented():
    assert format_cell("success_rate", Estimate(0.8, 0.4902, 0.9433, 10)) == "80 % [49, 94]"
    assert (
        format_cell("arriving_time_s", Estimate(7.04, 6.1, 8.0, 8, std=1.6))
        == "7.0 ± 1.6 s [6.1, 8.0]"
    )
    assert format_cell("ego_score", Estimate(100.0, 100.0, 100.0, 10)) == "100.0 [100.0, 100.0]"
    assert format_cell("intrusion_045", Estimate(0.1234, 0.1, 0.15, 10)) == "12.3 % [10.0, 15.0]"
    assert format_cell("path_length_m", Estimate(4.756, 4.5, 5.0, 3)) == "4.76 m [4.50, 5.00]"
    assert format_cell("arriving_time_s", Estimate(math.nan, math.nan, math.nan, 0)) == "–"


def test_markdown_has_tables_per_backend_warnings_and_definitions():
    rows = summary_rows(hand_results())
    info = ReportInfo(command="ssw eval", warnings=["skipped method ego: no checkpoint"])
    text = markdown_report(rows, info)
    assert text.count("### Main metrics, all groups (2d backend)") == 1
    assert text.count("### Main metrics, all groups (bullet backend)") == 1
    assert "skipped method ego: no checkpoint" in text
    assert "## Definitions" in text
    assert "| greedy | 20 | 65 % [" in text


def perturbed(r: EpisodeResult, name: str, m: EpisodeMetrics) -> EpisodeResult:
    from ssw.eval.conditions import parse_condition

    return EpisodeResult(
        **{**r.__dict__, "metrics": m, "condition": parse_condition(name).to_dict()}
    )


def test_perturbations_get_their_own_rows_and_a_side_by_side_table():
    from ssw.eval.report import perturbations_of, robustness_table

    base = [r for r in hand_results() if r.backend == "2d"]
    # under "dropout" episode i collides for i >= 3 (3 of 10 succeed per group); under
    # "ped_speed=2" every episode has 5 social violation steps more
    drop = [
        perturbed(r, "dropout", metrics("reached" if r.index < 3 else "collision", 60 + r.index))
        for r in base
    ]
    fast = [
        perturbed(r, "ped_speed=2", metrics(r.metrics.outcome, 60 + r.index, social=5))
        for r in base
    ]
    rows = summary_rows(base + drop + fast)
    assert perturbations_of(rows) == ["none", "dropout", "ped_speed=2"]
    by = {(r.group, r.perturbation): r for r in rows}
    assert len(rows) == 3 * 3  # 2 groups + all, per perturbation
    assert by[(ALL, "none")].estimates["success_rate"].value == pytest.approx(13 / 20)
    assert by[(ALL, "dropout")].estimates["success_rate"].value == pytest.approx(6 / 20)
    assert by[(ALL, "dropout")].estimates["collision_rate"].value == pytest.approx(14 / 20)
    soc = np.mean([(1 - 5 / (60 + i)) * 100 for i in range(10)])
    assert by[("crossing-4", "ped_speed=2")].estimates["social_score"].value == pytest.approx(soc)
    table = list(csv.DictReader(io.StringIO(summary_csv(rows))))
    assert [t["perturbation"] for t in table] == [r.perturbation for r in rows]
    # the side-by-side table: one line per (method, perturbation), cells from the same rows
    pooled = [r for r in rows if r.group == ALL]
    lines = robustness_table(pooled, ["none", "dropout", "ped_speed=2"]).splitlines()[2:]
    assert [ln.split(" | ")[1] for ln in lines] == ["none", "dropout", "ped_speed=2"]
    cell = format_cell("success_rate", by[(ALL, "dropout")].estimates["success_rate"])
    assert lines[1].startswith(f"| greedy | dropout | 20 | {cell} |")
    text = markdown_report(
        rows, ReportInfo(perturbations={"dropout": "dropout (dropout_prob=0.05)"})
    )
    assert text.count("### Robustness, suite `crowd`, all groups (2d backend)") == 1
    assert "- `dropout`: dropout (dropout_prob=0.05)" in text
    # the per-suite tables are the reference perturbation's (the first)
    assert "### Main metrics, all groups (2d backend, perturbation none)" in text
    suite_part = text.split("## Suite")[1]
    assert "| greedy | 20 | 65 % [" in suite_part and "30 %" not in suite_part


def test_records_round_trip_exactly(tmp_path):
    rs = hand_results()
    write_results(tmp_path / "r.jsonl", rs)
    back = read_results(tmp_path / "r.jsonl")
    assert dumps_results(back) == dumps_results(rs)
    assert [r.metrics for r in back] == [r.metrics for r in rs]
    (tmp_path / "bad.jsonl").write_text('{"suite": "x"}\n')
    with pytest.raises(ValueError, match="bad.jsonl:1"):
        read_results(tmp_path / "bad.jsonl")
    # the conditions of perturbed episodes come back, and the old format is refused
    p = [perturbed(r, "real", r.metrics) for r in rs[:2]]
    write_results(tmp_path / "p.jsonl", p)
    back = read_results(tmp_path / "p.jsonl")
    assert [r.condition for r in back] == [r.condition for r in p]
    assert [r.key for r in back] == [(*r.key[:5], "real") for r in rs[:2]]
    old = dumps_results(rs[:1]).replace('"condition":null', '"perturb":{"scan_noise":0.05}')
    (tmp_path / "old.jsonl").write_text(old)
    with pytest.raises(ValueError, match="old.jsonl:1: .*old 'perturb' format"):
        read_results(tmp_path / "old.jsonl")
