"""The Hokuyo UTM-30LX in PyBullet: one ``rayTestBatch`` per frame from the laser link's pose.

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
"""

from __future__ import annotations

import gc
from operator import itemgetter

import numpy as np
import pybullet as pb

from ssw.bullet.jackal import GROUP_PEDESTRIAN, GROUP_STATIC
from ssw.sim2d.laser import LaserConfig

#: Collision groups a laser ray can hit.
RAY_MASK = GROUP_STATIC | GROUP_PEDESTRIAN
_FRACTION = itemgetter(2)


class Hokuyo:
    """Casts exact (noise-free) scans for a laser fixed to a robot body."""

    def __init__(
        self,
        client: int,
        cfg: LaserConfig,
        laser_in_base: np.ndarray,
        start_m: float,
        threads: int = 1,
    ) -> None:
        """``laser_in_base``: (4, 4) laser frame in the robot's base_link frame; ``start_m``:
        where rays start, out from the focal point [m] (below ``cfg.range_min``)."""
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
        self._near = dirs * self.start_m
        self._far = dirs * self._range
        self._origin = laser_in_base[:3, 3].copy()
        self._from = np.empty_like(dirs)
        self._to = np.empty_like(dirs)

    def origin(self, base_pos: np.ndarray, base_R: np.ndarray) -> np.ndarray:
        """World position (3,) of the laser's focal point for a base_link pose."""
        return base_pos + base_R @ self._origin

    def cast(self, out: np.ndarray, base_pos: np.ndarray, base_R: np.ndarray) -> None:
        """Exact ranges [m] of one frame into ``out`` (n_beams,) float64, for the base_link
        pose (position (3,), rotation (3, 3)) in the world."""
        o = self.origin(base_pos, base_R)
        np.matmul(self._near, base_R.T, out=self._from)
        self._from += o
        np.matmul(self._far, base_R.T, out=self._to)
        self._to += o
        # The batch comes back as n_beams tuples of tuples (~13k short-lived objects); with the
        # cyclic GC on, they trigger collections that scan every live object in the process.
        # Nothing here makes a cycle, so the GC is paused for the call.
        gc_on = gc.isenabled()
        gc.disable()
        try:
            hits = pb.rayTestBatch(
                self._from,
                self._to,
                numThreads=self.threads,
                collisionFilterMask=RAY_MASK,
                physicsClientId=self.client,
            )
            # A miss reports hit fraction 1.0 exactly: it reads range_max without a test.
            frac = np.fromiter(map(_FRACTION, hits), dtype=np.float64, count=len(hits))
            del hits
        finally:
            if gc_on:
                gc.enable()
        np.multiply(frac, self._range - self.start_m, out=out)
        out += self.start_m
