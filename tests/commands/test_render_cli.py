"""``ssw render``: a scene file run and drawn, a stored eval episode replayed and drawn, and
one-line errors for bad selections."""

from __future__ import annotations

import argparse
import contextlib
import io
import re

import numpy as np
import pytest
from PIL import Image

from ssw.cli import main
from ssw.commands.render import select_result
from ssw.eval.records import EpisodeResult, read_results
from ssw.metrics import EpisodeMetrics
from ssw.scene import PedestrianSpec, RobotSpec, Scene

#: 2 m to the goal past one pedestrian walking across, far to the side.
TINY = Scene(
    robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=(2.0, 0.0)),
    pedestrians=(PedestrianSpec(start=(1.0, 2.5), waypoints=((1.0, 1.5),), pref_speed=0.5),),
    bounds=(-1.0, -3.0, 3.0, 3.0),
    time_limit_s=5.0,
    seed=7,
    name="tiny",
)


def run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "tiny.json"
    TINY.save(path)
    return path


@pytest.fixture(scope="module")
def direct():
    """The episode of straight on TINY, run through the eval runner directly."""
    from ssw.eval.runner import make_env, run_episode
    from ssw.metrics import episode_metrics
    from ssw.policies.straight import StraightPolicy

    env = make_env("empty")
    try:
        return episode_metrics(run_episode(env, StraightPolicy(), TINY, "straight"))
    finally:
        env.close()


def test_scene_to_gif_has_a_frame_per_two_steps(scene_file, direct, tmp_path):
    out = tmp_path / "out.gif"
    rc, text, err = run_cli(
        "render", "--scene", str(scene_file), "--policy", "straight", "-o", str(out)
    )
    assert rc == 0, err
    assert direct.outcome == "reached"
    assert text.strip() == (
        f"tiny: straight (2d): reached after {direct.duration_s:.2f} s ({direct.steps} steps), "
        f"ego score {direct.ego_score:.1f}, social score {direct.social_score:.1f} -> {out}"
    )
    with Image.open(out) as im:
        # pedestrians every 2 states (and the last): one frame each
        n_states = direct.steps + 1
        assert im.n_frames == len(range(0, n_states, 2)) + (1 if (n_states - 1) % 2 else 0)
        assert im.size[0] > 100 and im.size[1] > 100


def test_scene_to_png_is_reproducible_and_perturbable(scene_file, tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    for p in (a, b):
        rc, _, err = run_cli(
            "render", "--scene", str(scene_file), "--policy", "greedy", "-o", str(p)
        )
        assert rc == 0, err
    assert a.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert a.read_bytes() == b.read_bytes()  # the same episode, the same pixels
    # under a 2-step actuation delay the robot arrives exactly 2 steps later
    rc, text, _ = run_cli("render", "--scene", str(scene_file), "--policy", "greedy", "-o", str(a))
    rc2, late, _ = run_cli(
        "render",
        "--scene",
        str(scene_file),
        "--policy",
        "greedy",
        "--perturb",
        "actuation_delay",
        "-o",
        str(a),
    )
    steps = [int(re.search(r"\((\d+) steps\)", t).group(1)) for t in (text, late)]
    assert rc == rc2 == 0 and steps[1] == steps[0] + 2
    assert "under actuation_delay" in late


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "run"
    argv = ["eval", "--suite", "mapless", "--methods", "straight,greedy", "--episodes", "1"]
    argv += ["--workers", "1", "--out", str(out), "--no-progress", "--no-figures"]
    argv += ["--perturb", "none;actuation_delay"]
    rc, _, err = run_cli(*argv)
    assert rc == 0, err
    return out


def test_a_stored_episode_replays_to_its_record(run_dir):
    recs = read_results(run_dir / "records.jsonl")
    assert [(r.method, r.perturbation) for r in recs] == [
        ("straight", "none"),
        ("straight", "actuation_delay"),
        ("greedy", "none"),
        ("greedy", "actuation_delay"),
    ]
    rc, by_number, err = run_cli("render", str(run_dir), "--episode", "3")
    assert rc == 0 and err == ""  # no "replay differs" warning
    m = recs[3].metrics
    want = run_dir / "renders" / "mapless_fixed-target_0_greedy_2d_actuation_delay.png"
    assert by_number.strip() == (
        f"mapless/fixed-target #0: greedy (2d) under actuation_delay: {m.outcome} after "
        f"{m.duration_s:.2f} s ({m.steps} steps), ego score {m.ego_score:.1f}, "
        f"social score {m.social_score:.1f} -> {want}"
    )
    assert want.is_file()
    args = ["--method", "greedy", "--suite", "mapless", "--index", "0"]
    rc, by_name, _ = run_cli("render", str(run_dir), *args, "--perturbation", "actuation_delay")
    assert rc == 0 and by_name == by_number
    rc, _, err = run_cli("render", str(run_dir), *args, "-o", str(run_dir / "g.gif"))
    assert rc == 1 and "2 episodes match; add --perturbation (one of none, actuation_delay)" in err


def fake(method: str, group: str, index: int, backend: str = "2d") -> EpisodeResult:
    m = EpisodeMetrics("reached", 10, 0.05, 0.5, 0, 0, 0.5, None, 0, 0, 0)
    return EpisodeResult("crowd", group, index, 1, "crowd", method, backend, m, np.zeros((1, 2)))


def ns(**kw) -> argparse.Namespace:
    base = dict(episode=None, method=None, suite=None, group=None, index=None, backend=None)
    return argparse.Namespace(**{**base, "perturbation": None, **kw})


def test_selection_names_what_is_missing():
    rs = [
        fake(m, g, i, b)
        for g in ("crossing-4", "ahead-8")
        for i in range(2)
        for m in ("greedy", "dwa")
        for b in ("2d", "bullet")
    ]
    pick = select_result(
        rs, ns(method="dwa", suite="crowd", group="ahead-8", index=1, backend="bullet")
    )
    assert (pick.method, pick.group, pick.index, pick.backend) == ("dwa", "ahead-8", 1, "bullet")
    assert select_result(rs, ns(episode=5)) is rs[5]
    cases = [
        (
            ns(method="dwa", suite="crowd", index=1),
            "4 episodes match; add --group (one of crossing-4, ahead-8)",
        ),
        (
            ns(method="dwa", suite="crowd", group="ahead-8", index=1),
            "add --backend (one of 2d, bullet)",
        ),
        (
            ns(method="cadrl", suite="crowd", index=0),
            "no episode with method 'cadrl'; the run has: dwa, greedy",
        ),
        (ns(method="dwa", suite="crowd"), "--episode K, or --method M --suite S --index I"),
        (ns(episode=16), "--episode 16: the run has records 0..15"),
        (ns(episode=1, method="dwa"), "drop --method"),
    ]
    for args, needle in cases:
        with pytest.raises(ValueError, match=re.escape(needle)):
            select_result(rs, args)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["render"], "give RUN_DIR"),
        (["render", "--scene", "{scene}"], "--scene needs --policy"),
        (["render", "--scene", "{scene}", "--policy", "teleport"], "unknown policy 'teleport'"),
        (["render", "--scene", "{scene}", "--policy", "straight", "-o", "x.jpg"], "use .png"),
        (
            ["render", "--scene", "{scene}", "--policy", "straight", "--index", "2"],
            "--index choose",
        ),
        (["render", "--scene", "nope.json", "--policy", "straight"], "nope.json: no such file"),
        (["render", "{tmp}", "--episode", "0"], "records.jsonl: no such file"),
    ],
)
def test_bad_input_fails_in_one_line(argv, needle, scene_file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = [a.format(scene=scene_file, tmp=tmp_path) for a in argv]
    rc, _, err = run_cli(*argv)
    assert rc == 1 and len(err.strip().splitlines()) == 1 and needle in err, err
