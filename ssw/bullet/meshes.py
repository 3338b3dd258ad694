"""Triangle meshes of vertical prisms: what the 3D world's obstacles and pedestrians are made of.

Every body the laser sees is a vertical prism over a 2D outline (the same outline the 2D sim
casts against), so a horizontal beam meets the same edge in both worlds. Curved outlines
(discs, ellipses) become polygons whose vertices lie *outside* the curve by the amount that
centres the error: with n sides the vertex radius is R = 2 r / (1 + cos(pi / n)), so the
polygon's distance from the centre is within +-r (1 - cos(pi/n)) / (1 + cos(pi/n)) of r. ``n``
is chosen so that this bound is below ``tol_m`` (about 0.5 mm by default).

Collision meshes are the side walls only (no caps): PyBullet ray-casts and collides against
concave triangle meshes without any notion of inside, and fewer triangles cast faster.
Visual meshes (GUI only) are closed.
"""

from __future__ import annotations

import ctypes
import math
import sys
from typing import Any

import numpy as np
import pybullet as pb
import trimesh

#: Largest number of sides of a curved outline.
MAX_SIDES = 256


def sides_for(radius_m: float, tol_m: float, min_sides: int = 12) -> int:
    """Sides of a polygon that stays within ``tol_m`` of a circle of ``radius_m``."""
    if radius_m <= tol_m:
        return min_sides
    # (1 - cos x) / (1 + cos x) = tan^2(x / 2) <= tol / r  ->  x = pi / n
    x = 2.0 * math.atan(math.sqrt(tol_m / radius_m))
    return int(min(MAX_SIDES, max(min_sides, math.ceil(math.pi / x))))


def ellipse_outline(a: float, b: float, tol_m: float) -> np.ndarray:
    """(n, 2) CCW outline of an ellipse with semi-axes a (x) and b (y), error-centred."""
    n = sides_for(max(a, b), tol_m)
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    scale = 2.0 / (1.0 + math.cos(math.pi / n))
    return np.column_stack((a * scale * np.cos(t), b * scale * np.sin(t)))


def circle_outline(cx: float, cy: float, r: float, tol_m: float) -> np.ndarray:
    return ellipse_outline(r, r, tol_m) + (cx, cy)


def prism(outline: np.ndarray, z0: float, z1: float, closed: bool = False) -> trimesh.Trimesh:
    """Vertical prism over a CCW outline (n >= 3) or a double-sided wall (n = 2), z0..z1 [m]."""
    v2 = np.asarray(outline, dtype=float)
    n = len(v2)
    verts = np.empty((2 * n, 3))
    verts[:n, :2] = v2
    verts[n:, :2] = v2
    verts[:n, 2] = z0
    verts[n:, 2] = z1
    if n == 2:  # an ideal wall: one vertical quad (PyBullet's triangle ray test is two-sided)
        return trimesh.Trimesh(verts, [[0, 1, 3], [0, 3, 2]], process=False)
    i = np.arange(n)
    j = (i + 1) % n
    faces = np.concatenate((np.stack((i, j, n + j), 1), np.stack((i, n + j, n + i), 1)))
    if closed:
        k = np.arange(1, n - 1)
        fan = np.stack((np.zeros(n - 2, dtype=int), k, k + 1), 1)
        faces = np.concatenate((faces, fan[:, ::-1], fan + n))
    return trimesh.Trimesh(verts, faces, process=False)


def dome(r: float, z_base: float, tol_m: float, rings: int = 3) -> trimesh.Trimesh:
    """Hemisphere of radius r on top of a vertical tube of radius r ending at ``z_base``."""
    n = sides_for(r, tol_m)
    scale = 2.0 / (1.0 + math.cos(math.pi / n))
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    phis = np.linspace(0.0, 0.5 * np.pi, rings + 1)[:-1]
    ring = np.column_stack((np.cos(t), np.sin(t)))
    V = np.empty((rings * n + 1, 3))
    for k, ph in enumerate(phis):
        V[k * n : (k + 1) * n, :2] = r * scale * math.cos(ph) * ring
        V[k * n : (k + 1) * n, 2] = z_base + r * math.sin(ph)
    V[-1] = (0.0, 0.0, z_base + r)
    faces = []
    i = np.arange(n)
    j = (i + 1) % n
    for k in range(rings - 1):
        a, b = k * n, (k + 1) * n
        faces.append(np.stack((a + i, a + j, b + j), 1))
        faces.append(np.stack((a + i, b + j, b + i), 1))
    top = len(V) - 1
    a = (rings - 1) * n
    faces.append(np.stack((a + i, a + j, np.full(n, top)), 1))
    return trimesh.Trimesh(V, np.concatenate(faces), process=False)


def merge(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One mesh of many (vertices and faces concatenated; nothing welded)."""
    return trimesh.util.concatenate(parts)


def _release_leaked(objs: list[Any], before: list[int]) -> None:
    """Drop the references a PyBullet call took on ``objs`` and never gave back."""
    for obj, n in zip(objs, before, strict=True):
        for _ in range(sys.getrefcount(obj) - n):
            ctypes.pythonapi.Py_DecRef(ctypes.py_object(obj))


def mesh_shape(client: int, mesh: trimesh.Trimesh, rgba: tuple | None = None) -> int:
    """A concave triangle-mesh collision shape (or, with ``rgba``, a visual shape) of ``mesh``.

    PyBullet 3.2.x's createCollisionShape / createVisualShape keep two references to the
    ``vertices`` and ``indices`` lists and to every vertex list they are given, so each new mesh
    leaked its lists (measured: 73 kB per 300-vertex mesh, 26 MB per 200 scene loads). The
    surplus references taken by the call are dropped here again; where PyBullet takes none
    (a fixed version) nothing is dropped.
    """
    verts = mesh.vertices.tolist()
    idx = mesh.faces.astype(np.int64).ravel().tolist()
    objs = [verts, idx, *verts]
    before = [sys.getrefcount(o) for o in objs]
    if rgba is None:
        sid = pb.createCollisionShape(
            pb.GEOM_MESH,
            vertices=verts,
            indices=idx,
            flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
            physicsClientId=client,
        )
    else:
        sid = pb.createVisualShape(
            pb.GEOM_MESH, vertices=verts, indices=idx, rgbaColor=rgba, physicsClientId=client
        )
    _release_leaked(objs, before)
    return sid
