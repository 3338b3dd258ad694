"""A Scene's static obstacles as ONE PyBullet body: a trimesh mesh of every obstacle merged.

circle -> cylinder (polygon with centred error, see ssw.bullet.meshes), box and polygon ->
prisms, wall -> a thick box prism, or a double-sided vertical quad for an ideal (thickness 0)
wall. Each stands on the floor (z = 0) and is ``height`` tall. One static concave mesh casts
rays about 3x faster than one body per obstacle and keeps the body count at one.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import pybullet as pb
import trimesh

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


@dataclass
class StaticBody:
    """The merged obstacle body and the shapes it owns (removed together)."""

    obstacles: tuple[Obstacle, ...]
    body: int
    shapes: tuple[int, ...]  # collision shape ids (freed with removeCollisionShape)
    n_triangles: int

    def remove(self, client: int) -> None:
        pb.removeBody(self.body, physicsClientId=client)
        for s in self.shapes:
            pb.removeCollisionShape(s, physicsClientId=client)


def build_static_body(
    client: int,
    obstacles: Sequence[Obstacle],
    tol_m: float,
    laser_height_m: float,
    visuals: bool = False,
) -> StaticBody | None:
    """Create the merged static body in ``client``; None when there are no obstacles."""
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
    shape = mesh_shape(client, mesh)
    visual = -1
    if visuals:
        visual = mesh_shape(client, static_mesh(obstacles, tol_m, closed=True), STATIC_RGBA)
    body = pb.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=shape,
        baseVisualShapeIndex=visual,
        physicsClientId=client,
    )
    pb.setCollisionFilterGroupMask(
        body, -1, GROUP_STATIC, GROUP_ROBOT | GROUP_RAY, physicsClientId=client
    )
    return StaticBody(obstacles, body, (shape,), len(mesh.faces))
