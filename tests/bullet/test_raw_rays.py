"""Ray results read through Bullet's C API (``ssw.bullet.raw_rays``): the same fractions and
scans as ``rayTestBatch``, and a clear refusal where the C API cannot be trusted."""

from __future__ import annotations

import math
import platform
import sys

import numpy as np
import pybullet as pb
import pytest

from ssw.bullet import BulletConfig, BulletWorldError, World
from ssw.bullet.raw_rays import MAX_RAYS, RawRays, elf_symbols
from ssw.scene import Scene

LINUX_X86 = sys.platform == "linux" and platform.machine() == "x86_64"
#: The C API path is asserted where the project's wheels are built: 64-bit Linux.
needs_c_api = pytest.mark.skipif(
    not LINUX_X86, reason="the C API path is built for 64-bit Linux wheels"
)


def crowded(kit) -> Scene:
    return kit.crossing(6, 1.0, 0.7, 0.3, 1.2)


@needs_c_api
def test_the_c_api_is_reached_for_direct_worlds(world, kit):
    """On the Linux wheel the project installs, every DIRECT world takes the C API path."""
    world.load(kit.empty(), kit.rng())
    assert world.lidar.ray_path == "C API"


@needs_c_api
def test_fractions_equal_raytestbatch_for_random_rays(world, kit):
    world.load(crowded(kit), kit.rng(0))
    for _ in range(5):
        world.step((0.5, 0.4))
    rays, why = RawRays.open(world.client)
    assert rays is not None, why
    rng = np.random.default_rng(1)
    n = 3000  # hits and misses on walls, boxes, discs, pedestrians, the floor and the robot
    frm = np.c_[rng.uniform(-6, 6, (n, 2)), rng.uniform(0.05, 2.0, n)]
    to = frm + np.c_[rng.uniform(-8, 8, (n, 2)), rng.uniform(-1.0, 1.0, n)]
    for mask in (-1, 1 << 9, 0):
        expect = np.array(
            [h[2] for h in pb.rayTestBatch(frm, to, collisionFilterMask=mask,
                                           physicsClientId=world.client)]
        )  # fmt: skip
        got = rays.fractions(frm, to, 1, mask)
        assert np.array_equal(got, expect)
        if mask == -1:
            assert 0.2 < np.mean(expect < 1.0) < 0.9  # the test sees both hits and misses
    with pytest.raises(ValueError, match="at most"):
        rays.fractions(np.zeros((MAX_RAYS + 1, 3)), np.ones((MAX_RAYS + 1, 3)), 1, -1)


@needs_c_api
def test_scans_identical_with_and_without_the_c_api(kit):
    scene = crowded(kit)
    worlds = [World(laser=kit.exact, config=BulletConfig(raw_rays=r)) for r in (True, False)]
    try:
        for w in worlds:
            w.load(scene, kit.rng(2))
        assert worlds[0].lidar.ray_path == "C API"
        assert worlds[1].lidar.ray_path == "rayTestBatch"
        for k in range(60):
            cmd = (0.7, 0.8 * math.sin(0.15 * k))
            states = [w.step(cmd) for w in worlds]
            assert np.array_equal(worlds[0].exact_scans(), worlds[1].exact_scans())
            assert np.array_equal(worlds[0].scans(), worlds[1].scans())  # same noise draws
        assert states[0].collision == states[1].collision
        assert worlds[0].lidar.recast_beams == worlds[1].lidar.recast_beams > 0
    finally:
        for w in worlds:
            w.close()


def test_refused_for_clients_it_cannot_trust():
    cid = pb.connect(pb.DIRECT)
    pb.disconnect(physicsClientId=cid)
    rays, why = RawRays.open(cid)  # its slot is empty now
    assert rays is None and why
    rays, why = RawRays.open(10**6)
    assert rays is None and why


@needs_c_api
def test_a_disconnected_client_raises_instead_of_reading_freed_memory():
    cid = pb.connect(pb.DIRECT)
    rays, why = RawRays.open(cid)
    assert rays is not None, why
    frm, to = np.zeros((4, 3)), np.ones((4, 3))
    assert rays.fractions(frm, to, 1, -1).shape == (4,)
    pb.disconnect(physicsClientId=cid)
    with pytest.raises(RuntimeError, match="no longer connected"):
        rays.fractions(frm, to, 1, -1)


def test_elf_reader_rejects_other_files_and_config_checks_the_flag(tmp_path):
    bad = tmp_path / "not_elf.so"
    bad.write_bytes(b"MZ" + bytes(200))
    with pytest.raises(OSError, match="not an ELF64"):
        elf_symbols(str(bad), ("x",))
    with pytest.raises(BulletWorldError, match="raw_rays"):
        BulletConfig(raw_rays="yes")
