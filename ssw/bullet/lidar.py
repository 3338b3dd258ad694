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
from ssw.bullet.raw_rays import MAX_RAYS, RawRays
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
def _ray_ends(frm, to, wdirs, reach, o, dirs, R, base_pos, origin_b, start, prev, lo, hi, margin,
              prev_o, range_max):  # fmt: skip
    """One frame's rays in world coordinates, in one pass (numpy took 3x as long: ~85 us).

    o = base_pos + R @ origin_b (the focal point); wdirs = dirs @ R.T (unit beam directions
    in the world); frm = o + start * wdirs; reach = how far each beam is cast first [m]: with
    ``prev`` (the previous frame's ranges, (n,)) the largest of prev[i + lo .. i + hi] (beams
    beyond the FOV: range_max) + |o - prev_o| + ``margin``, at most range_max; without
    (``prev`` of length 0) range_max; to = o + reach * wdirs.
    """
    for k in range(3):
        o[k] = base_pos[k] + (R[k, 0] * origin_b[0] + R[k, 1] * origin_b[1] + R[k, 2] * origin_b[2])
    n = dirs.shape[0]
    have = prev.shape[0] == n
    add = 0.0
    if have:
        ex, ey, ez = o[0] - prev_o[0], o[1] - prev_o[1], o[2] - prev_o[2]
        add = math.sqrt(ex * ex + ey * ey + ez * ez) + margin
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


@njit(cache=True)
def _ranges(out, hits, reach, start, range_max, shortened, wdirs, o, again, r0, frm2, to2):
    """Ranges [m] from the first rays' hit fractions (hits[:, 0]; 1.0 exactly: no hit, so a
    full-length ray reads range_max) into ``out``; with ``shortened``, the beams whose short
    ray missed get their second ray (frm2 / to2 from r0 = reach - _OVERLAP_M to range_max,
    their indices in ``again``). Returns how many need it."""
    n_again = 0
    for i in range(out.shape[0]):
        f = hits[i, 0]
        out[i] = (reach[i] - start) * f + start
        if shortened and f == 1.0 and reach[i] < range_max:
            r = reach[i] - _OVERLAP_M
            again[n_again] = i
            r0[n_again] = r
            for k in range(3):
                frm2[n_again, k] = wdirs[i, k] * r + o[k]
                to2[n_again, k] = wdirs[i, k] * range_max + o[k]
            n_again += 1
    return n_again


@njit(cache=True)
def _second_ranges(out, hits, again, r0, n_again, range_max):
    """The beams cast twice read r0 + fraction * (range_max - r0) [m]."""
    for j in range(n_again):
        out[again[j]] = r0[j] + hits[j, 0] * (range_max - r0[j])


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
        n = len(dirs)
        self._from = np.empty_like(dirs)
        self._to = np.empty_like(dirs)
        self._wdirs = np.empty_like(dirs)
        self._reach = np.empty(n)
        self._o = np.zeros(3)  # the focal point of the frame being cast [m]
        # The second rays of the beams whose short ray missed (at most all n of them).
        self._again = np.empty(n, dtype=np.int64)
        self._r0 = np.empty(n)
        self._from2 = np.empty_like(dirs)
        self._to2 = np.empty_like(dirs)
        # Hit results, 8 float64 per ray with the fraction first (Bullet's b3RayHitInfo).
        self._hits = np.zeros((n, 8))
        self._hits2 = np.zeros((n, 8))
        # (from, to, hits) of the first and the second batch, and their addresses.
        self._batches = (
            (self._from, self._to, self._hits),
            (self._from2, self._to2, self._hits2),
        )
        self._addrs = tuple(tuple(a.ctypes.data for a in b) for b in self._batches)
        self._no_prev = np.empty(0)
        self.predict = bool(predict)
        self._inc = float(ang[1] - ang[0]) if len(ang) > 1 else 1.0
        self._prev = np.empty(n)  # exact ranges of the previous frame [m], if _have_prev
        self._have_prev = False
        self._prev_o = np.zeros(3)
        self._prev_yaw = 0.0
        #: Beams cast a second time since construction (a measure of the prediction).
        self.recast_beams = 0
        self._raw: RawRays | None = None
        #: How the rays are cast: 'C API' or 'rayTestBatch' (with the reason when raw failed).
        self.ray_path = "rayTestBatch"
        if raw and n > MAX_RAYS:
            self.ray_path = f"rayTestBatch ({n} beams: the C API batch holds {MAX_RAYS})"
        elif raw:
            self._raw, why = RawRays.open(client)
            self.ray_path = "C API" if self._raw is not None else f"rayTestBatch ({why})"

    def _cast_into(self, first: bool, n: int) -> np.ndarray:
        """Cast the first n rays of the first (``_from`` / ``_to``) or the second
        (``_from2`` / ``_to2``) buffers; their hit fractions land in column 0 of the
        returned ``_hits`` / ``_hits2``."""
        k = 0 if first else 1
        frm, to, hits = self._batches[k]
        if self._raw is not None:
            self._raw.hits_into(*self._addrs[k][:2], n, self.threads, RAY_MASK, self._addrs[k][2])
        else:
            hits[:n, 0] = _cast_fractions(self.client, self.threads, frm[:n], to[:n])
        return hits

    def forget(self) -> None:
        """Drop the previous frame (the robot was placed anew): the next frame casts full rays."""
        self._have_prev = False

    def cast(self, out: np.ndarray, base_pos: np.ndarray, base_R: np.ndarray) -> None:
        """Exact ranges [m] of one frame into ``out`` (n_beams,) float64, for the base_link
        pose (position (3,), rotation (3, 3)) in the world."""
        R = np.ascontiguousarray(base_R, dtype=np.float64)  # as is when it already is
        base_pos = np.asarray(base_pos, dtype=np.float64)
        yaw = math.atan2(R[1, 0], R[0, 0])
        prev, lo, hi = self._prediction(yaw)
        reach, o = self._reach, self._o
        _ray_ends(
            self._from, self._to, self._wdirs, reach, o, self._dirs, R, base_pos,
            self._origin, self.start_m, prev, lo, hi, _MARGIN_M, self._prev_o, self._range,
        )  # fmt: skip
        hits = self._cast_into(True, len(reach))
        n_again = _ranges(
            out, hits, reach, self.start_m, self._range, len(prev) > 0, self._wdirs, o,
            self._again, self._r0, self._from2, self._to2,
        )  # fmt: skip
        if n_again:
            self.recast_beams += n_again
            hits2 = self._cast_into(False, n_again)
            _second_ranges(out, hits2, self._again, self._r0, n_again, self._range)
        if self.predict:
            self._prev[:] = out
            self._prev_o[:] = o
            self._prev_yaw = yaw
            self._have_prev = True

    def _prediction(self, yaw: float) -> tuple[np.ndarray, int, int]:
        """What ``_ray_ends`` needs to shorten this frame's rays: the previous ranges (length 0:
        full rays) and the beam window [lo, hi] around each beam that bounds its reach (the
        margin it adds: the laser's displacement since then + ``_MARGIN_M``)."""
        if not self.predict or not self._have_prev:
            return self._no_prev, 0, 0
        dyaw = math.remainder(yaw - self._prev_yaw, math.tau)
        if abs(dyaw) > _MAX_DYAW:
            return self._no_prev, 0, 0
        # Beam i now points where the previous frame's beam i + dyaw / inc pointed.
        shift = dyaw / self._inc
        return self._prev, math.floor(shift) - _WINDOW, math.ceil(shift) + _WINDOW
