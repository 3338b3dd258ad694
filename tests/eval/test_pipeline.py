"""A tiny suite end to end: the report's tables and the CSV match the records exactly."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ssw.eval.pipeline import EvalConfig, build_tasks, evaluate
from ssw.eval.records import read_results
from ssw.eval.report import (
    ALL,
    HEADERS,
    MAIN_METRICS,
    MORE_METRICS,
    format_cell,
    parse_markdown_tables,
    summary_csv,
    summary_rows,
)
from ssw.eval.suites import get_suite, resize

METRIC_OF = {v: k for k, v in HEADERS.items()}


def report_tables(text: str) -> list[tuple[str, str, list[list[str]]]]:
    """(suite, scope heading, table rows) for every table, in order."""
    out = []
    suite = scope = ""
    block: list[str] = []

    def flush():
        if block:
            for t in parse_markdown_tables("\n".join(block)):
                out.append((suite, scope, t))
            block.clear()

    for line in text.splitlines():
        if line.startswith("## Suite `"):
            flush()
            suite = line.split("`")[1]
        elif line.startswith("### "):
            flush()
            scope = line[4:]
        elif line.startswith("|"):
            block.append(line)
        else:
            flush()
    flush()
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "run"
    cfg = EvalConfig(
        suites=("mapless", "crowd"),
        methods=("straight", "greedy"),
        episodes=1,
        workers=1,
    )
    return evaluate(cfg, out, progress=False, command="ssw eval (test)")


def test_run_directory_has_every_output_and_no_temp_files(run):
    out = run.out_dir
    for name in ("config.json", "records.jsonl", "summary.csv", "report.md"):
        assert (out / name).is_file()
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert "crowd_bars.png" in figs and "mapless_bars.png" in figs
    assert "traj_crowd_straight.png" in figs and "traj_mapless_greedy.png" in figs
    assert not [p for p in out.rglob(".*")]  # atomic writes left no temp files
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["methods_run"] == ["straight", "greedy"]
    assert cfg["config"]["episodes"] == 1


def test_records_hold_every_episode_in_task_order(run):
    recs = read_results(run.out_dir / "records.jsonl")
    suites = [resize(get_suite(s), 1) for s in ("mapless", "crowd")]
    tasks, _ = build_tasks(suites, ["straight", "greedy"], EvalConfig(episodes=1))
    assert [r.key for r in recs] == [t.key for t in tasks]
    assert len(recs) == 2 * (1 + 12)
    assert recs[0].to_dict() == run.results[0].to_dict()


def test_summary_csv_and_report_tables_match_the_records(run):
    recs = read_results(run.out_dir / "records.jsonl")
    rows = summary_rows(recs)
    assert (run.out_dir / "summary.csv").read_text() == summary_csv(rows)
    by = {(r.suite, r.group, r.method): r for r in rows}
    seen = set()
    tables = report_tables((run.out_dir / "report.md").read_text())
    assert len(tables) == 2 + 4  # mapless: main + further; crowd: + per group (main, further)
    for suite, scope, table in tables:
        head, body = table[0], table[1:]
        metrics = [METRIC_OF[h] for h in head if h in METRIC_OF]
        assert metrics in (list(MAIN_METRICS), list(MORE_METRICS))
        for cells in body:
            row = dict(zip(head, cells, strict=True))
            if "Group" in row:
                group = row["Group"]
            else:
                group = ALL if "all groups" in scope else scope.split(", ")[1].split(" (")[0]
            ref = by[(suite, group, row["Method"])]
            assert int(row["N"]) == ref.n_episodes
            for m in metrics:
                assert row[HEADERS[m]] == format_cell(m, ref.estimates[m]), (suite, group, m)
            seen.add((suite, group, row["Method"]))
    assert seen == set(by)  # every summary row is in the report


def test_report_numbers_are_the_records_numbers(run):
    # An independent check of two cells: success counts straight from the records.
    recs = [r for r in read_results(run.out_dir / "records.jsonl") if r.suite == "crowd"]
    for method in ("straight", "greedy"):
        k = sum(r.metrics.success for r in recs if r.method == method)
        row = next(r for r in run.rows if (r.suite, r.group, r.method) == ("crowd", ALL, method))
        assert row.estimates["success_rate"].value == pytest.approx(k / 12)
        assert format_cell("success_rate", row.estimates["success_rate"]).startswith(
            f"{100 * k / 12:.0f} %"
        )


def test_missing_shipped_checkpoint_is_skipped_with_a_warning(tmp_path, monkeypatch):
    import ssw.policies

    monkeypatch.setattr(ssw.policies, "shipped_checkpoint", lambda n: Path(tmp_path / "none.pt"))
    cfg = EvalConfig(suites=("mapless",), methods=("ego", "straight"), episodes=1, figures=False)
    run = evaluate(cfg, tmp_path / "run", progress=False)
    assert run.methods == ["straight"]
    assert "ego" in run.skipped
    report = (tmp_path / "run" / "report.md").read_text()
    assert "skipped method ego" in report
    assert {r.method for r in run.results} == {"straight"}


def test_cadrl_is_left_out_of_non_crowd_suites_with_a_note():
    suites = [resize(get_suite("mapless"), 1), resize(get_suite("crowd"), 1)]
    tasks, notes = build_tasks(suites, ["cadrl", "straight"], EvalConfig())
    assert {t.method for t in tasks if t.spec.suite == "mapless"} == {"straight"}
    assert {t.method for t in tasks if t.spec.suite == "crowd"} == {"cadrl", "straight"}
    assert notes == ["cadrl is not run on suite mapless (crowd suites only, as in the paper)"]


def test_several_perturbations_run_on_the_same_scenes_side_by_side(tmp_path):
    from ssw.eval.conditions import parse_conditions

    conds = parse_conditions("none;actuation_delay;ped_speed=2")
    cfg = EvalConfig(
        suites=("mapless",), methods=("straight", "greedy"), episodes=2, perturbations=conds
    )
    run = evaluate(cfg, tmp_path / "run", progress=False)
    recs = read_results(tmp_path / "run" / "records.jsonl")
    tasks, _ = build_tasks([resize(get_suite("mapless"), 2)], ["straight", "greedy"], cfg)
    assert [r.key for r in recs] == [t.key for t in tasks] and len(recs) == 2 * 2 * 3
    assert {r.seed for r in recs if r.perturbation == "ped_speed=2"} == {r.seed for r in recs}
    # trajectories only for the reference perturbation (the first)
    assert {r.perturbation for r in recs if r.trajectory is not None} == {"none"}
    # a 2-step command delay costs exactly 2 steps on a map without pedestrians, and
    # ped_speed is a no-op there: the same episodes as unperturbed
    by = {(r.method, r.index, r.perturbation): r.metrics for r in recs}
    for m in ("straight", "greedy"):
        for i in range(2):
            assert by[(m, i, "ped_speed=2")] == by[(m, i, "none")]
            assert by[(m, i, "actuation_delay")].steps == by[(m, i, "none")].steps + 2
    text = (tmp_path / "run" / "report.md").read_text()
    tables = [t for s, scope, t in report_tables(text) if scope.startswith("Robustness")]
    assert len(tables) == 1
    rows = {(r.method, r.perturbation): r for r in run.rows}
    head, body = tables[0][0], tables[0][1:]
    assert [(c[0], c[1]) for c in body] == [
        (m, p) for m in ("straight", "greedy") for p in ("none", "actuation_delay", "ped_speed=2")
    ]
    for cells in body:
        ref = rows[(cells[0], cells[1])]
        for h, c in zip(head[3:], cells[3:], strict=True):
            assert c == format_cell(METRIC_OF[h], ref.estimates[METRIC_OF[h]])
    assert (tmp_path / "run" / "figures" / "mapless_robustness.png").is_file()
    saved = json.loads((tmp_path / "run" / "config.json").read_text())["config"]
    assert [c["name"] for c in saved["perturbations"]] == ["none", "actuation_delay", "ped_speed=2"]
