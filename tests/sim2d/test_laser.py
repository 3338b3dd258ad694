"""The UTM-30LX model: beam layout, range_min clipping, noise statistics, dropouts, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.geometry.raycast import PackedObstacles, empty_pedestrians
from ssw.geometry.shapes import StaticMap
from ssw.scene import Circle
from ssw.sim2d import Laser, LaserConfig, apply_noise

QUIET = LaserConfig(noise_std=0.0, dropout_prob=0.0)


def test_default_config_is_the_utm30lx():
    cfg = LaserConfig()
    ang = cfg.angles()
    assert ang.shape == (1081,)
    assert ang[0] == pytest.approx(-0.75 * math.pi, abs=1e-15)
    assert ang[-1] == pytest.approx(0.75 * math.pi, abs=1e-12)
    np.testing.assert_allclose(np.diff(ang), math.radians(0.25), rtol=0, atol=1e-14)
    assert ang[540] == pytest.approx(0.0, abs=1e-15)
    assert (cfg.range_min, cfg.range_max, cfg.noise_std) == (0.1, 10.0, 0.01)
    assert cfg.frames_per_step == 2
    assert LaserConfig(range_max=30.0).range_max == 30.0


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"range_max": 30.5}, "range_max"),
        ({"range_min": 0.0}, "range_min"),
        ({"range_min": 5.0, "range_max": 4.0}, "range_max"),
        ({"noise_std": -0.1}, "noise_std"),
        ({"dropout_prob": 1.5}, "dropout_prob"),
        ({"n_beams": 1}, "n_beams"),
        ({"fov_rad": 7.0}, "fov_rad"),
        ({"frames_per_step": 0}, "frames_per_step"),
        ({"noise_std": float("nan")}, "noise_std"),
    ],
)
def test_invalid_config_names_the_field(kw, field):
    with pytest.raises(ValueError, match=f"LaserConfig.{field}"):
        LaserConfig(**kw)


def test_returns_closer_than_range_min_read_range_min():
    exact = np.array([0.0, 0.03, 0.0999, 0.1, 0.5, 9.99, 10.0])
    out = apply_noise(exact, QUIET, np.random.default_rng(0))
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, np.float32([0.1, 0.1, 0.1, 0.1, 0.5, 9.99, 10.0]))


def test_laser_inside_an_obstacle_reads_range_min_everywhere():
    pk = PackedObstacles.from_static_map(StaticMap.from_obstacles([Circle((0.1, 0.0), 0.5)]))
    laser = Laser(QUIET)
    exact = np.empty((1, 1081))
    laser.cast(exact[0], (0.0, 0.0, 0.0), pk, *empty_pedestrians())
    out = apply_noise(exact, QUIET, np.random.default_rng(0))
    assert np.all(out == np.float32(0.1))


def test_a_near_disc_reads_range_min_on_the_close_beams():
    # Disc 0.08 m ahead of the laser (surface at 0.03 m): the centre beam reads range_min.
    pk = PackedObstacles.from_static_map(StaticMap.from_obstacles([Circle((0.13, 0.0), 0.1)]))
    exact = np.empty(1081)
    Laser(QUIET).cast(exact, (0.0, 0.0, 0.0), pk, *empty_pedestrians())
    assert exact[540] == pytest.approx(0.03, abs=1e-12)
    assert apply_noise(exact, QUIET, np.random.default_rng(0))[540] == np.float32(0.1)


def test_noise_statistics():
    cfg = LaserConfig(noise_std=0.01, dropout_prob=0.0)
    exact = np.full(200_000, 5.0)
    out = apply_noise(exact, cfg, np.random.default_rng(1)).astype(np.float64)
    err = out - 5.0
    assert abs(err.std() - 0.01) < 0.001  # sigma within 10 %
    assert abs(err.mean()) < 5 * 0.01 / math.sqrt(len(err))


def test_noise_is_clipped_and_no_return_beams_stay_exact():
    cfg = LaserConfig(noise_std=0.05, dropout_prob=0.0)
    exact = np.concatenate([np.full(5000, 9.99), np.full(5000, 0.11), np.full(5000, 10.0)])
    out = apply_noise(exact, cfg, np.random.default_rng(2))
    assert out.max() == np.float32(10.0) and out.min() == np.float32(0.1)
    assert np.any(out[:5000] == np.float32(10.0))  # noise pushed some past range_max: clipped
    assert np.any(out[5000:10000] == np.float32(0.1))
    assert np.all(out[10000:] == np.float32(10.0))  # no return: exactly range_max, no noise


def test_noise_off_leaves_returns_exact():
    exact = np.linspace(0.2, 9.0, 1081)
    out = apply_noise(exact, QUIET, np.random.default_rng(3))
    np.testing.assert_array_equal(out, exact.astype(np.float32))


def test_dropout_fraction():
    p = 0.1
    cfg = LaserConfig(noise_std=0.0, dropout_prob=p)
    n = 100_000
    out = apply_noise(np.full(n, 3.0), cfg, np.random.default_rng(4))
    dropped = np.count_nonzero(out == np.float32(10.0))
    assert np.all((out == np.float32(3.0)) | (out == np.float32(10.0)))
    assert abs(dropped / n - p) < 4 * math.sqrt(p * (1 - p) / n)


def test_same_seed_same_noise_and_laser_matches_apply_noise():
    cfg = LaserConfig(noise_std=0.02, dropout_prob=0.05)
    exact = np.random.default_rng(9).uniform(0.0, 12.0, (2, 1081))
    a = apply_noise(exact, cfg, np.random.default_rng(5))
    b = apply_noise(exact, cfg, np.random.default_rng(5))
    c = apply_noise(exact, cfg, np.random.default_rng(6))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    out = np.empty((2, 1081), dtype=np.float32)
    Laser(cfg).add_noise(exact, out, np.random.default_rng(5))
    np.testing.assert_array_equal(out, a)


def test_mount_offset_moves_the_origin():
    laser = Laser(QUIET, mount_xy=(0.12, 0.0), mount_yaw=0.0)
    ox, oy, yaw = laser.origin(1.0, 2.0, math.pi / 2)
    assert (ox, oy, yaw) == pytest.approx((1.0, 2.12, math.pi / 2), abs=1e-15)
