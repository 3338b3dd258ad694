"""``ssw scene generate / validate / show`` through ``ssw.cli.main`` (and one subprocess)."""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import ssw.scenarios as scenarios
from ssw.cli import main
from ssw.geometry.shapes import is_convex_ccw
from ssw.scene import Box, Circle, PedestrianSpec, Polygon, RobotSpec, Scene, Wall


def run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


# --------------------------------------------------------------------------- generate


def test_generate_to_file_and_stdout_match_the_library(tmp_path):
    f = tmp_path / "s.json"
    rc, out, err = run_cli("scene", "generate", "crowd", "--seed", "3", "-o", str(f))
    assert (rc, err) == (0, "")
    assert out == f"wrote {f}: {Scene.load(f).name} (seed 3)\n"
    assert Scene.load(f) == scenarios.generate("crowd", 3)
    rc, out, _ = run_cli("scene", "generate", "crowd", "--seed", "3")
    assert rc == 0 and out == f.read_text()


def test_generate_split_index_and_overrides(tmp_path):
    rc, out, _ = run_cli(
        "scene", "generate", "crowd", "--split", "val", "--index", "2",
        "--set", "scenario=crossing", "--set", "n_pedestrians=4",
    )  # fmt: skip
    assert rc == 0
    s = Scene.from_json(out)
    assert s.seed == 1_000_000_002 and len(s.pedestrians) == 4
    assert s == scenarios.generate(
        "crowd", 1_000_000_002, {"scenario": "crossing", "n_pedestrians": 4}
    )
    # nested keys, on top of a TOML config file
    cfg = tmp_path / "c.toml"
    cfg.write_text("[crowd]\nn_pedestrians = 5\nscenario = 'ahead'\n")
    rc, out, _ = run_cli(
        "scene", "generate", "combined", "--seed", "1", "--config", str(cfg),
        "--set", "crowd.n_pedestrians=2", "--set", "obstacles.n_obstacles_max=3",
    )  # fmt: skip
    assert rc == 0
    s = Scene.from_json(out)
    assert len(s.pedestrians) == 2 and s.name.startswith("combined-ahead-2-")
    want = {"crowd": {"n_pedestrians": 2, "scenario": "ahead"}, "obstacles": {"n_obstacles_max": 3}}
    assert s == scenarios.generate("combined", 1, want)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["maze", "--seed", "1"], "unknown scenario 'maze'; valid: empty, mapless"),
        (["crowd", "--seed", "1", "--split", "val", "--index", "0"], "either --seed or --split"),
        (["crowd", "--split", "val"], "--split and --index go together"),
        (["crowd", "--seed", "-3"], "--seed must be >= 0, got -3"),
        (["crowd", "--set", "n_pedestrians"], "--set 'n_pedestrians': expected KEY=VALUE"),
        (["crowd", "--set", "bogus=1"], "--set: bogus: unknown key"),
        (["crowd", "--set", "n_pedestrians=1.5"], "--set: n_pedestrians: must be an integer"),
        (["crowd", "--set", "scenario=up"], "--set: scenario: must be one of 'crossing'"),
        (["crowd", "--split", "dev", "--index", "1"], None),  # argparse's own choice error
        (["crowd", "--config", "/nonexistent/c.toml"], "/nonexistent/c.toml: no such file"),
    ],
)
def test_generate_bad_arguments_give_one_line(argv, message):
    if message is None:
        with pytest.raises(SystemExit) as e, contextlib.redirect_stderr(io.StringIO()):
            main(["scene", "generate", *argv])
        assert e.value.code == 2
        return
    rc, out, err = run_cli("scene", "generate", *argv)
    assert rc == 1 and out == ""
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


# --------------------------------------------------------------------------- show / validate


def test_show_prints_the_summary(tmp_path):
    f = tmp_path / "m.json"
    s = scenarios.generate("combined", 2)
    s.save(f)
    rc, out, _ = run_cli("scene", "show", str(f))
    assert rc == 0
    lines = out.splitlines()
    assert lines[0].startswith(f"scene: {s.name}  generator=combined  seed=2")
    dist = math.dist(s.robot.start[:2], s.robot.goal)
    assert f"distance {dist:.3f} m" in lines[2]
    assert lines[3] == "time: dt 0.05 s  limit 25 s  (500 steps)"
    assert lines[4].startswith(f"obstacles: {len(s.obstacles)}  (")
    walk_ins = sum(p.enter_time_s > 0 for p in s.pedestrians)
    assert lines[5].startswith(f"pedestrians: 8  walk-ins {walk_ins}  stop-and-go ")


def test_validate_good_and_bad_files(tmp_path):
    good = tmp_path / "good.json"
    scenarios.generate("mapless", 0).save(good)
    bad = tmp_path / "bad.json"
    d = json.loads(good.read_text())
    d["obstacles"][0]["height"] = -1.0
    bad.write_text(json.dumps(d))
    rc, out, err = run_cli("scene", "validate", str(good))
    assert rc == 0 and out.startswith(f"{good}: ok (mapless, ") and err == ""
    rc, out, err = run_cli("scene", "validate", str(good), str(bad))
    assert rc == 1 and out.startswith(f"{good}: ok")
    assert err == f"error: {bad}: obstacles[0].height: must be > 0, got -1\n"


def test_validate_from_a_subprocess(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"version": 1, "robot": {"start": [0, 0, 0], "goal": [NaN, 0]}}')
    p = subprocess.run(
        [sys.executable, "-m", "ssw.cli", "scene", "validate", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 1 and p.stdout == ""
    assert p.stderr == f"error: {bad}: robot.goal[0]: must be finite, got nan\n"


# --------------------------------------------------------------------------- hypothesis


def base_scene() -> dict[str, Any]:
    """A valid scene with every obstacle type and pedestrian field."""
    return Scene(
        robot=RobotSpec(start=(0.0, 0.0, 0.5), goal=(4.0, 0.0)),
        obstacles=(
            Circle(center=(2.0, 2.0), radius=0.5),
            Box(center=(-2.0, 2.0), size=(1.0, 0.6), yaw=0.3),
            Polygon(vertices=((2.0, -3.0), (3.0, -3.0), (2.5, -2.0))),
            Wall(start=(-4.0, -4.0), end=(4.0, -4.0), thickness=0.2),
        ),
        pedestrians=(
            PedestrianSpec(
                start=(1.0, 1.0),
                waypoints=((3.0, 1.0), (1.0, -1.0)),
                radius=0.3,
                pref_speed=1.0,
                shape="ellipse",
                loop=True,
                enter_time_s=1.0,
                pauses=((2.0, 1.0),),
            ),
        ),
        bounds=(-5.0, -5.0, 5.0, 5.0),
        seed=9,
        generator="test",
        name="base",
    ).to_dict()


BASE = base_scene()


def _objects(d: Any, path: tuple = ()) -> list[tuple]:
    """Paths of every JSON object (dict) in d."""
    out = []
    if isinstance(d, dict):
        out.append(path)
        for k, v in d.items():
            out += _objects(v, (*path, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += _objects(v, (*path, i))
    return out


def _leaves(d: Any, path: tuple = ()) -> list[tuple[tuple, Any]]:
    if isinstance(d, dict):
        return [x for k, v in d.items() for x in _leaves(v, (*path, k))]
    if isinstance(d, list) and d and isinstance(d[0], list | dict):
        return [x for i, v in enumerate(d) for x in _leaves(v, (*path, i))]
    if isinstance(d, list):  # a vector of numbers: its items are leaves, the list is one too
        return [(path, d)] + [x for i, v in enumerate(d) for x in _leaves(v, (*path, i))]
    return [(path, d)]


def _containers(d: Any, path: tuple = ()) -> list[tuple[tuple, Any]]:
    """(path, value) of every list and object below the root."""
    out = [(path, d)] if path and isinstance(d, list | dict) else []
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else ()
    for k, v in items:
        out += _containers(v, (*path, k))
    return out


OBJECTS = _objects(BASE)
LEAVES = _leaves(BASE) + [pv for pv in _containers(BASE) if pv not in _leaves(BASE)]
# keys whose absence is fine (they have defaults): dropping them is not a malformation
OPTIONAL = {
    "obstacles", "pedestrians", "bounds", "dt", "time_limit_s", "goal_tolerance_m", "seed",
    "generator", "name", "height", "yaw", "thickness", "radius", "pref_speed", "shape", "loop",
    "enter_time_s", "pauses",
}  # fmt: skip


def _get(d: Any, path: tuple) -> Any:
    for k in path:
        d = d[k]
    return d


REQUIRED = [(p, k) for p in OBJECTS for k in _get(BASE, p) if k not in OPTIONAL]


def _put(d: dict, path: tuple, value: Any) -> dict:
    d = copy.deepcopy(d)
    _get(d, path[:-1])[path[-1]] = value
    return d


def wrong_type_for(value: Any) -> st.SearchStrategy:
    """Values of a JSON type the field does not take."""
    junk_list = st.lists(st.text(max_size=3), max_size=3)
    junk_dict = st.dictionaries(st.text(max_size=3), st.integers(), max_size=2)
    if isinstance(value, bool):
        return st.one_of(st.integers(), st.text(max_size=5), st.none(), junk_list)
    if isinstance(value, int | float):
        return st.one_of(st.text(max_size=5), st.booleans(), st.none(), junk_list, junk_dict)
    if isinstance(value, str):
        return st.one_of(st.integers(), st.floats(allow_nan=False), st.booleans(), st.none())
    if isinstance(value, list):
        return st.one_of(st.integers(), st.text(max_size=5), st.none(), junk_dict)
    return st.one_of(st.integers(), st.text(max_size=5), st.none(), junk_list)  # an object


@st.composite
def malformed(draw) -> tuple[str, str]:
    """(JSON text, what was done) for a mutation of BASE that must be rejected."""
    kind = draw(
        st.sampled_from(
            ["drop", "add", "type", "nonfinite", "negative", "nonconvex", "inside", "truncate"]
        )
    )
    if kind == "drop":
        path, key = draw(st.sampled_from(REQUIRED))
        d = copy.deepcopy(BASE)
        del _get(d, path)[key]
    elif kind == "add":
        path = draw(st.sampled_from(OBJECTS))
        key = draw(st.text(min_size=1, max_size=8))
        assume(key not in _get(BASE, path))
        d = _put(BASE, (*path, key), draw(st.integers() | st.text(max_size=3)))
    elif kind == "type":
        path, value = draw(st.sampled_from(LEAVES))
        new = draw(wrong_type_for(value))
        d = _put(BASE, path, new)
    elif kind == "nonfinite":
        path, value = draw(
            st.sampled_from(
                [(p, v) for p, v in LEAVES if isinstance(v, float) and not isinstance(v, bool)]
            )
        )
        d = _put(BASE, path, draw(st.sampled_from([math.nan, math.inf, -math.inf])))
    elif kind == "negative":
        path = draw(
            st.sampled_from(
                [("obstacles", 0, "radius"), ("pedestrians", 0, "radius"),
                 ("obstacles", 1, "size", 0), ("obstacles", 3, "thickness"),
                 ("obstacles", 2, "height"), ("dt",), ("time_limit_s",)]
            )
        )  # fmt: skip
        hi = -1e-9 if path[-1] == "thickness" else 0.0
        d = _put(BASE, path, draw(st.floats(max_value=hi, allow_nan=False, allow_infinity=False)))
    elif kind == "nonconvex":
        pts = draw(
            st.lists(st.tuples(st.floats(-4.5, 4.5), st.floats(-4.5, 4.5)), min_size=3, max_size=7)
        )
        assume(not is_convex_ccw(pts))
        d = _put(BASE, ("obstacles", 2, "vertices"), [list(p) for p in pts])
        # keep the robot start/goal clear so that convexity is what fails
        assume(all(abs(x) > 0.01 or abs(y) > 0.01 for x, y in pts))
    elif kind == "inside":
        which = draw(st.sampled_from(["start", "goal"]))
        i = draw(st.integers(0, 3))
        centre = [[2.0, 2.0], [-2.0, 2.0], [2.5, -2.6], [0.0, -4.0]][i]
        d = _put(BASE, ("robot", which), centre + ([0.0] if which == "start" else []))
    else:
        text = json.dumps(BASE)
        cut = draw(st.integers(0, len(text) - 1))
        return text[:cut], "truncate"
    return json.dumps(d), kind


@settings(
    max_examples=int(os.environ.get("SSW_HYPOTHESIS_EXAMPLES", "300")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(case=malformed())
def test_every_malformed_scene_file_is_rejected_cleanly(case):
    text, _kind = case
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "mutant.json"
        f.write_text(text)
        rc, out, err = run_cli("scene", "validate", str(f))
    assert rc == 1, (text, out)
    assert out == ""
    assert err.count("\n") == 1 and err.startswith(f"error: {f}: "), err
    assert "Traceback" not in err


def test_base_scene_of_the_mutations_is_valid():
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "base.json"
        f.write_text(json.dumps(BASE))
        rc, out, err = run_cli("scene", "validate", str(f))
    assert rc == 0 and err == "" and out == f"{f}: ok (test, 4 obstacles, 1 pedestrians)\n"
    assert len(REQUIRED) >= 15 and len(LEAVES) >= 60
