"""The Hokuyo UTM-30LX laser model: beam layout, exact casting and the range-noise model.

Noise model (:func:`apply_noise`, shared with the PyBullet world), beam by beam:

1. A beam with no return (exact range >= ``range_max``) reads exactly ``range_max``, no noise.
2. A return gets Gaussian noise of ``noise_std`` [m] (0 turns it off), then is clipped to
   [``range_min``, ``range_max``]. So a return closer than ``range_min`` - including the 0 the
   caster reports when the laser origin is inside an obstacle - reads ``range_min``. (The real
   sensor flags such beams with an error code; a policy sees the closest legal reading instead.)
3. With probability ``dropout_prob`` a beam is dropped (any beam, hit or not) and reads
   ``range_max``, as the real sensor does on dark or glancing surfaces.

Random numbers come only from the ``rng`` passed in: first ``size`` standard normals (only if
noise_std > 0), then ``size`` uniforms (only if dropout_prob > 0), whatever the ranges are, so a
seed gives the same draws in every scene.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from ssw.geometry.raycast import PackedObstacles, beam_angles, cast_scan

#: Largest configurable range: the UTM-30LX's rated 30 m.
SENSOR_RANGE_MAX_M = 30.0


@dataclass(frozen=True)
class LaserConfig:
    """Hokuyo UTM-30LX as the paper uses it (DESIGN.md §3)."""

    fov_rad: float = 1.5 * math.pi  # field of view, centred on the laser's x axis [rad]
    n_beams: int = 1081  # beams, evenly spaced over the FOV, ends included (0.25 deg)
    range_min: float = 0.1  # returns closer than this read range_min [m]
    range_max: float = 10.0  # no return / dropped beams read this [m]; at most 30 m
    noise_std: float = 0.01  # Gaussian range noise sigma [m]; 0 turns noise off
    dropout_prob: float = 0.001  # probability that a beam is dropped (reads range_max)
    frames_per_step: int = 2  # frames per control step (40 Hz laser at 20 Hz control)

    def __post_init__(self) -> None:
        def bad(name: str, msg: str) -> ValueError:
            return ValueError(f"LaserConfig.{name}: {msg}, got {getattr(self, name)!r}")

        for name in ("fov_rad", "range_min", "range_max", "noise_std", "dropout_prob"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise bad(name, "must be a finite number")
            object.__setattr__(self, name, float(v))  # the kernels take floats only
        for name in ("n_beams", "frames_per_step"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise bad(name, "must be an integer")
        if not 0.0 < self.fov_rad <= 2.0 * math.pi:
            raise bad("fov_rad", "must be in (0, 2 pi]")
        if self.n_beams < 2:
            raise bad("n_beams", "must be >= 2")
        if not self.range_min > 0.0:
            raise bad("range_min", "must be > 0")
        if not self.range_min < self.range_max <= SENSOR_RANGE_MAX_M:
            raise bad("range_max", f"must be in (range_min, {SENSOR_RANGE_MAX_M:g}]")
        if self.noise_std < 0.0:
            raise bad("noise_std", "must be >= 0")
        if not 0.0 <= self.dropout_prob <= 1.0:
            raise bad("dropout_prob", "must be in [0, 1]")
        if self.frames_per_step < 1:
            raise bad("frames_per_step", "must be >= 1")

    @property
    def angle_increment(self) -> float:
        """Angle between neighbouring beams [rad]."""
        return self.fov_rad / (self.n_beams - 1)

    def angles(self) -> np.ndarray:
        """(n_beams,) beam angles in the laser frame [rad], -fov/2 .. +fov/2."""
        return beam_angles(self.fov_rad, self.n_beams)


@njit(cache=True)
def _noise_kernel(exact, out, normals, uniforms, noise_std, dropout_prob, range_min, range_max):
    use_noise = normals.shape[0] > 0
    use_drop = uniforms.shape[0] > 0
    for i in range(exact.shape[0]):
        r = exact[i]
        if r >= range_max or (use_drop and uniforms[i] < dropout_prob):
            out[i] = range_max
            continue
        if use_noise:
            r += noise_std * normals[i]
        out[i] = min(max(r, range_min), range_max)


_EMPTY = np.zeros(0)


def apply_noise(ranges: np.ndarray, cfg: LaserConfig, rng: np.random.Generator) -> np.ndarray:
    """The noise model (module docstring) on exact ranges [m] of any shape -> float32 copy."""
    exact = np.ascontiguousarray(ranges, dtype=np.float64)
    size = exact.size
    normals = rng.standard_normal(size) if cfg.noise_std > 0.0 else _EMPTY
    uniforms = rng.random(size) if cfg.dropout_prob > 0.0 else _EMPTY
    out = np.empty(size, dtype=np.float32)
    _noise_kernel(
        exact.reshape(-1),
        out,
        normals,
        uniforms,
        float(cfg.noise_std),
        float(cfg.dropout_prob),
        float(cfg.range_min),
        float(cfg.range_max),
    )
    return out.reshape(exact.shape)


class Laser:
    """A laser mounted on a robot: exact casting into reusable buffers, then the noise model.

    ``mount_xy`` [m] and ``mount_yaw`` [rad] place the laser in the robot frame. The
    ``cast`` / ``add_noise`` pair allocates nothing per call (the hot path of ssw.sim2d.World).
    """

    def __init__(
        self, cfg: LaserConfig, mount_xy: Sequence[float] = (0.0, 0.0), mount_yaw: float = 0.0
    ) -> None:
        self.cfg = cfg
        self.mount_x = float(mount_xy[0])
        self.mount_y = float(mount_xy[1])
        self.mount_yaw = float(mount_yaw)
        ang = cfg.angles()
        self.angle_min = float(ang[0])
        self.angle_inc = cfg.angle_increment
        self.beam_cos = np.cos(ang)
        self.beam_sin = np.sin(ang)
        n, f = cfg.n_beams, cfg.frames_per_step
        self._normals = np.empty(f * n) if cfg.noise_std > 0.0 else _EMPTY
        self._uniforms = np.empty(f * n) if cfg.dropout_prob > 0.0 else _EMPTY

    def origin(self, x: float, y: float, theta: float) -> tuple[float, float, float]:
        """Laser origin (x [m], y [m], yaw [rad]) for the robot pose (x, y, theta)."""
        c, s = math.cos(theta), math.sin(theta)
        return (
            x + c * self.mount_x - s * self.mount_y,
            y + s * self.mount_x + c * self.mount_y,
            theta + self.mount_yaw,
        )

    def cast(
        self,
        out: np.ndarray,
        pose: Sequence[float],
        obstacles: PackedObstacles,
        ped_pos: np.ndarray,
        ped_heading: np.ndarray,
        ped_radius: np.ndarray,
        ped_shape: np.ndarray,
        ped_active: np.ndarray,
    ) -> None:
        """Exact ranges [m] from the robot ``pose`` (x, y, theta) into ``out`` (n_beams,)."""
        ox, oy, yaw = self.origin(pose[0], pose[1], pose[2])
        cast_scan(
            out,
            ox,
            oy,
            yaw,
            self.angle_min,
            self.angle_inc,
            self.beam_cos,
            self.beam_sin,
            self.cfg.range_max,
            obstacles.circles,
            obstacles.poly_verts,
            obstacles.poly_start,
            ped_pos,
            ped_heading,
            ped_radius,
            ped_shape,
            ped_active,
        )

    def add_noise(self, exact: np.ndarray, out: np.ndarray, rng: np.random.Generator) -> None:
        """The noise model on ``exact`` (frames_per_step, n_beams) float64 into ``out`` float32.

        Draws the same numbers as ``apply_noise(exact, cfg, rng)`` and gives the same result.
        """
        cfg = self.cfg
        if cfg.noise_std > 0.0:
            rng.standard_normal(out=self._normals)
        if cfg.dropout_prob > 0.0:
            rng.random(out=self._uniforms)
        _noise_kernel(
            exact.reshape(-1),
            out.reshape(-1),
            self._normals,
            self._uniforms,
            cfg.noise_std,
            cfg.dropout_prob,
            cfg.range_min,
            cfg.range_max,
        )
