"""The static mesh cut into tiles: the pieces cover the merged mesh exactly, each stays inside
its cell, and a tiled world scans and collides as the one-body world does."""

from __future__ import annotations

import numpy as np
import pytest

from ssw.bullet import BulletConfig, World
from ssw.bullet.statics import static_mesh, tile_mesh


def test_tiles_cover_the_mesh_exactly(kit):
    mesh = static_mesh(kit.mixed().obstacles, 5e-4)
    lo, hi = mesh.bounds[0, :2], mesh.bounds[1, :2]  # 10.15 x 6.1 m
    pieces = tile_mesh(mesh, 2.0)
    cells = np.ceil((hi - lo) / 2.0)
    assert cells.tolist() == [6.0, 4.0]
    assert len(pieces) == 18  # of 24 cells: empty cells make no piece
    assert sum(p.area for p in pieces) == pytest.approx(mesh.area, rel=1e-12)
    side = (hi - lo) / cells
    for p in pieces:  # every piece lies inside one cell (up to rounding)
        i = np.floor((p.bounds.mean(0)[:2] - lo) / side)
        assert np.all(p.bounds[0, :2] >= lo + i * side - 1e-9)
        assert np.all(p.bounds[1, :2] <= lo + (i + 1) * side + 1e-9)
    assert tile_mesh(mesh, 0.0) == [mesh]
    assert tile_mesh(mesh, 20.0) == [mesh]


def _scans(tile_m: float, kit, commands) -> tuple[np.ndarray, list]:
    with World(laser=kit.exact, config=BulletConfig(static_tile_m=tile_m)) as w:
        w.load(kit.mixed(), kit.rng())
        n_static = len(w.static.bodies)
        out = [w.exact_scans()]
        for cmd in commands:
            w.step(cmd)
            out.append(w.exact_scans())
        return np.concatenate(out), [n_static]


def test_tiled_world_scans_as_one_body(kit):
    commands = [(1.0, 0.5)] * 20 + [(0.5, -1.5)] * 20
    one, n1 = _scans(0.0, kit, commands)
    tiled, n2 = _scans(2.0, kit, commands)
    assert n1 == [1] and n2 == [18]
    diff = np.abs(tiled - one)
    # 82 frames x 1081 beams; only beams that graze a silhouette edge may differ (the cut
    # re-triangulates the faces the planes cross): measured 3 of 88,642.
    assert np.count_nonzero(diff > 1e-6) <= 10
    assert np.median(diff) == 0.0


def test_tiled_world_collides_with_obstacles(kit):
    with World(laser=kit.exact, config=BulletConfig(static_tile_m=2.0)) as w:
        w.load(kit.mixed(), kit.rng())
        assert len(w.static.bodies) == 18
        hit = None
        for _ in range(80):  # straight at the disc at (2, 1) r 0.4 (start heading 0.3 rad)
            s = w.step((1.0, 0.0))
            if s.collision:
                hit = s.collided_with
                break
        assert hit == "obstacle"
