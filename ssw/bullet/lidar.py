"""The Hokuyo UTM-30LX in PyBullet: one ``rayTestBatch`` per frame from the laser link's pose.

The batch is Bullet's raycast-batch command, the one ``pybullet.rayTestBatch`` submits; by
default (``raw``) it is submitted and read through Bullet's C API (``ssw.bullet.raw_rays``),
which skips the ~13k Python objects ``rayTestBatch`` returns per scan: the same ranges, bit
for bit, a fifth less time per scan. Where that path is not available (not a DIRECT client,
another pybullet build) ``rayTestBatch`` itself is called; ``Hokuyo.ray_path`` says which.

The beams are the 2D laser's (``LaserConfig.angles()``: n_beams over the FOV, ends included),
in the plane of the laser frame, from its origin out to ``range_max``, placed at the laser
link's current world pose (tilt included). The rays are computed here in world coordinates:
PyBullet's own local-frame option (``parentObjectUniqueId``) costs 0.37 ms more per batch.

The robot never sees itself: each ray starts ``start_m`` out from the focal point, outside
the broadphase boxes of the robot's shapes that the laser plane cuts (the Jackal: its laser
mount box, 0.06 m square, grown by Bullet's 0.02 m pad: 0.071 m; start 0.076 m), and rays test
only the collision groups of static obstacles and pedestrians, which skips the floor and the
robot. Two mechanisms do that: rayTestBatch's ``collisionFilterMask`` (applied only after the
narrow phase: it filters results, saves no work), and, the one that saves the work, the
bodies' own masks: only static obstacles and pedestrians carry ``GROUP_RAY`` in their mask, so
Bullet culls the robot's links and the floor before any narrow-phase test
(``ssw.bullet.jackal.GROUP_RAY``). Starting outside the robot's boxes mattered before that
(every ray starting inside one paid a GJK test against it: 0.5 ms per scan when all did).
Nothing can lie closer than ``start_m`` (< range_min) to the focal point without overlapping
the robot first (the chassis front is 0.09 m ahead of it). A beam that hits nothing reads
exactly ``range_max``. The exact ranges then go through the 2D laser's noise model
(``ssw.sim2d.laser.apply_noise``), so both worlds share one noise model.

Rays shortened from the previous frame (``predict``). Bullet's ray test has no early out: a
ray walks the mesh's bounding-volume tree over its whole length, also past its first hit. So
each beam is first cast only as far as the previous frame says it can reach (the largest
previous range of the beams around it, the yaw change since then taken out, plus the
distance the laser moved and a margin for moving pedestrians). A beam that hits within its
short ray has found its closest hit (any nearer surface would lie on the short ray too); only
the beams that return nothing are cast again, over the rest of their length (starting a
millimetre before the short end, so a surface exactly at the cut is not lost between the two
rays). The result is the one full ray gives, however good or bad the prediction; the
prediction only decides how much is saved (measured with 12 pedestrians and 20 obstacles:
20 % of a scan with a perfect prediction).
"""

from __future__ import annotations

import gc
import math
from operator import itemgetter

import numpy as np
import pybullet as pb
from numba import njit

from ssw.bullet.jackal import GROUP_PEDESTRIAN, GROUP_STATIC
from ssw.bullet.raw_rays import RawRays
from ssw.sim2d.laser import LaserConfig

#: Collision groups a laser ray can hit.
RAY_MASK = GROUP_STATIC | GROUP_PEDESTRIAN
_FRACTION = itemgetter(2)
#: The second ray of a beam starts this far before the end of its first one [m].
_OVERLAP_M = 1e-3
#: Predicted reach = previous range + laser displacement + this [m] (pedestrians walk <= 2 m/s:
#: 5 cm per 40 Hz frame; a beam whose prediction falls short is only cast again).
_MARGIN_M = 0.2
#: Beams either side of the yaw-shifted previous beam whose ranges bound the prediction.
_WINDOW = 2
#: Larger yaw changes between frames [rad] (a reset, a teleport) cast full rays.
_MAX_DYAW = 0.5


def _cast_fractions(client: int, threads: int, frm: np.ndarray, to: np.ndarray) -> np.ndarray:
    """Hit fractions (n,) of one rayTestBatch (1.0 exactly: no hit)."""
    # The batch comes back as n tuples of tuples (~13k short-lived objects for a full scan);
    # with the cyclic GC on, they trigger collections that scan every live object in the
    # process. Nothing here makes a cycle, so the GC is paused for the call.
    gc_on = gc.isenabled()
    gc.disable()
    try:
        hits = pb.rayTestBatch(
            frm, to, numThreads=threads, collisionFilterMask=RAY_MASK, physicsClientId=client
        )
        frac = np.fromiter(map(_FRACTION, hits), dtype=np.float64, count=len(hits))
        del hits
    finally:
        if gc_on:
            gc.enable()
    return frac


@njit(cache=True)
def _ray_ends(frm, to, wdirs, reach, dirs, R, o, start, prev, lo, hi, add, range_max):
    """One frame's rays in world coordinates, in one pass (numpy took 3x as long: ~85 us).

    wdirs = dirs @ R.T (unit beam directions in the world); frm = o + start * wdirs; reach =
    how far each beam is cast first [m]: with ``prev`` (the previous frame's ranges, (n,))
    the largest of prev[i + lo .. i + hi] (beams beyond the FOV: range_max) + ``add``, at most
    range_max; without (``prev`` of length 0) range_max; to = o + reach * wdirs.
    """
    n = dirs.shape[0]
    have = prev.shape[0] == n
    for i in range(n):
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        wx = R[0, 0] * dx + R[0, 1] * dy + R[0, 2] * dz
        wy = R[1, 0] * dx + R[1, 1] * dy + R[1, 2] * dz
        wz = R[2, 0] * dx + R[2, 1] * dy + R[2, 2] * dz
        wdirs[i, 0], wdirs[i, 1], wdirs[i, 2] = wx, wy, wz
        frm[i, 0], frm[i, 1], frm[i, 2] = o[0] + start * wx, o[1] + start * wy, o[2] + start * wz
        r = range_max
        if have:
            m = -1.0
            for k in range(lo, hi + 1):
                j = i + k
                v = prev[j] if 0 <= j < n else range_max
                if v > m:
                    m = v
            r = min(m + add, range_max)
        reach[i] = r
        to[i, 0], to[i, 1], to[i, 2] = o[0] + r * wx, o[1] + r * wy, o[2] + r * wz


class Hokuyo:
    """Casts exact (noise-free) scans for a laser fixed to a robot body."""

    def __init__(
        self,
        client: int,
        cfg: LaserConfig,
        laser_in_base: np.ndarray,
        start_m: float,
        threads: int = 1,
        predict: bool = True,
        raw: bool = True,
    ) -> None:
        """``laser_in_base``: (4, 4) laser frame in the robot's base_link frame; ``start_m``:
        where rays start, out from the focal point [m] (below ``cfg.range_min``);
        ``predict``: shorten the rays from the previous frame (same ranges, less work);
        ``raw``: read the results through Bullet's C API where it is reachable
        (``ssw.bullet.raw_rays``; the same ranges, no Python tuples), else ``rayTestBatch``."""
        if not 0.0 <= start_m < cfg.range_min:
            raise ValueError(f"ray start {start_m} m must lie in [0, range_min)")
        self.client = client
        self.cfg = cfg
        self.threads = int(threads)
        self.start_m = float(start_m)
        ang = cfg.angles()
        self._range = float(cfg.range_max)
        # Unit beam directions in base_link axes, (n, 3).
        R = laser_in_base[:3, :3]
        dirs = np.c_[np.cos(ang), np.sin(ang), np.zeros(len(ang))] @ R.T
        self._dirs = dirs
        self._origin = laser_in_base[:3, 3].copy()
        self._from = np.empty_like(dirs)
        self._to = np.empty_like(dirs)
        self._wdirs = np.empty_like(dirs)
        self._reach = np.empty(len(dirs))
        self._no_prev = np.empty(0)
        self.predict = bool(predict)
        self._inc = float(ang[1] - ang[0]) if len(ang) > 1 else 1.0
        self._prev: np.ndarray | None = None  # exact ranges of the previous frame [m]
        self._prev_o = np.zeros(3)
        self._prev_yaw = 0.0
        #: Beams cast a second time since construction (a measure of the prediction).
        self.recast_beams = 0
        self._raw: RawRays | None = None
        #: How the rays are cast: 'C API' or 'rayTestBatch' (with the reason when raw failed).
        self.ray_path = "rayTestBatch"
        if raw:
            self._raw, why = RawRays.open(client)
            self.ray_path = "C API" if self._raw is not None else f"rayTestBatch ({why})"

    def _fractions(self, frm: np.ndarray, to: np.ndarray) -> np.ndarray:
        """Hit fractions (n,) of one batch of rays (1.0 exactly: no hit)."""
        if self._raw is not None:
            return self._raw.fractions(frm, to, self.threads, RAY_MASK)
        return _cast_fractions(self.client, self.threads, frm, to)

    def forget(self) -> None:
        """Drop the previous frame (the robot was placed anew): the next frame casts full rays."""
        self._prev = None

    def origin(self, base_pos: np.ndarray, base_R: np.ndarray) -> np.ndarray:
        """World position (3,) of the laser's focal point for a base_link pose."""
        return base_pos + base_R @ self._origin

    def cast(self, out: np.ndarray, base_pos: np.ndarray, base_R: np.ndarray) -> None:
        """Exact ranges [m] of one frame into ``out`` (n_beams,) float64, for the base_link
        pose (position (3,), rotation (3, 3)) in the world."""
        o = self.origin(base_pos, base_R)
        yaw = math.atan2(base_R[1, 0], base_R[0, 0])
        prev, lo, hi, add = self._prediction(o, yaw)
        reach = self._reach
        _ray_ends(
            self._from, self._to, self._wdirs, reach, self._dirs, np.ascontiguousarray(base_R),
            o, self.start_m, prev, lo, hi, add, self._range,
        )  # fmt: skip
        frac = self._fractions(self._from, self._to)
        # A miss reports hit fraction 1.0 exactly: a full-length ray then reads range_max.
        np.subtract(reach, self.start_m, out=out)
        out *= frac
        out += self.start_m
        if len(prev):
            again = np.flatnonzero((frac == 1.0) & (reach < self._range))
            if len(again):
                self.recast_beams += len(again)
                wd = self._wdirs[again]
                r0 = reach[again] - _OVERLAP_M
                frm = wd * r0[:, None]
                frm += o
                to = wd * self._range
                to += o
                f2 = self._fractions(frm, to)
                out[again] = r0 + f2 * (self._range - r0)
        if self.predict:
            if self._prev is None:
                self._prev = np.empty_like(out)
            self._prev[:] = out
            self._prev_o[:] = o
            self._prev_yaw = yaw

    def _prediction(self, o: np.ndarray, yaw: float) -> tuple[np.ndarray, int, int, float]:
        """What ``_ray_ends`` needs to shorten this frame's rays: the previous ranges (length 0:
        full rays), the beam window [lo, hi] around each beam that bounds its reach, and the
        margin added to it [m]."""
        if not self.predict or self._prev is None:
            return self._no_prev, 0, 0, 0.0
        dyaw = math.remainder(yaw - self._prev_yaw, math.tau)
        if abs(dyaw) > _MAX_DYAW:
            return self._no_prev, 0, 0, 0.0
        # Beam i now points where the previous frame's beam i + dyaw / inc pointed.
        shift = dyaw / self._inc
        lo, hi = math.floor(shift) - _WINDOW, math.ceil(shift) + _WINDOW
        add = float(np.linalg.norm(o - self._prev_o)) + _MARGIN_M
        return self._prev, lo, hi, add
