"""``ssw eval`` on the command line: name errors are one line and exit 1; a tiny run works."""

from __future__ import annotations

import pytest

from ssw.cli import main
from ssw.eval.suites import SUITES


def test_unknown_suite_fails_with_the_valid_names(capsys):
    assert main(["eval", "--suite", "mapless,nope"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "unknown suite 'nope'" in err
    assert all(name in err for name in SUITES)


def test_unknown_method_fails_with_the_valid_names(capsys):
    from ssw.policies import POLICY_NAMES

    assert main(["eval", "--methods", "greedy,teleport"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "unknown method 'teleport'" in err
    assert all(name in err for name in POLICY_NAMES)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--perturb", "wind=2"], "bad perturbation key 'wind'"),
        (["--perturb", "odom_drift;odom_drift"], "'odom_drift' is given twice"),
        (["--perturb-sweep", "--perturb", "radius"], "'radius' is given twice"),
        (["--backend", "3d"], "unknown backend '3d'"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_bad_options_fail_in_one_line(capsys, tmp_path, args, needle):
    argv = ["eval", "--suite", "mapless", "--methods", "straight", "--out", str(tmp_path), *args]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err


def test_tiny_run_writes_report_and_video(capsys, tmp_path):
    out = tmp_path / "run"
    argv = ["eval", "--suite", "mapless", "--methods", "straight", "--episodes", "1"]
    argv += ["--workers", "1", "--out", str(out), "--videos", "1", "--no-progress"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "1 episodes" in text and "report.md" in text
    assert (out / "report.md").read_text().startswith("# ssw evaluation")
    vids = list((out / "videos").iterdir())
    assert [v.suffix for v in vids] == [".gif"]


def test_list_names_every_suite_method_and_perturbation_preset(capsys):
    from ssw.envs.perturb import PERTURBATIONS
    from ssw.policies import POLICY_NAMES

    assert main(["eval", "--list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in SUITES)
    assert all(name in out for name in POLICY_NAMES)
    assert all(f"   {name:<15} {cfg.label()}" in out for name, cfg in PERTURBATIONS.items())


def test_perturb_sweep_runs_every_preset_side_by_side(capsys, tmp_path):
    from ssw.envs.perturb import PERTURBATIONS
    from ssw.eval.records import read_results

    out = tmp_path / "sweep"
    argv = ["eval", "--suite", "mapless", "--methods", "straight", "--episodes", "1"]
    argv += ["--workers", "1", "--out", str(out), "--no-progress", "--no-figures"]
    assert main([*argv, "--perturb-sweep", "--perturb", "ped_speed=2"]) == 0
    names = [*PERTURBATIONS, "ped_speed=2"]
    text = capsys.readouterr().out
    assert f"{len(names)} episodes" in text
    assert [ln.split()[3] for ln in text.splitlines()[1:]] == names  # one line per perturbation
    assert [r.perturbation for r in read_results(out / "records.jsonl")] == names
    report = (out / "report.md").read_text()
    assert "--perturb-sweep --perturb ped_speed=2" in report  # the command that reproduces it
    robust = report.split("### Robustness, suite `mapless`")[1].split("\n\n")[1]
    assert [ln.split(" | ")[1] for ln in robust.splitlines()[2:]] == names
