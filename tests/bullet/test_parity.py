"""Parity with the 2D world (the evidence that the 3D world stands in for Gazebo).

- Static scans, noise off, same Scene and pose: median |range difference| <= 1 cm and 99th
  percentile <= 5 cm (the mixed scene and the three maps, 20 free poses each).
- Pedestrian bodies of every shape read as the 2D laser's shapes.
- A scripted 5 s drive ends within 5 cm / 3 degrees of the 2D world's pose.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.bullet.maps import load_map
from ssw.bullet.parity import SCRIPTS, drive_parity, free_poses, scan_parity
from ssw.scene import PedestrianSpec
from ssw.sim2d import World as World2D


@pytest.fixture(scope="module")
def world2d(kit):
    return World2D(laser=kit.exact)


@pytest.mark.parametrize("name", ["mixed", "map1", "map2", "map3"])
def test_static_scans_agree(world, world2d, kit, name):
    base = kit.mixed() if name == "mixed" else load_map(name)
    poses = free_poses(base, 20, seed=len(name))
    d = scan_parity(world, world2d, base, poses)
    assert world.state().pose == pytest.approx(poses[-1], abs=1e-5)  # the pose it was given
    assert d.shape == (20 * kit.exact.n_beams,)
    median, p99 = float(np.median(d)), float(np.percentile(d, 99))
    assert median <= 0.01, f"{name}: median |dr| {median:.4f} m"
    assert p99 <= 0.05, f"{name}: 99th percentile |dr| {p99:.4f} m"
    # the polygons that stand for discs are within 0.5 mm: the bulk agrees to the millimetre
    assert float(np.percentile(d, 90)) < 1e-3


@pytest.mark.parametrize("contact", ["sphere", "cylinder"])
def test_scripted_drive_ends_within_5cm_and_3deg(world, kit, contact):
    """Both tyre contacts (BulletConfig.wheel_contact; sphere is the world's default)."""
    from ssw.bullet import BulletConfig, World

    if contact == "cylinder":
        with World(laser=kit.exact, config=BulletConfig(wheel_contact="cylinder")) as w:
            _check_scripted_drive(w)
    else:
        assert world.cfg.wheel_contact == "sphere"
        _check_scripted_drive(world)


def _check_scripted_drive(world) -> None:
    script = SCRIPTS["mixed"]
    assert len(script) * 0.05 == pytest.approx(5.0)
    r = drive_parity(world, script, start=(1.0, -2.0, 0.5))
    assert world.state().t == pytest.approx(5.0)
    assert r.distance_m > 2.0  # it did drive
    assert r.dpos_m <= 0.05, f"end position differs by {r.dpos_m:.3f} m"
    assert r.dtheta_deg <= 3.0, f"end heading differs by {r.dtheta_deg:.2f} deg"
    assert not r.collision and not r.fault


def test_pedestrian_bodies_read_as_in_2d(world, world2d, kit):
    """Walking pedestrians of every body shape, the robot standing: same ranges to 2 mm."""
    shapes = ("circle", "ellipse", "box", "legs")
    peds = tuple(
        PedestrianSpec(
            start=(2.5 * math.cos(a), 2.5 * math.sin(a)),
            waypoints=((2.5 * math.cos(a + 2.0), 2.5 * math.sin(a + 2.0)),),
            radius=0.2 + 0.05 * (i % 3),
            pref_speed=0.6 + 0.2 * (i % 3),
            shape=shapes[i % 4],
            height=1.6,
        )
        for i, a in enumerate(np.linspace(-2.2, 2.2, 8))
    )
    scene = kit.empty().replace(pedestrians=peds)
    world.load(scene, kit.rng())
    world2d.load(scene, kit.rng())
    diffs, seen = [], 0
    for _ in range(20):
        s3, s2 = world.step((0.0, 0.0)), world2d.step((0.0, 0.0))
        assert np.array_equal(s3.ped_pos, s2.ped_pos)  # one crowd model, stepped alike
        e3, e2 = world.exact_scans(), world2d.exact_scans()
        seen += int((e2 < kit.exact.range_max).sum())
        diffs.append(np.abs(e3 - e2).ravel())
    d = np.concatenate(diffs)
    assert seen > 2000  # the pedestrians cover a good part of the scans
    assert float(np.median(d)) <= 0.01 and float(np.percentile(d, 99)) <= 0.05
    assert float(np.percentile(d, 95)) < 2e-3
