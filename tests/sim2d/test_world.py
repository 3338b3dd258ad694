"""The 2D World as a Backend: frames and their poses, laser mount, determinism, the crowd."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.geometry.raycast import PED_SHAPE_CODES, PackedObstacles, cast_rays
from ssw.robot import jackal
from ssw.scene import Circle, PedestrianSpec, RobotSpec, Scene, Wall
from ssw.sim2d import LaserConfig, World
from ssw.sim2d.kinematics import integrate_arc
from ssw.types import Backend

QUIET = LaserConfig(noise_std=0.0, dropout_prob=0.0)
J = jackal()
LX = J.laser_xyz[0]  # 0.12 m ahead of base_link
DT = 0.05


def scene(obstacles=(), pedestrians=(), start=(0.0, 0.0, 0.0)) -> Scene:
    return Scene(
        robot=RobotSpec(start, (8.0, 0.0)),
        obstacles=tuple(obstacles),
        pedestrians=tuple(pedestrians),
    )


def crowd_scene() -> Scene:
    peds = []
    for i, shape in enumerate(("circle", "ellipse", "box", "legs") * 2):
        a = 2 * math.pi * i / 8 + 0.1 * i
        start = (3.0 * math.cos(a), 3.0 * math.sin(a) + 4.0)
        peds.append(
            PedestrianSpec(
                start=start,
                waypoints=((-start[0], 8.0 - start[1]), start),
                radius=0.25 + 0.01 * i,
                pref_speed=1.0 + 0.05 * i,
                shape=shape,
                loop=True,
                enter_time_s=0.5 if i == 3 else 0.0,
                pauses=((1.0, 0.3),) if i == 5 else (),
            )
        )
    return scene(
        [Circle((2.0, 1.0), 0.4), Wall((-4.0, -1.0), (4.0, -1.0), 0.1)],
        peds,
        start=(0.0, 0.0, math.pi / 2),
    )


def test_world_is_a_backend_and_load_takes_both_frames_at_the_start():
    w = World(laser=QUIET)
    assert isinstance(w, Backend)
    s = w.load(scene([Circle((3.0, 0.5), 0.3)], start=(0.5, -0.2, 0.3)), np.random.default_rng(0))
    scans = w.scans()
    assert scans.shape == (2, 1081) and scans.dtype == np.float32
    np.testing.assert_array_equal(scans[0], scans[1])
    np.testing.assert_array_equal(w.scan_poses(), [[0.5, -0.2, 0.3]] * 2)
    assert s.t == 0.0 and s.velocity.tolist() == [0.0, 0.0]
    assert s.robot_radius == J.radius_m


@pytest.mark.parametrize("start", [(0.0, 0.0, 0.0), (1.0, 1.0, math.pi / 2), (-2.0, 3.0, -2.5)])
def test_circle_two_metres_ahead_of_the_laser(start):
    x, y, th = start
    r = 0.3
    centre = (x + (LX + 2.0) * math.cos(th), y + (LX + 2.0) * math.sin(th))
    w = World(laser=QUIET)
    w.load(scene([Circle(centre, r)], start=start), np.random.default_rng(0))
    assert w.exact_scans()[:, 540] == pytest.approx([2.0 - r] * 2, abs=1e-12)
    assert w.scans()[:, 540] == pytest.approx([2.0 - r] * 2, abs=1e-6)


def test_first_step_from_rest_and_frame_poses():
    w = World(laser=QUIET)
    w.load(scene([Wall((5.0, -5.0), (5.0, 5.0), 0.0)]), np.random.default_rng(0))
    s = w.step(np.array([2.0, 0.0]))
    assert s.velocity.tolist() == [1.0, 0.0]  # 20 m/s^2 * 0.05 s
    assert s.t == pytest.approx(DT)
    np.testing.assert_allclose(w.scan_poses(), [[0.025, 0, 0], [0.05, 0, 0]], atol=1e-15)
    # Each frame sees the wall from its own pose.
    np.testing.assert_allclose(w.exact_scans()[:, 540], [5 - 0.025 - LX, 5 - 0.05 - LX], atol=1e-12)
    s = w.step(np.array([2.0, 0.0]))
    assert s.velocity.tolist() == [2.0, 0.0]
    assert s.pose[0] == pytest.approx(0.05 + 2.0 * DT, abs=1e-15)


def test_mid_step_frame_is_the_pose_at_half_dt():
    w = World(laser=QUIET)
    w.load(scene(start=(1.0, 2.0, 0.5)), np.random.default_rng(0))
    for cmd in ([1.5, 3.0], [0.8, -4.0], [-0.5, 1.0], [2.0, 0.0]):
        p0 = w.state().pose
        s = w.step(np.array(cmd))
        v, om = s.velocity
        poses = w.scan_poses()
        assert tuple(poses[0]) == pytest.approx(integrate_arc(*p0, v, om, DT / 2), abs=1e-14)
        assert tuple(poses[1]) == pytest.approx(integrate_arc(*p0, v, om, DT), abs=1e-14)
        np.testing.assert_array_equal(poses[1], s.pose)


def test_pure_rotation_in_place():
    w = World(laser=QUIET)
    w.load(scene(start=(1.0, -1.0, 0.0)), np.random.default_rng(0))
    th = 0.0
    for k in range(6):
        s = w.step(np.array([0.0, 4.0]))
        om = min(1.25 * (k + 1), 4.0)
        th += om * DT
        assert s.velocity[1] == pytest.approx(om)
        assert s.pose.tolist() == pytest.approx([1.0, -1.0, th], abs=1e-14)


def test_bad_commands_and_order():
    w = World()
    with pytest.raises(RuntimeError):
        w.step(np.array([0.0, 0.0]))
    w.load(scene(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="finite"):
        w.step(np.array([float("nan"), 0.0]))


def run(seed: int, sc: Scene, n: int = 30, laser: LaserConfig | None = None):
    w = World(laser=laser)
    w.load(sc, np.random.default_rng(seed))
    cmd_rng = np.random.default_rng(123)
    scans, states = [w.scans()], []
    for _ in range(n):
        states.append(w.step(np.array([cmd_rng.uniform(0, 2), cmd_rng.uniform(-4, 4)])))
        scans.append(w.scans())
    return np.stack(scans), states


def test_same_seed_same_scans_with_a_crowd():
    sc = crowd_scene()
    noisy = LaserConfig(dropout_prob=0.01)
    a, sa = run(7, sc, laser=noisy)
    b, sb = run(7, sc, laser=noisy)
    c, _ = run(8, sc, laser=noisy)
    np.testing.assert_array_equal(a, b)
    for x, y in zip(sa, sb, strict=True):
        np.testing.assert_array_equal(x.ped_pos, y.ped_pos)
        np.testing.assert_array_equal(x.pose, y.pose)
        assert x.nearest_pedestrian_m == y.nearest_pedestrian_m
    assert not np.array_equal(a, c)  # other noise
    assert np.all(np.isfinite(a)) and a.min() >= 0.1 and a.max() <= 10.0
    # The crowd moved and is seen: scans change from step to step even under noise.
    assert not np.allclose(sa[0].ped_pos, sa[-1].ped_pos)
    assert sa[-1].ped_active.all() and not sa[0].ped_active[3]  # a walk-in at 0.5 s


def test_pedestrians_seen_with_the_world_laser_match_cast_rays():
    sc = crowd_scene()
    w = World(laser=QUIET)
    w.load(sc, np.random.default_rng(0))
    shapes = np.array([PED_SHAPE_CODES[p.shape] for p in sc.pedestrians], dtype=np.int64)
    pk = PackedObstacles.from_static_map(w.static_map)
    for _ in range(10):
        s = w.step(np.array([0.3, 0.5]))
    walking = np.hypot(s.ped_vel[:, 0], s.ped_vel[:, 1]) > 0.01
    assert walking.sum() >= 6
    first = np.array([p.waypoints[0] for p in sc.pedestrians]) - [p.start for p in sc.pedestrians]
    heading = np.where(
        walking,
        np.arctan2(s.ped_vel[:, 1], s.ped_vel[:, 0]),
        np.arctan2(first[:, 1], first[:, 0]),  # not yet walking: toward the first waypoint
    )
    x, y, th = s.pose
    origin = (x + LX * math.cos(th), y + LX * math.sin(th))
    peds = (s.ped_pos, heading, s.ped_radius, shapes, s.ped_active)
    ref = cast_rays(pk, origin, th, QUIET.fov_rad, QUIET.n_beams, QUIET.range_max, peds)
    np.testing.assert_allclose(w.exact_scans()[1], ref, rtol=0, atol=1e-9)
    assert np.count_nonzero(ref < QUIET.range_max) > 100


def test_a_standing_pedestrian_keeps_its_heading():
    # A box walker heading +y from (2.3, 2) to (2.3, 3), then standing. Its body must stay
    # oriented along +y, not fall back to heading 0 (atan2 of a zero velocity).
    ped = PedestrianSpec(start=(2.3, 2.0), waypoints=((2.3, 3.0),), radius=0.3, shape="box")
    sc = scene(pedestrians=[ped], start=(2.0, 0.0, math.pi / 2))
    w = World(laser=QUIET)
    w.load(sc, np.random.default_rng(0))
    for _ in range(60):
        s = w.step(np.array([0.0, 0.0]))
    assert s.ped_vel.tolist() == [[0.0, 0.0]]  # standing
    assert s.ped_pos[0, 1] > 2.5
    pk = PackedObstacles.from_static_map(w.static_map)

    def seen_with(heading: float) -> np.ndarray:
        peds = (s.ped_pos, np.array([heading]), s.ped_radius, np.array([2]), np.array([True]))
        return cast_rays(pk, (2.0, LX), math.pi / 2, QUIET.fov_rad, 1081, QUIET.range_max, peds)

    np.testing.assert_allclose(w.exact_scans()[1], seen_with(math.pi / 2), rtol=0, atol=1e-12)
    assert np.abs(w.exact_scans()[1] - seen_with(0.0)).max() > 0.05


def test_pedestrian_body_faces_its_walking_direction_from_load():
    # Walking +y across the laser's view: the box's 1.6 r (across) side faces the laser, whose
    # origin is 6 m short of the box centre, so the centre beam reads 6 - 0.8 r.
    ped = PedestrianSpec(
        start=(LX + 6.0, 0.0), waypoints=((LX + 6.0, 9.0),), radius=0.3, shape="box"
    )
    w = World(laser=QUIET)
    w.load(scene(pedestrians=[ped]), np.random.default_rng(0))
    assert w.exact_scans()[0, 540] == pytest.approx(6.0 - 0.24, abs=1e-12)
    ped = ped.__class__(
        start=(LX + 6.0, 0.0), waypoints=((LX + 9.0, 0.0),), radius=0.3, shape="box"
    )
    w.load(scene(pedestrians=[ped]), np.random.default_rng(0))  # walking away: 1.2 r deep
    assert w.exact_scans()[0, 540] == pytest.approx(6.0 - 0.18, abs=1e-12)
