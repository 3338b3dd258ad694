"""A Scene's static obstacles as a few PyBullet bodies: one trimesh mesh of every obstacle
merged, cut into square tiles.

circle -> cylinder (polygon with centred error, see ssw.bullet.meshes), box and polygon ->
prisms, wall -> a thick box prism, or a double-sided vertical quad for an ideal (thickness 0)
wall. Each stands on the floor (z = 0) and is ``height`` tall. One static concave mesh casts
rays about 3x faster than one body per obstacle (each a convex shape: GJK per ray).

Tiles: Bullet walks a mesh's bounding-volume tree along the whole ray, from the root, and a
single mesh's root box covers the whole map, so every ray enters it. The merged mesh is cut by
vertical planes into tiles of ``tile_m`` (``trimesh.intersections.slice_mesh_plane``: exact,
the triangles the planes cross are split, the surface is unchanged), one static body each;
the broadphase then rejects the tiles a ray does not cross before any tree is walked. A
tile's triangles lie inside its cell, so its box is tight even for a wall across the map.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb
import trimesh
from trimesh.intersections import slice_mesh_plane

from ssw.bullet.jackal import GROUP_RAY, GROUP_ROBOT, GROUP_STATIC
from ssw.bullet.meshes import circle_outline, merge, mesh_shape, prism
from ssw.geometry.shapes import obstacle_outline
from ssw.scene import Circle, Obstacle

log = logging.getLogger(__name__)

STATIC_RGBA = (0.55, 0.55, 0.6, 1.0)


def obstacle_mesh(ob: Obstacle, tol_m: float, closed: bool = False) -> trimesh.Trimesh:
    """The prism of one obstacle (z from 0 to its height)."""
    if isinstance(ob, Circle):
        outline = circle_outline(ob.center[0], ob.center[1], ob.radius, tol_m)
    else:
        outline = obstacle_outline(ob)
    return prism(outline, 0.0, float(ob.height), closed=closed)


def static_mesh(
    obstacles: Sequence[Obstacle], tol_m: float, closed: bool = False
) -> trimesh.Trimesh | None:
    """All obstacles merged into one mesh; None when there are none."""
    if not obstacles:
        return None
    return merge([obstacle_mesh(ob, tol_m, closed) for ob in obstacles])


def tile_mesh(mesh: trimesh.Trimesh, tile_m: float) -> list[trimesh.Trimesh]:
    """``mesh`` cut by vertical planes into square cells of side ~``tile_m`` [m] over its
    x-y bounds (non-empty cells only; one piece, ``mesh`` itself, when ``tile_m`` is 0 or
    the bounds fit one cell). The pieces' triangles together cover exactly ``mesh``."""
    lo, hi = mesh.bounds[0, :2], mesh.bounds[1, :2]
    if not tile_m > 0.0:
        return [mesh]
    nx, ny = (max(1, math.ceil(float(e) / tile_m - 1e-9)) for e in hi - lo)
    if nx * ny == 1:
        return [mesh]
    xs, ys = np.linspace(lo[0], hi[0], nx + 1), np.linspace(lo[1], hi[1], ny + 1)
    pieces = []
    for i in range(nx):
        column = _between(mesh, 0, xs[i] if i > 0 else None, xs[i + 1] if i < nx - 1 else None)
        for j in range(ny):
            if len(column.faces) == 0:
                break
            cell = _between(column, 1, ys[j] if j > 0 else None, ys[j + 1] if j < ny - 1 else None)
            if len(cell.faces):
                pieces.append(cell)
    return pieces


def _between(
    mesh: trimesh.Trimesh, axis: int, lo: float | None, hi: float | None
) -> trimesh.Trimesh:
    """The part of ``mesh`` with lo <= coordinate ``axis`` <= hi (None: unbounded)."""
    n = np.zeros(3)
    n[axis] = 1.0
    for bound, sign in ((lo, 1.0), (hi, -1.0)):
        if bound is not None and len(mesh.faces):
            mesh = slice_mesh_plane(mesh, sign * n, bound * n)
    return mesh


@dataclass
class StaticBody:
    """The obstacle bodies (one per tile) and the shapes they own (removed together)."""

    obstacles: tuple[Obstacle, ...]
    bodies: tuple[int, ...]
    shapes: tuple[int, ...]  # collision shape ids (freed with removeCollisionShape)
    n_triangles: int
    ids: frozenset[int] = field(init=False)  # ``bodies`` as a set (contacts test it per frame)

    def __post_init__(self) -> None:
        self.ids = frozenset(self.bodies)

    def remove(self, client: int) -> None:
        for b in self.bodies:
            pb.removeBody(b, physicsClientId=client)
        for s in self.shapes:
            pb.removeCollisionShape(s, physicsClientId=client)


def build_static_body(
    client: int,
    obstacles: Sequence[Obstacle],
    tol_m: float,
    laser_height_m: float,
    visuals: bool = False,
    tile_m: float = 0.0,
) -> StaticBody | None:
    """Create the static bodies in ``client`` (the merged mesh cut into tiles of ``tile_m``
    [m], 0: one body); None when there are no obstacles."""
    obstacles = tuple(obstacles)
    low = [i for i, ob in enumerate(obstacles) if ob.height <= laser_height_m]
    if low:
        log.warning(
            "obstacles %s are not taller than the laser plane (%.3f m): the 3D laser cannot "
            "see them, the 2D laser can",
            low,
            laser_height_m,
        )
    mesh = static_mesh(obstacles, tol_m)
    if mesh is None:
        return None
    pieces = tile_mesh(mesh, tile_m)
    visual = -1
    if visuals:  # the whole (closed) mesh drawn once, on the first tile
        visual = mesh_shape(client, static_mesh(obstacles, tol_m, closed=True), STATIC_RGBA)
    bodies, shapes = [], []
    for k, piece in enumerate(pieces):
        shapes.append(mesh_shape(client, piece))
        bodies.append(
            pb.createMultiBody(
                baseMass=0.0,
                baseCollisionShapeIndex=shapes[-1],
                baseVisualShapeIndex=visual if k == 0 else -1,
                useMaximalCoordinates=True,
                physicsClientId=client,
            )
        )
        pb.setCollisionFilterGroupMask(
            bodies[-1], -1, GROUP_STATIC, GROUP_ROBOT | GROUP_RAY, physicsClientId=client
        )
    return StaticBody(obstacles, tuple(bodies), tuple(shapes), sum(len(p.faces) for p in pieces))
