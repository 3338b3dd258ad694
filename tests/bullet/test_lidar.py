"""The emulated Hokuyo: analytic ranges, max range on no return, no self-hits, the laser link's
pose (tilt included), frame timing, and the 2D laser's noise model."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from ssw.bullet import World
from ssw.scene import RobotSpec, Scene, Wall
from ssw.sim2d import LaserConfig, apply_noise
from ssw.sim2d import World as World2D

EXACT = LaserConfig(noise_std=0.0, dropout_prob=0.0)
LASER_X = 0.12  # laser focal point ahead of base_link [m]


def wall_ahead(d: float = 2.0) -> Scene:
    return Scene(
        robot=RobotSpec((0.0, 0.0, 0.0), (1.0, 0.0)),
        obstacles=(Wall((d, -5.0), (d, 5.0), 0.0, 1.0),),
        bounds=(-10.0, -10.0, 10.0, 10.0),
        name="wall",
    )


def test_wall_two_metres_ahead(world, kit):
    world.load(wall_ahead(2.0), kit.rng())
    scan = world.exact_scans()
    ang = EXACT.angles()
    centre = EXACT.n_beams // 2
    assert ang[centre] == 0.0
    assert scan[0, centre] == pytest.approx(2.0 - LASER_X, abs=1e-6)
    near = np.abs(ang) < math.radians(20)
    assert scan[0, near] == pytest.approx((2.0 - LASER_X) / np.cos(ang[near]), abs=1e-6)
    # the wall ends at y = +-5: beams beyond atan(5 / 1.88) and all rear beams see nothing
    far = np.abs(ang) > math.atan2(5.0, 2.0 - LASER_X) + 0.01
    assert np.all(scan[0, far] == EXACT.range_max)
    assert np.array_equal(scan[0], scan[1])  # both frames at the start pose after load


def test_nothing_in_range_reads_max_and_robot_never_sees_itself(world, kit):
    world.load(kit.empty(), kit.rng())
    assert np.all(world.exact_scans() == EXACT.range_max)
    world.load(wall_ahead(10.5), kit.rng())  # 10.38 m from the laser: beyond range
    assert np.all(world.exact_scans() == EXACT.range_max)


def test_rays_follow_the_laser_link_when_the_robot_tilts(world, kit):
    world.load(wall_ahead(2.0), kit.rng())
    pitch = 0.1  # nose down: the beams dip toward the floor but still meet the 1 m wall
    body = world.body
    pos, orn = pb.getBasePositionAndOrientation(body.body, physicsClientId=world.client)
    q = pb.getQuaternionFromEuler((0.0, pitch, 0.0))
    pb.resetBasePositionAndOrientation(body.body, pos, q, physicsClientId=world.client)
    _, _, p, R = body.read()  # base_link's pose (PyBullet's base frame is the inertial one)
    assert R[2, 0] < -0.05  # its x axis points down
    out = np.empty(EXACT.n_beams)
    world.lidar.cast(out, p, R)
    laser = p + R @ np.array([LASER_X, 0.0, 0.2365])
    assert out[EXACT.n_beams // 2] == pytest.approx((2.0 - laser[0]) / R[0, 0], abs=1e-5)


def test_frames_at_mid_step_and_end_of_step(world, kit):
    world.load(kit.empty(), kit.rng())
    for _ in range(20):
        state = world.step((1.0, 0.0))
    poses = world.scan_poses()
    assert poses[1] == pytest.approx(state.pose, abs=1e-9)
    # at 1 m/s the two frames are 0.025 m apart (within the drive's tracking error)
    assert poses[1, 0] - poses[0, 0] == pytest.approx(0.025, abs=0.003)


def test_same_noise_model_and_draws_as_the_2d_laser(kit):
    cfg = LaserConfig(noise_std=0.01, dropout_prob=0.05)
    scene = kit.mixed()
    w3 = World(laser=cfg)
    w2 = World2D(laser=cfg)
    try:
        w3.load(scene, kit.rng(7))
        w2.load(scene, kit.rng(7))
        s3, s2 = w3.scans(), w2.scans()
        assert s3.dtype == np.float32 and s3.shape == (2, 1081)
        assert np.array_equal(s3, apply_noise(w3.exact_scans(), cfg, kit.rng(7)))
        # same draws: the same beams drop out in both worlds, and the noise is the same
        drop3 = (s3 == cfg.range_max) & (w3.exact_scans() < cfg.range_max)
        drop2 = (s2 == cfg.range_max) & (w2.exact_scans() < cfg.range_max)
        assert drop3.sum() > 50 and np.array_equal(drop3, drop2)
        both = (w3.exact_scans() < cfg.range_max) & ~drop3
        noise3 = s3[both] - w3.exact_scans()[both]
        noise2 = s2[both] - w2.exact_scans()[both]
        assert np.abs(noise3 - noise2).max() < 1e-3  # differ only by the exact ranges (< 1 mm)
        assert np.std(noise3) == pytest.approx(0.01, rel=0.1)
    finally:
        w3.close()


def test_rays_start_outside_every_robot_bounding_box_they_could_meet(world, kit):
    """The speed rule: no beam enters the robot's broadphase boxes (PyBullet filters by
    collision mask only after the narrow phase)."""
    world.load(kit.empty(), kit.rng())
    c, b = world.client, world.body.body
    _, _, p, R = world.body.read()
    laser = p + R @ np.array([LASER_X, 0.0, 0.2365])
    start = world.lidar.start_m
    assert 0.07 < start < EXACT.range_min
    for link in range(-1, pb.getNumJoints(b, physicsClientId=c)):
        lo, hi = (np.array(v) for v in pb.getAABB(b, link, physicsClientId=c))
        if lo[2] <= laser[2] <= hi[2]:  # only the laser mount's box reaches the plane
            name = pb.getJointInfo(b, link, physicsClientId=c)[1].decode()
            assert name == "laser_mount_joint"
            corners = [(x, y) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])]
            assert max(math.hypot(x - laser[0], y - laser[1]) for x, y in corners) < start


def test_rays_shortened_from_the_previous_frame_give_the_full_rays_ranges(kit):
    """``ray_predict``: a beam cast first only as far as the previous frame reached, and again
    over the rest when that returns nothing, reads what one full ray reads - while driving,
    spinning, with pedestrians crossing in front of far walls (beams that jump from near to
    far must be cast twice) and after a reload."""
    from ssw.bullet import BulletConfig

    scene = kit.crossing(4, 1.5, 0.8, 0.25, 1.4)
    worlds = [World(laser=EXACT, config=BulletConfig(ray_predict=p)) for p in (True, False)]
    try:
        for w in worlds:
            w.load(scene, kit.rng(3))
        assert np.array_equal(worlds[0].exact_scans(), worlds[1].exact_scans())
        worst = 0.0
        for k in range(120):
            if k == 60:
                for w in worlds:
                    w.load(scene, kit.rng(4))
            cmd = (0.6, 3.5) if 20 <= k < 35 else (0.8, 0.6 * math.sin(0.2 * k))
            for w in worlds:
                w.step(cmd)
            a, b = worlds[0].exact_scans(), worlds[1].exact_scans()
            worst = max(worst, float(np.abs(a - b).max()))
        assert worst < 1e-9
        assert worlds[0].lidar.recast_beams > 0  # the second rays were needed, and agree
        assert worlds[1].lidar.recast_beams == 0
    finally:
        for w in worlds:
            w.close()
