"""ssw.scene: exact JSON round trip, strict loading with one-line messages, validation."""

from __future__ import annotations

import copy
import json
import math
import os

import numpy as np
import pytest

from ssw.scene import (
    PED_SHAPES,
    SCENE_VERSION,
    Box,
    Circle,
    PedestrianSpec,
    Polygon,
    RobotSpec,
    Scene,
    SceneError,
    Wall,
    atomic_write_text,
    load_scene,
    validate_scene,
)


def full_scene() -> Scene:
    """Every obstacle type and every pedestrian field set away from its default."""
    return Scene(
        robot=RobotSpec(start=(0.1, -0.2, 0.3), goal=(4.5, 1.0 / 3.0)),
        obstacles=(
            Circle(center=(2.0, 2.0), radius=0.4, height=1.25),
            Box(center=(-2.0, 1.0), size=(1.0, 0.5), yaw=0.7, height=0.8),
            Polygon(vertices=((3.0, -3.0), (4.0, -3.0), (3.5, -2.0)), height=2.0),
            Wall(start=(-4.0, -4.0), end=(4.0, -4.0), thickness=0.2, height=1.5),
            Wall(start=(-4.0, 4.0), end=(4.0, 4.0), thickness=0.0),
        ),
        pedestrians=(
            PedestrianSpec(
                start=(1.0, -1.0),
                waypoints=((2.0, -1.0), (2.0, 1.0)),
                radius=0.25,
                pref_speed=1.2,
                shape="legs",
                height=1.8,
                loop=True,
                enter_time_s=2.5,
                pauses=((1.0, 0.5), (6.0, 2.0)),
            ),
            PedestrianSpec(start=(-1.0, 0.5), waypoints=((-3.0, 0.5),)),
        ),
        bounds=(-5.0, -5.0, 6.0, 5.0),
        dt=0.04,
        time_limit_s=30.0,
        goal_tolerance_m=0.25,
        seed=1234567,
        generator="test",
        name="full",
    )


# --------------------------------------------------------------------------- round trip


def test_json_round_trip_is_exact_for_every_type_and_field():
    scene = full_scene()
    text = scene.to_json()
    back = Scene.from_json(text)
    assert back == scene
    assert back.to_json() == text
    assert hash(back) == hash(scene)
    # 1/3 survives bit-exactly (repr floats)
    assert back.robot.goal[1] == 1.0 / 3.0
    d = json.loads(text)
    assert [o["type"] for o in d["obstacles"]] == ["circle", "box", "polygon", "wall", "wall"]
    assert set(d["pedestrians"][0]) == {
        "start",
        "waypoints",
        "radius",
        "pref_speed",
        "shape",
        "height",
        "loop",
        "enter_time_s",
        "pauses",
    }
    assert d["version"] == SCENE_VERSION


def test_save_load_round_trip_and_atomic_write(tmp_path):
    scene = full_scene()
    path = tmp_path / "sub" / "scene.json"
    scene.save(path)
    assert load_scene(path) == scene
    assert Scene.load(path).to_json() + "\n" == path.read_text()
    scene.replace(name="second").save(path)  # overwrite in place
    assert Scene.load(path).name == "second"
    assert sorted(os.listdir(path.parent)) == ["scene.json"]  # no temp file left behind


def test_atomic_write_keeps_old_file_when_writing_fails(tmp_path):
    path = tmp_path / "a.txt"
    atomic_write_text(path, "old")

    class Boom:
        def __str__(self):
            raise RuntimeError("boom")

    with pytest.raises(TypeError):
        atomic_write_text(path, Boom())  # type: ignore[arg-type]
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_optional_keys_take_their_defaults():
    s = Scene.from_dict({"version": 1, "robot": {"start": [0, 0, 0], "goal": [1, 0]}})
    assert s.obstacles == () and s.pedestrians == ()
    assert s.bounds == (-10.0, -10.0, 10.0, 10.0)
    assert (s.dt, s.time_limit_s, s.goal_tolerance_m) == (0.05, 25.0, 0.3)
    assert s.robot.start == (0.0, 0.0, 0.0) and isinstance(s.robot.start[0], float)


def test_constructor_normalises_numbers_and_sequences():
    s = Scene(
        robot=RobotSpec(start=[0, 0, np.float64(0.5)], goal=np.array([3, 4])),
        obstacles=[Polygon(vertices=np.array([[1, 1], [2, 1], [2, 2]]))],
        pedestrians=[PedestrianSpec(start=(np.int64(1), 0), waypoints=[[2, 0]], pauses=[[1, 2]])],
        bounds=[-5, -5, 5, 5],
    )
    assert s.robot.goal == (3.0, 4.0)
    assert all(type(x) is float for x in s.robot.start + s.robot.goal + s.bounds)
    assert s.obstacles[0].vertices == ((1.0, 1.0), (2.0, 1.0), (2.0, 2.0))
    assert type(s.pedestrians[0].start[0]) is float
    assert s.pedestrians[0].pauses == ((1.0, 2.0),)
    hash(s)  # all tuples: hashable
    assert Scene.from_json(s.to_json()).to_json() == s.to_json()


# --------------------------------------------------------------------------- strict loading


def _base() -> dict:
    return full_scene().to_dict()


def _set(d: dict, path: tuple, value) -> dict:
    d = copy.deepcopy(d)
    node = d
    for k in path[:-1]:
        node = node[k]
    if value is _DROP:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


_DROP = object()

# (path to change, new value, expected message after "<file>: ")
MALFORMED = [
    (("surprise",), 1, "surprise: unknown key"),
    (("robot",), _DROP, "robot: missing key"),
    (("version",), _DROP, "version: missing key"),
    (("version",), 2, "version: unsupported scene version 2"),
    (("robot", "speed"), 1.0, "robot.speed: unknown key"),
    (("robot", "goal"), _DROP, "robot.goal: missing key"),
    (("robot", "start"), [0, 0], "robot.start: must be a list of 3 numbers"),
    (("robot", "goal", 0), "x", "robot.goal[0]: must be a number, got str"),
    (("robot", "goal", 0), True, "robot.goal[0]: must be a number, got bool"),
    (("robot", "goal", 1), float("nan"), "robot.goal[1]: must be finite, got nan"),
    (("dt",), float("inf"), "dt: must be finite, got inf"),
    (("dt",), 0, "dt: must be > 0, got 0"),
    (("seed",), 1.5, "seed: must be an integer, got float"),
    (("seed",), -1, "seed: must be >= 0, got -1"),
    (("bounds",), [5, 0, 0, 5], "bounds: must be [xmin, ymin, xmax, ymax]"),
    (("obstacles",), {}, "obstacles: must be a list, got dict"),
    (("obstacles", 0, "radius"), -0.1, "obstacles[0].radius: must be > 0, got -0.1"),
    (("obstacles", 0, "radius"), "1", "obstacles[0].radius: must be a number, got str"),
    (("obstacles", 0, "colour"), "red", "obstacles[0].colour: unknown key"),
    (("obstacles", 0, "type"), "cone", "obstacles[0].type: must be one of circle, box"),
    (("obstacles", 0, "type"), _DROP, "obstacles[0].type: missing key"),
    (("obstacles", 1, "size", 1), -0.5, "obstacles[1].size[1]: must be > 0, got -0.5"),
    (("obstacles", 1, "center"), _DROP, "obstacles[1].center: missing key"),
    (("obstacles", 2, "vertices"), [[0, 0], [1, 1]], "obstacles[2].vertices: must be a list of at"),
    (
        ("obstacles", 2, "vertices"),
        [[3.0, -3.0], [3.5, -2.0], [4.0, -3.0]],  # clockwise
        "obstacles[2].vertices: polygon must be convex",
    ),
    (
        ("obstacles", 2, "vertices"),
        [[0, 3], [2, 3], [1, 3.2], [2, 4], [0, 4]],  # dented
        "obstacles[2].vertices: polygon must be convex",
    ),
    (("obstacles", 3, "thickness"), -0.1, "obstacles[3].thickness: must be >= 0, got -0.1"),
    (("obstacles", 3, "end"), [-4.0, -4.0], "obstacles[3]: wall start and end must differ"),
    (("pedestrians", 0, "radius"), -0.3, "pedestrians[0].radius: must be > 0, got -0.3"),
    (("pedestrians", 0, "radius"), 0, "pedestrians[0].radius: must be > 0, got 0"),
    (("pedestrians", 0, "shape"), "blob", "pedestrians[0].shape: must be one of circle"),
    (("pedestrians", 0, "loop"), 1, "pedestrians[0].loop: must be true or false, got int"),
    (("pedestrians", 0, "waypoints"), [], "pedestrians[0].waypoints: must be a list of at least 1"),
    (("pedestrians", 0, "pauses", 0), [1.0, -1.0], "pedestrians[0].pauses[0]: start and duration"),
    (("pedestrians", 1, "enter_time_s"), -1, "pedestrians[1].enter_time_s: must be >= 0, got -1"),
    (("pedestrians", 1, "mood"), "happy", "pedestrians[1].mood: unknown key"),
    (("pedestrians", 1, "start"), _DROP, "pedestrians[1].start: missing key"),
    (("robot", "goal"), [2.0, 2.0], "robot.goal: lies inside obstacles[0] (circle)"),
    (("robot", "start"), [-2.0, 1.0, 0.0], "robot.start: lies inside obstacles[1] (box)"),
    (("robot", "goal"), [3.5, -2.5], "robot.goal: lies inside obstacles[2] (polygon)"),
    (("robot", "goal"), [0.0, -4.0], "robot.goal: lies inside obstacles[3] (wall)"),
    (("robot", "goal"), [9.0, 0.0], "robot.goal: (9, 0) lies outside the bounds"),
]


@pytest.mark.parametrize(("path", "value", "message"), MALFORMED)
def test_malformed_scene_is_rejected_with_field_and_file(tmp_path, path, value, message):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(_set(_base(), path, value)))
    with pytest.raises(SceneError) as e:
        Scene.load(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}: {message}"), msg
    assert "\n" not in msg


def test_malformed_json_text_and_files(tmp_path):
    with pytest.raises(SceneError, match=r"^x\.json: not valid JSON: Expecting"):
        Scene.from_json("{", "x.json")
    with pytest.raises(SceneError, match=r"^x\.json: <root>: must be an object, got list"):
        Scene.from_json("[]", "x.json")
    with pytest.raises(SceneError, match=r"^x\.json: not valid JSON: nested too deeply"):
        Scene.from_json("[" * 100_000 + "]" * 100_000, "x.json")
    big = json.dumps(_base()).replace('"dt": 0.04', '"dt": 1' + "0" * 400)
    with pytest.raises(SceneError, match=r"^x\.json: dt: must be finite"):
        Scene.from_json(big, "x.json")
    with pytest.raises(SceneError, match=r"^x\.json: dt: must be finite, got inf"):
        Scene.from_json(json.dumps(_base()).replace('"dt": 0.04', '"dt": 1e999'), "x.json")
    missing = tmp_path / "none.json"
    with pytest.raises(SceneError, match=r"none\.json: no such file$"):
        Scene.load(missing)
    with pytest.raises(SceneError, match=r"cannot read"):
        Scene.load(tmp_path)  # a directory
    binary = tmp_path / "bin.json"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(SceneError, match=r"bin\.json: cannot read"):
        Scene.load(binary)


# --------------------------------------------------------------------------- validate_scene


def test_validate_scene_checks_code_built_scenes_like_files():
    ok = full_scene()
    validate_scene(ok, "mem")
    cases = [
        (ok.replace(dt=float("nan")), "mem: dt: must be finite, got nan"),
        (
            ok.replace(obstacles=(Box(center=(0.0, 3.0), size=(1.0, -1.0)),)),
            "mem: obstacles[0].size[1]: must be > 0, got -1",
        ),
        (
            ok.replace(obstacles=(Circle(center=(0.0, 3.0), radius=-0.2),)),
            "mem: obstacles[0].radius: must be > 0, got -0.2",
        ),
        (
            ok.replace(pedestrians=(PedestrianSpec(start=(0, 1), waypoints=((1, 1),), radius=0),)),
            "mem: pedestrians[0].radius: must be > 0, got 0",
        ),
        (
            ok.replace(pedestrians=(PedestrianSpec(start=(0, 1), waypoints=(), radius=0.3),)),
            "mem: pedestrians[0].waypoints: must be a list of at least 1",
        ),
        (
            ok.replace(obstacles=(Polygon(vertices=((0, 3), (0, 4), (1, 3))),)),
            "mem: obstacles[0].vertices: polygon must be convex",
        ),
        (ok.replace(robot=RobotSpec(start=(0, 0, 0), goal=(99, 0))), "mem: robot.goal: (99, 0)"),
        (ok.replace(obstacles=("circle",)), "mem: obstacles[0]: must be a Circle, Box"),
        (ok.replace(name=3), "mem: name: must be a string, got int"),
    ]
    for scene, message in cases:
        with pytest.raises(SceneError) as e:
            validate_scene(scene, "mem")
        assert str(e.value).startswith(message), str(e.value)


def test_start_on_an_obstacle_boundary_counts_as_inside():
    s = Scene(
        robot=RobotSpec(start=(1.0, 0.0, 0.0), goal=(3.0, 0.0)),
        obstacles=(Circle(center=(0.0, 0.0), radius=1.0),),
    )
    with pytest.raises(SceneError, match="robot.start: lies inside obstacles"):
        validate_scene(s)
    validate_scene(s.replace(robot=RobotSpec(start=(1.001, 0.0, 0.0), goal=(3.0, 0.0))))


def test_ped_shapes_are_the_documented_four():
    assert PED_SHAPES == ("circle", "ellipse", "box", "legs")
    for shape in PED_SHAPES:
        d = _set(_base(), ("pedestrians", 0, "shape"), shape)
        assert Scene.from_dict(d).pedestrians[0].shape == shape


def test_replace_keeps_everything_else():
    s = full_scene()
    r = s.replace(seed=7)
    assert r.seed == 7 and r.replace(seed=s.seed) == s
    assert math.isclose(r.dt, 0.04)
