"""The Scene: one replayable navigation problem (DESIGN.md §2), with strict JSON I/O.

A Scene is frozen and made of tuples of floats, so it is hashable, comparable and round-trips
through JSON exactly (Python writes floats with ``repr``, which reads back bit-identically).

Loading is strict: unknown or missing keys, wrong types, NaN/inf, negative sizes, non-convex
"convex" polygons and a robot start or goal inside an obstacle are all rejected with a
``SceneError`` whose one-line message names the file and the field, e.g.
``scene.json: obstacles[2].radius: must be > 0, got -0.1``.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import tempfile
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Union

SCENE_VERSION = 1

#: Pedestrian body shapes the laser can see. The ORCA crowd always uses the bounding circle
#: (``radius``); the shape only changes what the laser and the 3D world draw.
#: circle: disc of ``radius``; ellipse: semi-axes (0.6 r along the walking direction, r across);
#: box: rectangle 1.2 r x 1.6 r (along x across; its corners lie on the bounding circle); legs: two discs of 0.35 r, 0.55 r either side.
PED_SHAPES = ("circle", "ellipse", "box", "legs")


class SceneError(ValueError):
    """A malformed scene; the message is one line: ``<source>: <field>: <problem>``.

    Line breaks that come from the file (e.g. in an unknown key) are escaped, so the message
    stays one line whatever the file holds.
    """

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


def one_line(text: str) -> str:
    """``text`` with CR/LF and other control characters escaped (messages stay one line)."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _key(k: str) -> str:
    """A key as it appears in a field path: bare if it is a plain name, else JSON-quoted."""
    return k if k.isidentifier() else json.dumps(k)


# Constructors normalise numbers to float and sequences to tuples (numpy scalars and arrays
# included), so a Scene built in code compares, hashes and round-trips through JSON exactly
# like one loaded from a file. Anything else is left as it is for validate_scene to report.


def _num(x: Any) -> Any:
    if isinstance(x, numbers.Real) and not isinstance(x, bool):
        return float(x)
    return x


def _is_seq(v: Any) -> bool:
    return (
        hasattr(v, "__iter__") and hasattr(v, "__len__") and not isinstance(v, str | bytes | dict)
    )


def _vec(v: Any) -> Any:
    return tuple(_num(x) for x in v) if _is_seq(v) else v


def _pts(v: Any) -> Any:
    return tuple(_vec(p) for p in v) if _is_seq(v) else v


def _normalise(obj: Any, **kinds: Any) -> None:
    for name, fn in kinds.items():
        object.__setattr__(obj, name, fn(getattr(obj, name)))


# --------------------------------------------------------------------------- obstacles


@dataclass(frozen=True)
class Circle:
    """A cylinder: centre [m], radius [m], height [m]."""

    center: tuple[float, float]
    radius: float
    height: float = 1.0
    type: str = field(default="circle", init=False)

    def __post_init__(self) -> None:
        _normalise(self, center=_vec, radius=_num, height=_num)


@dataclass(frozen=True)
class Box:
    """An oriented box: centre [m], size (length along yaw, width) [m], yaw [rad], height [m]."""

    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0
    height: float = 1.0
    type: str = field(default="box", init=False)

    def __post_init__(self) -> None:
        _normalise(self, center=_vec, size=_vec, yaw=_num, height=_num)


@dataclass(frozen=True)
class Polygon:
    """A convex polygonal prism: vertices counter-clockwise [m], height [m]."""

    vertices: tuple[tuple[float, float], ...]
    height: float = 1.0
    type: str = field(default="polygon", init=False)

    def __post_init__(self) -> None:
        _normalise(self, vertices=_pts, height=_num)


@dataclass(frozen=True)
class Wall:
    """A wall segment from ``start`` to ``end`` [m] with a thickness [m] (0: an ideal segment)."""

    start: tuple[float, float]
    end: tuple[float, float]
    thickness: float = 0.1
    height: float = 1.0
    type: str = field(default="wall", init=False)

    def __post_init__(self) -> None:
        _normalise(self, start=_vec, end=_vec, thickness=_num, height=_num)


Obstacle = Union[Circle, Box, Polygon, Wall]  # noqa: UP007 (runtime alias on 3.10)
OBSTACLE_TYPES: dict[str, type] = {"circle": Circle, "box": Box, "polygon": Polygon, "wall": Wall}


# --------------------------------------------------------------------------- agents


@dataclass(frozen=True)
class RobotSpec:
    """Robot start pose (x [m], y [m], theta [rad]) and goal (x [m], y [m])."""

    start: tuple[float, float, float]
    goal: tuple[float, float]

    def __post_init__(self) -> None:
        _normalise(self, start=_vec, goal=_vec)


@dataclass(frozen=True)
class PedestrianSpec:
    """One ORCA pedestrian.

    It appears at ``start`` at time ``enter_time_s`` (0: present from the start; > 0: a walk-in),
    walks through ``waypoints`` in order at up to ``pref_speed`` and, when ``loop`` is true,
    starts over at the first waypoint after the last (goal switching on arrival); otherwise it
    stands at the last one. ``pauses`` are (t_start [s], duration [s]) stop-and-go intervals in
    scene time during which its preferred velocity is zero.
    """

    start: tuple[float, float]
    waypoints: tuple[tuple[float, float], ...]
    radius: float = 0.3
    pref_speed: float = 1.0
    shape: str = "circle"
    height: float = 1.7
    loop: bool = False
    enter_time_s: float = 0.0
    pauses: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        _normalise(
            self,
            start=_vec,
            waypoints=_pts,
            radius=_num,
            pref_speed=_num,
            height=_num,
            enter_time_s=_num,
            pauses=_pts,
        )


# --------------------------------------------------------------------------- scene


@dataclass(frozen=True)
class Scene:
    """A navigation problem replayable in both backends."""

    robot: RobotSpec
    obstacles: tuple[Obstacle, ...] = ()
    pedestrians: tuple[PedestrianSpec, ...] = ()
    bounds: tuple[float, float, float, float] = (
        -10.0,
        -10.0,
        10.0,
        10.0,
    )  # xmin ymin xmax ymax [m]
    dt: float = 0.05  # control step [s]
    time_limit_s: float = 25.0
    goal_tolerance_m: float = 0.3
    seed: int = 0
    generator: str = "manual"
    name: str = ""
    version: int = SCENE_VERSION

    def __post_init__(self) -> None:
        _normalise(
            self,
            obstacles=lambda v: tuple(v) if _is_seq(v) else v,
            pedestrians=lambda v: tuple(v) if _is_seq(v) else v,
            bounds=_vec,
            dt=_num,
            time_limit_s=_num,
            goal_tolerance_m=_num,
        )

    def replace(self, **changes: Any) -> Scene:
        return replace(self, **changes)

    # ---------------------------------------------------------------- JSON
    def to_dict(self) -> dict[str, Any]:
        return _to_jsonable(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, allow_nan=False)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write atomically (temp file + rename)."""
        atomic_write_text(path, self.to_json() + "\n")

    @classmethod
    def from_dict(cls, data: Any, source: str = "<scene>") -> Scene:
        scene = _parse_scene(data, source)
        _check_semantics(scene, source)
        return scene

    @classmethod
    def from_json(cls, text: str, source: str = "<scene>") -> Scene:
        # NaN / Infinity literals parse to floats so that the field check names the field.
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise SceneError(f"{source}: not valid JSON: {e.msg} (line {e.lineno})") from None
        except ValueError as e:  # e.g. an integer literal beyond Python's digit limit
            raise SceneError(f"{source}: not valid JSON: {str(e).splitlines()[0]}") from None
        except RecursionError:
            raise SceneError(f"{source}: not valid JSON: nested too deeply") from None
        return cls.from_dict(data, source)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Scene:
        source = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except FileNotFoundError:
            raise SceneError(f"{source}: no such file") from None
        except (OSError, UnicodeDecodeError) as e:
            raise SceneError(f"{source}: cannot read: {e}") from None
        return cls.from_json(text, source)


def load_scene(path: str | os.PathLike[str]) -> Scene:
    return Scene.load(path)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` via a temp file in the same folder and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# --------------------------------------------------------------------------- serialisation


def _to_jsonable(obj: Any) -> Any:
    if hasattr(obj, "__dataclass_fields__"):
        return {f.name: _to_jsonable(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, tuple | list):
        return [_to_jsonable(x) for x in obj]
    return obj


class _P:
    """Field parser: checks keys and types and names the path in every error."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, msg: str) -> SceneError:
        return SceneError(f"{self.source}: {path}: {msg}")

    def obj(self, data: Any, path: str, required: set[str], optional: set[str]) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail(path or "<root>", f"must be an object, got {type(data).__name__}")
        keys = set(data)
        unknown = sorted(keys - required - optional)
        if unknown:
            key = _key(unknown[0])
            raise self.fail(f"{path}.{key}" if path else key, "unknown key")
        missing = sorted(required - keys)
        if missing:
            where = f"{path}.{missing[0]}" if path else missing[0]
            raise self.fail(where, "missing key")
        return data

    def num(self, v: Any, path: str, *, gt: float | None = None, ge: float | None = None) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(path, f"must be a number, got {type(v).__name__}")
        try:
            v = float(v)
        except OverflowError:
            raise self.fail(path, "must be finite, got an integer too large for a float") from None
        if not math.isfinite(v):
            raise self.fail(path, f"must be finite, got {v}")
        if gt is not None and not v > gt:
            raise self.fail(path, f"must be > {gt:g}, got {v:g}")
        if ge is not None and not v >= ge:
            raise self.fail(path, f"must be >= {ge:g}, got {v:g}")
        return v

    def integer(self, v: Any, path: str, *, ge: int | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(path, f"must be an integer, got {type(v).__name__}")
        if ge is not None and v < ge:
            raise self.fail(path, f"must be >= {ge}, got {v}")
        return v

    def string(self, v: Any, path: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(v, str):
            raise self.fail(path, f"must be a string, got {type(v).__name__}")
        if choices is not None and v not in choices:
            raise self.fail(path, f"must be one of {', '.join(choices)}; got {v!r}")
        return v

    def boolean(self, v: Any, path: str) -> bool:
        if not isinstance(v, bool):
            raise self.fail(path, f"must be true or false, got {type(v).__name__}")
        return v

    def vec(self, v: Any, path: str, n: int) -> tuple[float, ...]:
        if not isinstance(v, list | tuple) or len(v) != n:
            raise self.fail(path, f"must be a list of {n} numbers")
        return tuple(self.num(x, f"{path}[{i}]") for i, x in enumerate(v))

    def points(self, v: Any, path: str, min_len: int) -> tuple[tuple[float, float], ...]:
        if not isinstance(v, list | tuple) or len(v) < min_len:
            raise self.fail(path, f"must be a list of at least {min_len} [x, y] points")
        return tuple(self.vec(p, f"{path}[{i}]", 2) for i, p in enumerate(v))  # type: ignore[misc]

    def seq(self, v: Any, path: str) -> list[Any]:
        if not isinstance(v, list | tuple):
            raise self.fail(path, f"must be a list, got {type(v).__name__}")
        return list(v)


def _parse_obstacle(p: _P, d: Any, path: str) -> Obstacle:
    if not isinstance(d, dict):
        raise p.fail(path, f"must be an object, got {type(d).__name__}")
    if "type" not in d:
        raise p.fail(f"{path}.type", "missing key")
    kind = p.string(d["type"], f"{path}.type", tuple(OBSTACLE_TYPES))
    if kind == "circle":
        p.obj(d, path, {"type", "center", "radius"}, {"height"})
        return Circle(
            center=p.vec(d["center"], f"{path}.center", 2),  # type: ignore[arg-type]
            radius=p.num(d["radius"], f"{path}.radius", gt=0),
            height=p.num(d.get("height", 1.0), f"{path}.height", gt=0),
        )
    if kind == "box":
        p.obj(d, path, {"type", "center", "size"}, {"yaw", "height"})
        size = p.vec(d["size"], f"{path}.size", 2)
        for i, s in enumerate(size):
            if s <= 0:
                raise p.fail(f"{path}.size[{i}]", f"must be > 0, got {s:g}")
        return Box(
            center=p.vec(d["center"], f"{path}.center", 2),  # type: ignore[arg-type]
            size=size,  # type: ignore[arg-type]
            yaw=p.num(d.get("yaw", 0.0), f"{path}.yaw"),
            height=p.num(d.get("height", 1.0), f"{path}.height", gt=0),
        )
    if kind == "polygon":
        p.obj(d, path, {"type", "vertices"}, {"height"})
        return Polygon(
            vertices=p.points(d["vertices"], f"{path}.vertices", 3),
            height=p.num(d.get("height", 1.0), f"{path}.height", gt=0),
        )
    p.obj(d, path, {"type", "start", "end"}, {"thickness", "height"})
    return Wall(
        start=p.vec(d["start"], f"{path}.start", 2),  # type: ignore[arg-type]
        end=p.vec(d["end"], f"{path}.end", 2),  # type: ignore[arg-type]
        thickness=p.num(d.get("thickness", 0.1), f"{path}.thickness", ge=0),
        height=p.num(d.get("height", 1.0), f"{path}.height", gt=0),
    )


_PED_REQUIRED = {"start", "waypoints"}
_PED_OPTIONAL = {"radius", "pref_speed", "shape", "height", "loop", "enter_time_s", "pauses"}


def _parse_pedestrian(p: _P, d: Any, path: str) -> PedestrianSpec:
    p.obj(d, path, _PED_REQUIRED, _PED_OPTIONAL)
    pauses = []
    for i, iv in enumerate(p.seq(d.get("pauses", []), f"{path}.pauses")):
        t0, dur = p.vec(iv, f"{path}.pauses[{i}]", 2)
        if t0 < 0 or dur < 0:
            raise p.fail(f"{path}.pauses[{i}]", "start and duration must be >= 0")
        pauses.append((t0, dur))
    return PedestrianSpec(
        start=p.vec(d["start"], f"{path}.start", 2),  # type: ignore[arg-type]
        waypoints=p.points(d["waypoints"], f"{path}.waypoints", 1),
        radius=p.num(d.get("radius", 0.3), f"{path}.radius", gt=0),
        pref_speed=p.num(d.get("pref_speed", 1.0), f"{path}.pref_speed", ge=0),
        shape=p.string(d.get("shape", "circle"), f"{path}.shape", PED_SHAPES),
        height=p.num(d.get("height", 1.7), f"{path}.height", gt=0),
        loop=p.boolean(d.get("loop", False), f"{path}.loop"),
        enter_time_s=p.num(d.get("enter_time_s", 0.0), f"{path}.enter_time_s", ge=0),
        pauses=tuple(pauses),
    )


_SCENE_REQUIRED = {"robot", "version"}
_SCENE_OPTIONAL = {
    "obstacles",
    "pedestrians",
    "bounds",
    "dt",
    "time_limit_s",
    "goal_tolerance_m",
    "seed",
    "generator",
    "name",
}


def _parse_scene(data: Any, source: str) -> Scene:
    p = _P(source)
    d = p.obj(data, "", _SCENE_REQUIRED, _SCENE_OPTIONAL)
    version = p.integer(d["version"], "version")
    if version != SCENE_VERSION:
        raise p.fail(
            "version", f"unsupported scene version {version} (this ssw reads {SCENE_VERSION})"
        )
    r = p.obj(d["robot"], "robot", {"start", "goal"}, set())
    robot = RobotSpec(
        start=p.vec(r["start"], "robot.start", 3),  # type: ignore[arg-type]
        goal=p.vec(r["goal"], "robot.goal", 2),  # type: ignore[arg-type]
    )
    obstacles = tuple(
        _parse_obstacle(p, o, f"obstacles[{i}]")
        for i, o in enumerate(p.seq(d.get("obstacles", []), "obstacles"))
    )
    peds = tuple(
        _parse_pedestrian(p, o, f"pedestrians[{i}]")
        for i, o in enumerate(p.seq(d.get("pedestrians", []), "pedestrians"))
    )
    bounds = p.vec(d.get("bounds", [-10.0, -10.0, 10.0, 10.0]), "bounds", 4)
    if not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
        raise p.fail("bounds", "must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax")
    return Scene(
        robot=robot,
        obstacles=obstacles,
        pedestrians=peds,
        bounds=bounds,  # type: ignore[arg-type]
        dt=p.num(d.get("dt", 0.05), "dt", gt=0),
        time_limit_s=p.num(d.get("time_limit_s", 25.0), "time_limit_s", gt=0),
        goal_tolerance_m=p.num(d.get("goal_tolerance_m", 0.3), "goal_tolerance_m", gt=0),
        seed=p.integer(d.get("seed", 0), "seed", ge=0),
        generator=p.string(d.get("generator", "manual"), "generator"),
        name=p.string(d.get("name", ""), "name"),
        version=version,
    )


# --------------------------------------------------------------------------- validation


def validate_scene(scene: Scene, source: str = "<scene>") -> None:
    """Check a Scene built in code as strictly as a loaded file; raises SceneError.

    Types, finiteness and sizes go through the same field parser as ``Scene.load`` (so the
    messages are the same), then the semantic checks: convex counter-clockwise polygons,
    non-degenerate walls, robot start and goal inside the bounds and outside every obstacle.
    The generators run every scene through this.
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"{source}: <root>: must be a Scene, got {type(scene).__name__}")
    try:
        data = scene.to_dict()
    except (TypeError, ValueError) as e:  # pragma: no cover - to_dict only walks dataclasses
        raise SceneError(f"{source}: <root>: cannot serialise: {e}") from None
    for i, ob in enumerate(scene.obstacles):
        if type(ob) not in OBSTACLE_TYPES.values():
            raise SceneError(
                f"{source}: obstacles[{i}]: must be a Circle, Box, Polygon or Wall, "
                f"got {type(ob).__name__}"
            )
    for i, ped in enumerate(scene.pedestrians):
        if not isinstance(ped, PedestrianSpec):
            raise SceneError(
                f"{source}: pedestrians[{i}]: must be a PedestrianSpec, got {type(ped).__name__}"
            )
    _check_semantics(_parse_scene(data, source), source)


def _check_semantics(scene: Scene, source: str) -> None:
    from ssw.geometry.shapes import is_convex_ccw, point_obstacle_distance

    def fail(path: str, msg: str) -> SceneError:
        return SceneError(f"{source}: {path}: {msg}")

    for i, ob in enumerate(scene.obstacles):
        if isinstance(ob, Polygon) and not is_convex_ccw(ob.vertices):
            raise fail(
                f"obstacles[{i}].vertices",
                "polygon must be convex with counter-clockwise vertices and no repeated points",
            )
        if isinstance(ob, Wall) and math.dist(ob.start, ob.end) <= 0:
            raise fail(f"obstacles[{i}]", "wall start and end must differ")
    xmin, ymin, xmax, ymax = scene.bounds
    for name, pt in (("robot.start", scene.robot.start[:2]), ("robot.goal", scene.robot.goal)):
        if not (xmin <= pt[0] <= xmax and ymin <= pt[1] <= ymax):
            raise fail(name, f"({pt[0]:g}, {pt[1]:g}) lies outside the bounds {list(scene.bounds)}")
        for i, ob in enumerate(scene.obstacles):
            if point_obstacle_distance(pt, ob) <= 0.0:
                raise fail(name, f"lies inside obstacles[{i}] ({ob.type})")
