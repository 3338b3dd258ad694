"""Pedestrian bodies: static (mass 0) meshes moved kinematically to the ORCA crowd's positions.

Each pedestrian stands on the floor, ``height`` tall (the Scene's, 1.5-1.9 m in the shipped
generators), and faces its walking direction (the heading rule of ``ssw.sim2d.world``). Its
cross-section at the laser height is the 2D sim's body shape (``ssw.scene.PED_SHAPES``), so a
pedestrian reads the same in both worlds:

- circle: a capsule of the Scene's radius r (a vertical tube with a hemispherical top);
- ellipse: an elliptic column, semi-axes 0.6 r along the heading and r across;
- box: a 1.2 r x 2 r column;
- legs: the leg-pair variant - two legs of radius 0.35 r, 0.55 r either side of the centre,
  up to the hip (half the height), and a capsule torso of radius r above them.

``body="capsule"`` makes every pedestrian a capsule of its bounding radius instead.
Bodies are triangle meshes, not PyBullet capsules: a ray test against a convex primitive runs
GJK per beam and costs about 3x more than against a small mesh (measured: 12 capsules 1.8 ms,
12 meshes 0.45 ms per 1081-beam scan). Inactive pedestrians (walk-ins before they enter) are
parked far below the floor, where no beam and no robot can meet them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pybullet as pb
import trimesh
from numba import njit

from ssw.bullet.jackal import GROUP_PEDESTRIAN, GROUP_RAY, GROUP_ROBOT
from ssw.bullet.meshes import dome, ellipse_outline, merge, mesh_shape, prism
from ssw.geometry.raycast import (
    BOX_HALF_ACROSS,
    BOX_HALF_ALONG,
    ELLIPSE_HALF_ACROSS,
    ELLIPSE_HALF_ALONG,
    LEG_OFFSET,
    LEG_RADIUS,
)
from ssw.scene import PedestrianSpec

BODY_MODES = ("shape", "capsule")
PED_RGBA = (0.85, 0.45, 0.3, 1.0)
#: Where inactive pedestrians wait [m] (far below the floor and the laser plane).
PARK_Z = -100.0
#: Hip height as a fraction of the body height (leg-pair variant).
HIP_FRACTION = 0.5


def _capsule(r: float, z0: float, z1: float, tol_m: float, closed: bool) -> trimesh.Trimesh:
    """Tube of radius r from z0 to z1 - r with a hemisphere on top (z1 = top of the head)."""
    z_top = max(z1 - r, z0 + 1e-3)
    tube = prism(ellipse_outline(r, r, tol_m), z0, z_top, closed=False)
    parts = [tube, dome(r, z_top, tol_m)]
    if closed:
        parts.append(prism(ellipse_outline(r, r, tol_m), z0, z0 + 1e-4, closed=True))
    return merge(parts)


def pedestrian_mesh(
    shape: str, radius_m: float, height_m: float, tol_m: float, closed: bool = False
) -> trimesh.Trimesh:
    """The body of one pedestrian in its own frame (x along the heading, z up from the floor)."""
    r, h = float(radius_m), float(height_m)
    if shape == "circle":
        return _capsule(r, 0.0, h, tol_m, closed)
    if shape == "ellipse":
        outline = ellipse_outline(ELLIPSE_HALF_ALONG * r, ELLIPSE_HALF_ACROSS * r, tol_m)
        return prism(outline, 0.0, h, closed=closed)
    if shape == "box":
        a, b = BOX_HALF_ALONG * r, BOX_HALF_ACROSS * r
        return prism(np.array([[a, -b], [a, b], [-a, b], [-a, -b]]), 0.0, h, closed=closed)
    if shape == "legs":
        hip = HIP_FRACTION * h
        leg = ellipse_outline(LEG_RADIUS * r, LEG_RADIUS * r, tol_m)
        legs = [prism(leg + (0.0, s * LEG_OFFSET * r), 0.0, hip, closed) for s in (-1.0, 1.0)]
        return merge([*legs, _capsule(r, hip, h, tol_m, closed)])
    raise ValueError(f"unknown pedestrian shape {shape!r}")


def initial_heading(start: Sequence[float], waypoints: Sequence[Sequence[float]]) -> float:
    """Heading [rad] toward the first waypoint that differs from ``start`` (0 if none).

    The 2D world's rule (ssw.sim2d.world), so both worlds orient bodies alike.
    """
    for wx, wy in waypoints:
        dx, dy = wx - start[0], wy - start[1]
        if dx * dx + dy * dy > 0.0:
            return math.atan2(dy, dx)
    return 0.0


@njit(cache=True)
def _facing(vel, heading, min_speed2, quat_zw):
    """heading[i] = atan2(vy, vx) where |v|^2 > min_speed2 (kept otherwise) and quat_zw[i] =
    (sin, cos) of half of it: the yaw quaternion's z and w."""
    for i in range(heading.shape[0]):
        vx, vy = vel[i, 0], vel[i, 1]
        if vx * vx + vy * vy > min_speed2:
            heading[i] = math.atan2(vy, vx)
        half = 0.5 * heading[i]
        quat_zw[i, 0] = math.sin(half)
        quat_zw[i, 1] = math.cos(half)


class PedestrianBodies:
    """One static mesh body per pedestrian in a PyBullet client, moved with ``update``."""

    def __init__(
        self,
        client: int,
        specs: Sequence[PedestrianSpec],
        tol_m: float,
        body: str = "shape",
        visuals: bool = False,
    ) -> None:
        if body not in BODY_MODES:
            raise ValueError(f"pedestrian body must be one of {', '.join(BODY_MODES)}")
        self.client = client
        shapes: dict[tuple[str, float, float], tuple[int, int]] = {}
        self.bodies: list[int] = []
        for i, spec in enumerate(specs):
            kind = spec.shape if body == "shape" else "circle"
            key = (kind, float(spec.radius), float(spec.height))
            if key not in shapes:
                col = mesh_shape(client, pedestrian_mesh(kind, spec.radius, spec.height, tol_m))
                vis = -1
                if visuals:
                    vm = pedestrian_mesh(kind, spec.radius, spec.height, tol_m, closed=True)
                    vis = mesh_shape(client, vm, PED_RGBA)
                shapes[key] = (col, vis)
            col, vis = shapes[key]
            b = pb.createMultiBody(
                baseMass=0.0,
                baseCollisionShapeIndex=col,
                baseVisualShapeIndex=vis,
                basePosition=(0.0, 10.0 * i, PARK_Z),
                useMaximalCoordinates=True,
                physicsClientId=client,
            )
            pb.setCollisionFilterGroupMask(
                b, -1, GROUP_PEDESTRIAN, GROUP_ROBOT | GROUP_RAY, physicsClientId=client
            )
            self.bodies.append(b)
        self.ids = frozenset(self.bodies)
        self._shown = [False] * len(self.bodies)
        self._quat = np.zeros((len(self.bodies), 2))  # (z, w) of each heading's quaternion

    def update(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        heading: np.ndarray,
        active: np.ndarray,
        min_speed: float,
    ) -> None:
        """Place active pedestrians at ``pos`` (N, 2) [m], facing their walking direction:
        ``heading`` (N,) [rad] is updated in place from ``vel`` (N, 2) [m/s] for those faster
        than ``min_speed`` [m/s] (the 2D world's rule) and kept for the others."""
        c = self.client
        _facing(vel, heading, float(min_speed) ** 2, self._quat)
        reset = pb.resetBasePositionAndOrientation
        shown = self._shown
        for i, (b, (x, y), (qz, qw), act) in enumerate(
            zip(self.bodies, pos.tolist(), self._quat.tolist(), active.tolist(), strict=True)
        ):
            if act:
                reset(b, (x, y, 0.0), (0.0, 0.0, qz, qw), physicsClientId=c)
                shown[i] = True
            elif shown[i]:
                reset(b, (0.0, 10.0 * i, PARK_Z), (0.0, 0.0, 0.0, 1.0), physicsClientId=c)
                shown[i] = False
