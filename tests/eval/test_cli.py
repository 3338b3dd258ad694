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
        (["--perturb", "wind=2"], "bad perturbation"),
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


def test_list_names_every_suite_and_method(capsys):
    from ssw.policies import POLICY_NAMES

    assert main(["eval", "--list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in SUITES)
    assert all(name in out for name in POLICY_NAMES)
