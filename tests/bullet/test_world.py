"""The PyBullet world as a Backend: collisions from contacts, faults, no leaks over 1,000
resets, clear errors for malformed scenes, determinism, DIRECT by default, and every PyBullet
call made with its physicsClientId."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest

import ssw.bullet
from ssw.bullet import BulletWorldError, World
from ssw.bullet.maps import load_map
from ssw.scene import Box, Circle, PedestrianSpec, Polygon, RobotSpec, Scene, SceneError, Wall
from ssw.types import Backend


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 1e6


def walker(start_x: float = 2.0, speed: float = 1.0) -> Scene:
    """A pedestrian walking straight through a robot that stands at the origin."""
    ped = PedestrianSpec(start=(start_x, 0.0), waypoints=((-3.0, 0.0),), pref_speed=speed)
    return Scene(
        robot=RobotSpec((0.0, 0.0, 0.0), (0.0, 4.0)),
        pedestrians=(ped,),
        bounds=(-5.0, -5.0, 5.0, 5.0),
        name="walker",
    )


def small_scene(k: int) -> Scene:
    return Scene(
        robot=RobotSpec((0.0, 0.0, 0.0), (3.0, 0.0)),
        obstacles=(Circle((2.0, 1.0 + 0.1 * k), 0.3), Box((-2.0, 0.0), (0.5, 1.0))),
        pedestrians=(
            PedestrianSpec(start=(1.0, -2.0), waypoints=((1.0, 2.0),), radius=0.25 + 0.01 * k),
            PedestrianSpec(start=(-1.0, 2.0), waypoints=((-1.0, -2.0),), shape="legs"),
        ),
        bounds=(-4.0, -4.0, 4.0, 4.0),
        name=f"small{k}",
    )


def test_is_a_backend_and_direct_by_default(world):
    assert isinstance(world, Backend)
    assert not world.gui
    info = pb.getConnectionInfo(physicsClientId=world.client)
    assert info["isConnected"] == 1 and info["connectionMethod"] == pb.DIRECT


def test_pedestrian_walking_into_the_robot_is_a_collision(world, kit):
    state = world.load(walker(), kit.rng())
    assert not state.collision
    first = None
    for _ in range(60):
        state = world.step((0.0, 0.0))
        if state.collision:
            first = state
            break
    assert first is not None, "the pedestrian never touched the robot"
    assert first.collided_with == "pedestrian"
    # contact with the wheels (x <= 0.229 m) when the 0.3 m pedestrian is ~0.53 m from the
    # origin, i.e. after ~1.5 m of walking at 1 m/s; the 2D circle (r_i = 0.309) is deeper
    assert 1.3 <= first.t <= 1.65
    assert first.nearest_pedestrian_m < 0.0
    assert not first.fault


def test_driving_into_a_wall_is_an_obstacle_collision(world, kit):
    wall = Scene(
        robot=RobotSpec((0.0, 0.0, 0.0), (3.0, 0.0)),
        obstacles=(Wall((1.0, -2.0), (1.0, 2.0), 0.2, 1.0),),
        bounds=(-5.0, -5.0, 5.0, 5.0),
    )
    world.load(wall, kit.rng())
    hits = []
    for _ in range(60):
        s = world.step((0.5, 0.0))
        hits.append(s.collided_with)
    first = hits.index("obstacle")
    # the front wheels (x = 0.229 m) meet the wall face (x = 0.9 m) after 0.67 m
    assert 1.2 <= (first + 1) * 0.05 <= 1.6
    assert None not in hits[first:]  # pushing into it stays a collision


def test_flipped_or_lifted_robot_is_a_fault(world, kit):
    world.load(kit.empty(), kit.rng())
    assert not world.step((0.0, 0.0)).fault
    body = world.body.body
    pos, _ = pb.getBasePositionAndOrientation(body, physicsClientId=world.client)
    upside_down = pb.getQuaternionFromEuler((math.pi, 0.0, 0.0), physicsClientId=world.client)
    pb.resetBasePositionAndOrientation(
        body, (pos[0], pos[1], 0.5), upside_down, physicsClientId=world.client
    )
    assert world.step((0.0, 0.0)).fault
    world.load(kit.empty(), kit.rng())
    pb.resetBasePositionAndOrientation(
        body, (pos[0], pos[1], 0.8), (0, 0, 0, 1), physicsClientId=world.client
    )
    assert world.step((0.0, 0.0)).fault  # 0.7 m above its resting height


def test_a_thousand_resets_leak_neither_bodies_nor_memory(kit):
    with World(laser=kit.exact) as w:
        same = small_scene(0)
        w.load(same, kit.rng())
        n_bodies = w.body_count()
        # floor, robot, the static mesh (4.6 m across: one tile), two pedestrians
        assert len(w.static.bodies) == 1
        assert n_bodies == 5
        for _ in range(50):  # warm-up: allocator pools, numba dispatch
            w.load(same, kit.rng())
        m0 = rss_mb()
        for i in range(1000):  # the same scene: every body is reused
            w.load(same, kit.rng())
            if i % 100 == 0:
                w.step((0.5, 0.1))
            assert w.body_count() == n_bodies
        grow_same = rss_mb() - m0
        for i in range(20):
            w.load(small_scene(i % 2), kit.rng())
        m0 = rss_mb()
        for i in range(100):  # alternating scenes: every load rebuilds the client
            w.load(small_scene(i % 2), kit.rng())
            assert w.body_count() == n_bodies
        grow_rebuild = rss_mb() - m0
    assert grow_same < 2.0, f"1000 reuses grew RSS by {grow_same:.1f} MB"
    assert grow_rebuild < 2.0, f"100 rebuilds grew RSS by {grow_rebuild:.1f} MB"


def test_malformed_scenes_fail_with_one_line_errors(world, kit, tmp_path):
    with pytest.raises(BulletWorldError, match="expected an ssw.scene.Scene, got dict"):
        world.load({"robot": {}}, kit.rng())
    bent = kit.empty().replace(
        obstacles=(Polygon(((0.0, 2.0), (2.0, 2.0), (1.0, 2.5), (2.0, 3.0), (0.0, 3.0))),),
        name="bent",
    )
    with pytest.raises(SceneError, match=r"bent: obstacles\[0\].vertices: polygon must be convex"):
        world.load(bent, kit.rng())
    bad = tmp_path / "bad.json"
    bad.write_text('{"version": 1, "robot": {"start": [0, 0, 0], "goal": [1, 0]}, "dt": -1}')
    with pytest.raises(SceneError, match=r"bad.json: dt: must be > 0") as e:
        world.load(load_map(bad), kit.rng())
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="command must be finite"):
        world.load(kit.empty(), kit.rng())
        world.step((math.nan, 0.0))


def _run(world, scene, seed, n=40):
    world.load(scene, np.random.default_rng(seed))
    out = []
    for k in range(n):
        s = world.step((0.6, 0.4 * math.sin(0.2 * k)))
        out.append((s.pose.copy(), s.ped_pos.copy(), world.scans()))
    return out


def test_replays_are_identical(world):
    a = _run(world, small_scene(0), 3)
    b = _run(world, small_scene(0), 3)  # reuses the bodies
    world.load(small_scene(1), np.random.default_rng(0))
    c = _run(world, small_scene(0), 3)  # after a rebuild
    for x, y, z in zip(a, b, c, strict=True):
        for u, v, w in zip(x, y, z, strict=True):
            assert np.array_equal(u, v) and np.array_equal(u, w)


def test_every_pybullet_call_passes_physics_client_id():
    missing = []
    for path in sorted(Path(ssw.bullet.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and isinstance(node.func.value, ast.Name)
                and node.func.value.id == "pb"
                and node.func.attr != "connect"  # there is no client before it
                and not any(k.arg == "physicsClientId" for k in node.keywords)
            ):
                missing.append(f"{path.name}:{node.lineno} pb.{node.func.attr}")
    assert not missing, missing
    assert "import pybullet as pb" in Path(ssw.bullet.world.__file__).read_text()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"physics_hz": 120.0}, r"BulletConfig.physics_hz: must be >= 240, got 120.0"),
        ({"solver_iterations": 0}, r"BulletConfig.solver_iterations: must be an integer >= 1"),
        ({"pedestrian_body": "cube"}, r"BulletConfig.pedestrian_body: must be one of shape"),
        ({"feedback_time_s": -1.0}, r"BulletConfig.feedback_time_s: must be a number >= 0"),
    ],
)
def test_bad_config_is_a_one_line_error(kwargs, message):
    from ssw.bullet import BulletConfig

    with pytest.raises(BulletWorldError, match=message) as e:
        BulletConfig(**kwargs)
    assert "\n" not in str(e.value)


def test_physics_runs_at_240_hz_in_whole_substeps(world, kit):
    world.load(kit.empty(), kit.rng())
    assert world._substeps == 6  # 0.025 s frames: 6 x 1/240 s
    params = pb.getPhysicsEngineParameters(physicsClientId=world.client)
    assert params["fixedTimeStep"] == pytest.approx(0.025)
    assert params["numSubSteps"] == 6
    state = world.step((0.0, 0.0))
    assert state.t == pytest.approx(0.05)


def test_walk_in_pedestrian_is_invisible_until_it_enters(world, kit):
    ped = PedestrianSpec(
        start=(2.0, 0.0), waypoints=((2.0, 3.0),), pref_speed=0.5, enter_time_s=0.5
    )
    world.load(kit.empty().replace(pedestrians=(ped,)), kit.rng())
    centre = kit.exact.n_beams // 2
    seen = []
    for _ in range(15):
        s = world.step((0.0, 0.0))
        seen.append((s.t, bool(s.ped_active[0]), float(world.exact_scans()[1, centre])))
    for t, active, r in seen:
        pos, _ = pb.getBasePositionAndOrientation(
            world.peds.bodies[0], physicsClientId=world.client
        )
        if not active:
            assert t <= 0.5 + 1e-9 and r == kit.exact.range_max
        elif t <= 0.6:  # just entered at (2, 0): 2 - 0.3 - 0.12 m ahead of the laser
            assert r == pytest.approx(2.0 - 0.3 - 0.12, abs=2e-3)
    assert any(a and t <= 0.6 for t, a, _ in seen) and not seen[0][1]
    assert seen[-1][1] and pos[2] == 0.0  # standing on the floor, not parked
