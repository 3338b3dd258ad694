"""The robot model both backends share, derived from the Jackal URDF (DESIGN.md §3-4).

The footprint radius r_i and the laser frame are read from ``assets/jackal/jackal.urdf`` with the
standard library's XML parser (so the 2D sim needs neither yourdfpy nor pybullet); ``ssw.bullet``
cross-checks the same numbers with yourdfpy. Nothing here is typed in twice.
"""

from __future__ import annotations

import functools
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ssw.assets import asset_path


class RobotModelError(ValueError):
    """A malformed or missing robot description."""


@dataclass(frozen=True)
class RobotModel:
    """Geometry and controller limits of a differential-drive robot."""

    name: str
    radius_m: float  # r_i: bounding circle of the collision footprint about base_link [m]
    laser_xyz: tuple[float, float, float]  # laser focal point in base_link [m]
    laser_yaw: float  # [rad]
    base_height_m: float  # base_link above ground [m]
    wheel_radius_m: float
    wheel_separation_m: float  # left-right track width [m]
    max_v: float = 2.0  # [m/s]
    max_w: float = 4.0  # [rad/s]
    max_acc_v: float = 20.0  # [m/s^2]
    max_acc_w: float = 25.0  # [rad/s^2]
    separation_multiplier: float = 1.5  # skid-steer effective separation factor
    cmd_timeout_s: float = 0.25
    urdf_path: str = ""


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin(el: ET.Element | None) -> np.ndarray:
    T = np.eye(4)
    if el is None:
        return T
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    T[:3, :3] = _rpy_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def _geometry_points(geom: ET.Element, source: str) -> np.ndarray:
    """Points on the hull of a primitive in its own frame (for the footprint projection)."""
    box, cyl, sph = geom.find("box"), geom.find("cylinder"), geom.find("sphere")
    if box is not None:
        sx, sy, sz = (float(v) for v in box.get("size", "").split())
        c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
        return c * 0.5 * np.array([sx, sy, sz])
    if cyl is not None:
        r, h = float(cyl.get("radius")), float(cyl.get("length"))
        a = np.linspace(0, 2 * np.pi, 256, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        return np.concatenate([np.c_[ring, np.full(len(a), z)] for z in (-h / 2, h / 2)])
    if sph is not None:
        r = float(sph.get("radius"))
        a = np.linspace(0, 2 * np.pi, 256, endpoint=False)
        return np.c_[r * np.cos(a), r * np.sin(a), np.zeros(len(a))]
    raise RobotModelError(f"{source}: unsupported collision geometry (use box, cylinder or sphere)")


def parse_urdf(path: str | os.PathLike[str], laser_link: str = "laser") -> RobotModel:
    """Derive a RobotModel from a URDF (primitive collision shapes)."""
    source = str(path)
    try:
        root = ET.parse(path).getroot()
    except FileNotFoundError:
        raise RobotModelError(f"{source}: no such URDF file") from None
    except ET.ParseError as e:
        raise RobotModelError(f"{source}: not valid XML: {e}") from None
    if root.tag != "robot":
        raise RobotModelError(f"{source}: root element must be <robot>, got <{root.tag}>")
    links = {link.get("name"): link for link in root.findall("link")}
    parent_of: dict[str, tuple[str, np.ndarray]] = {}
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise RobotModelError(f"{source}: joint {j.get('name')!r} lacks parent or child")
        parent_of[child.get("link")] = (parent.get("link"), _origin(j.find("origin")))
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise RobotModelError(f"{source}: expected one root link, found {roots}")

    @functools.cache
    def pose(name: str) -> np.ndarray:
        if name not in parent_of:
            return np.eye(4)
        par, T = parent_of[name]
        if par not in links:
            raise RobotModelError(f"{source}: joint parent link {par!r} is not defined")
        return pose(par) @ T

    pts, wheel_r, wheel_y = [], [], []
    for name, link in links.items():
        for col in link.findall("collision"):
            geom = col.find("geometry")
            if geom is None:
                raise RobotModelError(f"{source}: link {name!r} has a collision without geometry")
            T = pose(name) @ _origin(col.find("origin"))
            local = _geometry_points(geom, source)
            pts.append(local @ T[:3, :3].T + T[:3, 3])
            cyl = geom.find("cylinder")
            if cyl is not None and "wheel" in name:
                wheel_r.append(float(cyl.get("radius")))
                wheel_y.append(abs(pose(name)[1, 3]))
    if not pts:
        raise RobotModelError(f"{source}: no collision geometry")
    if laser_link not in links:
        raise RobotModelError(f"{source}: no laser link named {laser_link!r}")
    allp = np.concatenate(pts)
    radius = float(np.hypot(allp[:, 0], allp[:, 1]).max())
    TL = pose(laser_link)
    if not wheel_r:
        raise RobotModelError(
            f"{source}: no wheel links (cylinder collisions in links named *wheel*)"
        )
    wr = float(np.mean(wheel_r))
    base_h = float(wr - min(pose(n)[2, 3] for n in links if "wheel" in n))
    return RobotModel(
        name=root.get("name", "robot"),
        radius_m=round(radius, 6),
        laser_xyz=(float(TL[0, 3]), float(TL[1, 3]), float(TL[2, 3])),
        laser_yaw=float(math.atan2(TL[1, 0], TL[0, 0])),
        base_height_m=base_h,
        wheel_radius_m=wr,
        wheel_separation_m=float(2 * np.mean(wheel_y)),
        urdf_path=source,
    )


@functools.cache
def jackal() -> RobotModel:
    """The shipped Jackal model (cached)."""
    return parse_urdf(jackal_urdf_path())


def jackal_urdf_path() -> Path:
    return asset_path("jackal", "jackal.urdf")
