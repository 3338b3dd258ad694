"""Resample any planar scanner's scan to the policy's beam layout (the UTM-30LX's by default).

Input is a ``sensor_msgs/LaserScan``-shaped scan (angle_min, angle_max, angle_increment,
range_min, range_max, ranges). Treatment of special values, following ROS REP 117:

- ``+inf`` (no return within range) and ``NaN`` (invalid / missing) read the policy's maximum
  range, as a dropped beam does in the simulator;
- ``-inf`` (too close to measure) and finite values below the scanner's ``range_min`` read the
  policy's minimum range, as a too-close return does in the simulator (``below_min="max"``
  treats them as invalid instead, for scanners that report errors as small values);
- finite values above the scanner's ``range_max`` read the policy's maximum range.

Resampling: each target beam angle is intersected with the polyline through the two
neighbouring source returns, which reproduces a straight wall exactly whatever the two
scanners' resolutions; across a depth jump (the two returns differ by more than
``jump_m + jump_frac * r``) the nearer return is taken, so thin objects are never dropped in
favour of the background. Target angles outside the source's field of view read the maximum
range (no return). A ``yaw_offset_rad`` turns a scanner mounted off the robot's x axis. A
full-circle scanner (span + one increment >= 2 pi) wraps around; a last beam that repeats the
first one (some drivers publish n + 1 beams over 360 deg) is dropped.

The source must be mounted where the policy's laser was (ssw.robot's ``laser_xyz``): only the
yaw is corrected, not a translation of the origin.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

log = logging.getLogger(__name__)


class ScanError(ValueError):
    """A scan that cannot be used (inconsistent geometry)."""


@dataclass(frozen=True)
class BeamLayout:
    """The beam layout a policy was trained on (defaults: Hokuyo UTM-30LX as in ssw.sim2d)."""

    fov_rad: float = 1.5 * math.pi
    """Field of view, centred on the laser's x axis [rad]."""
    n_beams: int = 1081
    """Beams evenly spaced over the FOV, both ends included."""
    range_min: float = 0.1
    """Too-close returns read this [m] (the simulator's range_min)."""
    range_max: float = 10.0
    """No-return beams read this [m] (the simulator's range_max)."""

    def __post_init__(self) -> None:
        if not (0.0 < self.fov_rad <= 2.0 * math.pi and self.n_beams >= 2):
            raise ValueError(
                f"BeamLayout: need 0 < fov_rad <= 2 pi and n_beams >= 2, "
                f"got {self.fov_rad}, {self.n_beams}"
            )
        if not 0.0 < self.range_min < self.range_max:
            raise ValueError(
                f"BeamLayout: need 0 < range_min < range_max, got {self.range_min}, {self.range_max}"
            )

    @classmethod
    def from_laser(cls, laser: Any) -> BeamLayout:
        """The layout of an ``ssw.sim2d.LaserConfig`` (what a policy was trained on)."""
        return cls(
            float(laser.fov_rad), int(laser.n_beams), float(laser.range_min), float(laser.range_max)
        )

    def angles(self) -> np.ndarray:
        """(n_beams,) beam angles [rad], -fov/2 .. +fov/2 (the simulator's formula, bit for bit)."""
        inc = self.fov_rad / (self.n_beams - 1)
        return -0.5 * self.fov_rad + inc * np.arange(self.n_beams, dtype=np.float64)


@dataclass(frozen=True)
class ScanMsg:
    """The fields of sensor_msgs/LaserScan that matter here (angles [rad], ranges [m])."""

    angle_min: float
    angle_max: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: Sequence[float] | np.ndarray

    @classmethod
    def from_ros(cls, msg: Any) -> ScanMsg:
        """From a ``sensor_msgs/LaserScan`` (or anything with its field names)."""
        return cls(
            float(msg.angle_min),
            float(msg.angle_max),
            float(msg.angle_increment),
            float(msg.range_min),
            float(msg.range_max),
            np.asarray(msg.ranges, dtype=float),
        )


class ScanAdapter:
    """Turns ScanMsg-shaped scans into ``layout.n_beams`` ranges at ``layout.angles()``.

    Args:
        layout: the policy's beam layout (default: the UTM-30LX of ssw.sim2d).
        yaw_offset_rad: yaw of the scanner in the robot frame [rad] (0: looking forward).
        below_min: "min" (finite values below the scanner's range_min and -inf read the
            layout's range_min: too close) or "max" (they read range_max: invalid).
        jump_m, jump_frac: a depth jump between two neighbouring source returns is
            |r0 - r1| > jump_m + jump_frac * min(r0, r1) [m]; across it the nearer is taken.
    """

    def __init__(
        self,
        layout: BeamLayout | None = None,
        yaw_offset_rad: float = 0.0,
        below_min: str = "min",
        jump_m: float = 0.15,
        jump_frac: float = 0.05,
    ) -> None:
        if below_min not in ("min", "max"):
            raise ValueError(f"below_min must be 'min' or 'max', got {below_min!r}")
        self.layout = layout or BeamLayout()
        self.yaw_offset_rad = yaw_offset_rad
        self.below_min = below_min
        self.jump_m = jump_m
        self.jump_frac = jump_frac
        self._target = self.layout.angles()
        self._cache_key: tuple | None = None
        self._cache: tuple[np.ndarray, ...] = ()

    def _geometry(self, scan: ScanMsg, n: int) -> tuple[np.ndarray, ...]:
        """Source-beam indices and weights per target beam; cached per scanner geometry."""
        key = (scan.angle_min, scan.angle_increment, n)
        if key == self._cache_key:
            return self._cache
        inc = scan.angle_increment
        if not (math.isfinite(inc) and inc != 0.0 and math.isfinite(scan.angle_min)):
            raise ScanError(
                f"angle_min and angle_increment must be finite and the increment non-zero, "
                f"got {scan.angle_min}, {inc}"
            )
        if abs(n * inc) > 2 * math.pi + 1.5 * abs(inc):
            raise ScanError(f"{n} beams of {inc} rad span more than a full circle")
        end = scan.angle_min + (n - 1) * inc
        if math.isfinite(scan.angle_max) and abs(end - scan.angle_max) > 1.5 * abs(inc):
            # Some drivers publish a sloppy angle_max; the beams are placed by angle_min +
            # i * angle_increment as sensor_msgs/LaserScan defines.
            log.warning(
                "scan: angle_max %.4f does not match angle_min + (n - 1) * increment = %.4f; "
                "using the increment",
                scan.angle_max,
                end,
            )
        src = scan.angle_min + inc * np.arange(n) + self.yaw_offset_rad
        if inc < 0:  # scanner spinning clockwise: put angles in increasing order
            order = np.arange(n)[::-1]
            src = src[::-1]
        else:
            order = np.arange(n)
        full_circle = (src[-1] - src[0]) + abs(inc) >= 2 * math.pi - 1e-6
        if full_circle:
            # Drop trailing beams that repeat the first one a full turn later.
            keep = src < src[0] + 2 * math.pi - 0.5 * abs(inc)
            src, order = src[keep], order[keep]
        # Express target angles in the source's angular frame, unwrapped near the source span.
        tgt = self._target.copy()
        centre = 0.5 * (src[0] + src[-1])
        tgt = centre + np.angle(np.exp(1j * (tgt - centre)))
        if full_circle:
            # Wrap: append the first beam after the last so every angle has two neighbours.
            src = np.append(src, src[0] + 2 * math.pi)
            order = np.append(order, order[0])
            tgt = src[0] + np.mod(tgt - src[0], 2 * math.pi)
        hi = np.searchsorted(src, tgt, side="left")
        inside = (tgt >= src[0] - 1e-9) & (tgt <= src[-1] + 1e-9)
        hi = np.clip(hi, 1, len(src) - 1)
        lo = hi - 1
        exact_lo = np.abs(tgt - src[lo]) <= 1e-9
        exact_hi = np.abs(tgt - src[hi]) <= 1e-9
        # Sines of the polyline intersection (see __call__), fixed per geometry.
        s0 = np.sin(tgt - src[lo])
        s1 = np.sin(src[hi] - tgt)
        s01 = np.sin(src[hi] - src[lo])
        self._cache_key = key
        self._cache = (order[lo], order[hi], s0, s1, s01, inside, exact_lo, exact_hi)
        return self._cache

    def clean(self, scan: ScanMsg) -> np.ndarray:
        """Source ranges with special values mapped per the module doc (policy's [min, max])."""
        r = np.asarray(scan.ranges, dtype=float).copy()
        lay = self.layout
        too_close = (r == -np.inf) | (np.isfinite(r) & (r < scan.range_min))
        no_return = np.isnan(r) | (r == np.inf) | (np.isfinite(r) & (r > scan.range_max))
        r[no_return] = lay.range_max
        r[too_close] = lay.range_min if self.below_min == "min" else lay.range_max
        return np.clip(r, lay.range_min, lay.range_max)

    def __call__(self, scan: ScanMsg) -> np.ndarray:
        """(layout.n_beams,) float32 ranges [m] in [range_min, range_max] of the layout."""
        r = self.clean(scan)
        n = len(r)
        if n < 2:
            raise ScanError(f"a scan needs at least 2 beams, got {n}")
        i_lo, i_hi, s0, s1, s01, inside, ex_lo, ex_hi = self._geometry(scan, n)
        r0, r1 = r[i_lo], r[i_hi]
        max_r = self.layout.range_max
        # Polyline intersection: the target ray at angle t against the segment between the
        # returns (a0, r0) and (a1, r1): r = r0 r1 sin(a1 - a0) / (r0 sin(t - a0) + r1 sin(a1 - t)).
        denom = r0 * s0 + r1 * s1
        with np.errstate(divide="ignore", invalid="ignore"):
            interp = r0 * r1 * s01 / denom
        jump = np.abs(r0 - r1) > self.jump_m + self.jump_frac * np.minimum(r0, r1)
        no_ret = (r0 >= max_r) | (r1 >= max_r)
        out = np.where(jump | no_ret | ~np.isfinite(interp), np.minimum(r0, r1), interp)
        out = np.where(ex_lo, r0, np.where(ex_hi, r1, out))
        out = np.where(inside, out, max_r)
        return np.clip(out, self.layout.range_min, max_r).astype(np.float32)
