"""The Jackal in PyBullet: URDF validation with yourdfpy, fixed-joint lumping, loading, reading.

``read_urdf`` parses the URDF with yourdfpy and derives what the 3D world needs: the footprint
radius r_i (bounding circle of every collision shape about ``base_link``, as ``ssw.robot`` does
with the standard library), the laser frame, the masses and the wheels. ``check_model`` checks
that these agree with the ``RobotModel`` the 2D sim uses (nothing is typed in twice).

Why lumping: PyBullet gives a link without ``<inertial>`` a default mass of 1 kg (the URDF
spec means massless: the shipped Jackal would weigh 3 kg more, with 1 kg m^2 inertias), and its
own ``URDF_MERGE_FIXED_LINKS`` drops inertial origins (measured with pybullet 3.2.7 on the
shipped Jackal: centre of mass (0.003, 0, 0.004) m instead of (0.014, 0.002, 0.071) m). So the
links joined by fixed joints are lumped here, as SDFormat does for Gazebo (masses summed,
centre of mass averaged, inertias moved with the parallel-axis theorem, collision and visual
shapes re-expressed in the lump's frame), and the lumped URDF is loaded with ``loadURDF``
(it also steps ~13 % faster than the unlumped body). One exception: a fixed link carrying a
collision shape that the laser plane cuts (the Jackal's laser mount box) stays a link of its
own, so that the base's bounding box stays below the plane and the laser's rays never enter
the robot's broadphase boxes (see ``ssw.bullet.lidar``).

Sphere tyre contacts (``read_urdf(..., sphere_wheels=True)``, the 3D world's default): in the
lumped URDF each wheel link's cylinder becomes a sphere of the wheel's radius that touches only
the floor, and the cylinder itself moves to the base lump (at the wheel's place: a cylinder is
the same shape at any angle about its axis), where it touches only obstacles and pedestrians.
Why: Bullet's box-vs-cylinder contact runs GJK/EPA for each of the four tyres in every one of
the 240 Hz substeps; sphere-vs-box is analytic. Measured on the bench scene (one core, the
other one training): stepSimulation 0.97 -> 0.66 ms per 0.05 s control step, the control step
3.05 -> 2.76-2.80 ms. A sphere and a cylinder of one radius touch a flat floor at the same
point below the axle, so rolling, load and the skid-steer's sideways drag are the cylinder's;
what the robot bumps into is exactly the URDF's shapes. The base lump no longer touches the
floor: a robot that tips over sinks through it, which the world reports as the fault it is.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb
from trimesh import transformations as tf

from ssw.bullet.errors import BulletWorldError
from ssw.robot import RobotModel

#: Collision filter groups (bit masks) of the 3D world's bodies. Bit 0 (GROUP_RAY) is no body's
#: group: it is the group PyBullet's ray callbacks carry (Bullet's DefaultFilter), and Bullet
#: skips a body before its narrow phase when the body's *mask* lacks the ray's group
#: (ClosestRayResultCallback::needsCollision). So only bodies whose mask includes GROUP_RAY
#: (static obstacles, pedestrians) are ever ray-tested: the robot's own links and the floor are
#: culled in the broadphase, for free. (rayTestBatch's collisionFilterMask is applied only
#: after the narrow phase: it filters results, it saves no work.)
GROUP_RAY, GROUP_ROBOT, GROUP_STATIC, GROUP_PEDESTRIAN, GROUP_FLOOR = 1, 2, 4, 8, 16
#: Group of the sphere tyre contacts (module docstring): they touch the floor only.
GROUP_TYRE = 32
#: Collision mask of the robot's links: everything but the rays.
ROBOT_MASK = 0xFFFF & ~GROUP_RAY
#: Samples per rim when a cylinder's footprint is measured (as dense as ssw.robot's or denser).
_RIM_SAMPLES = 1024
#: Bullet grows a moving body's broadphase box by its contact threshold (0.02 m).
AABB_PAD_M = 0.02


@dataclass(frozen=True)
class Wheel:
    joint: str
    link: str
    xyz: tuple[float, float, float]  # wheel centre in base_link [m]
    radius_m: float
    width_m: float
    mass_kg: float
    left: bool  # y > 0


@dataclass(frozen=True)
class UrdfFacts:
    """What the 3D world reads from a robot URDF (all in base_link [m], [kg])."""

    path: str
    name: str
    base_link: str
    radius_m: float  # footprint bounding circle about base_link (r_i)
    laser_link: str
    laser_T: np.ndarray  # (4, 4) laser frame in base_link
    laser_reach_m: float  # farthest reach of the robot's own (padded) shapes in the laser plane
    separate_links: tuple[str, ...]  # fixed links kept apart (they carry shapes the plane cuts)
    link_masses: dict[str, float]  # links with an <inertial>; the others are massless
    total_mass_kg: float
    boxes: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]]
    # link -> (box collision size, its centre in base_link) for every box collision shape
    wheels: tuple[Wheel, ...]
    lumped_urdf: str  # the URDF text PyBullet loads (fixed joints lumped)
    lumped_com: tuple[float, float, float]  # centre of mass of the base lump in base_link
    lumped_mass_kg: float  # mass of the base lump
    sphere_wheels: bool = False  # lumped_urdf has sphere tyre contacts (module docstring)


def _fail(path: str, msg: str) -> BulletWorldError:
    return BulletWorldError(f"{path}: {msg}")


def _load_yourdfpy(path: str) -> Any:
    import yourdfpy  # lazy: only the 3D world needs it

    if not Path(path).is_file():
        raise _fail(path, "no such URDF file")
    try:
        urdf = yourdfpy.URDF.load(
            path,
            build_scene_graph=True,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as e:  # yourdfpy raises lxml, Key, Value and Index errors alike
        detail = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise _fail(path, f"not a valid URDF: {type(e).__name__}: {detail}") from None
    return urdf


def _T(origin: np.ndarray | None) -> np.ndarray:
    return np.eye(4) if origin is None else np.asarray(origin, dtype=float)


def _footprint_points(geometry: Any, T: np.ndarray, path: str, link: str) -> np.ndarray:
    """Points whose planar hull is the shape's footprint, in base_link (3D points)."""
    if geometry.box is not None:
        s = np.asarray(geometry.box.size, dtype=float)
        local = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * s / 2
    elif geometry.cylinder is not None:
        r, h = float(geometry.cylinder.radius), float(geometry.cylinder.length)
        a = np.linspace(0.0, 2.0 * np.pi, _RIM_SAMPLES, endpoint=False)
        ring = np.c_[r * np.cos(a), r * np.sin(a)]
        local = np.concatenate([np.c_[ring, np.full(len(a), z)] for z in (-h / 2, h / 2)])
    elif geometry.sphere is not None:
        r = float(geometry.sphere.radius)
        a = np.linspace(0.0, 2.0 * np.pi, _RIM_SAMPLES, endpoint=False)
        local = np.c_[r * np.cos(a), r * np.sin(a), np.zeros(len(a))]
    else:
        raise _fail(path, f"link {link!r}: only box, cylinder and sphere collisions are supported")
    return local @ T[:3, :3].T + T[:3, 3]


def _fmt(v: Any) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def _origin_xml(T: np.ndarray) -> str:
    rpy = tf.euler_from_matrix(T[:3, :3], "sxyz")  # URDF: R = Rz(yaw) Ry(pitch) Rx(roll)
    return f'<origin xyz="{_fmt(T[:3, 3])}" rpy="{_fmt(rpy)}"/>'


def _geometry_xml(g: Any) -> str:
    if g.box is not None:
        return f'<geometry><box size="{_fmt(g.box.size)}"/></geometry>'
    if g.cylinder is not None:
        return (
            f'<geometry><cylinder radius="{float(g.cylinder.radius)!r}" '
            f'length="{float(g.cylinder.length)!r}"/></geometry>'
        )
    return f'<geometry><sphere radius="{float(g.sphere.radius)!r}"/></geometry>'


def _lump(
    urdf: Any,
    path: str,
    separate: frozenset[str] = frozenset(),
    products: bool = True,
    tyres: frozenset[str] = frozenset(),
) -> tuple[str, np.ndarray, float]:
    """(lumped URDF text, base lump centre of mass in base_link, base lump mass).

    Links in ``separate`` keep their fixed joint (they root a lump of their own). Without
    ``products`` the inertia tensors are written without their products of inertia. Wheel
    links in ``tyres`` get a sphere tyre contact; their cylinder goes to the lump of their
    parent (module docstring).
    """
    robot = urdf.robot
    links = {link.name: link for link in robot.links}
    parent_joint = {j.child: j for j in robot.joints}

    def lumped(name: str) -> bool:
        return name in parent_joint and parent_joint[name].type == "fixed" and name not in separate

    def lump_root(name: str) -> str:
        while lumped(name):
            name = parent_joint[name].parent
        return name

    def in_root(name: str) -> np.ndarray:
        """Transform of link ``name`` in the frame of its lump root."""
        T = np.eye(4)
        while lumped(name):
            T = _T(parent_joint[name].origin) @ T
            name = parent_joint[name].parent
        return T

    roots: dict[str, list[str]] = {}
    for name in links:  # keep the URDF's link order (wheels in file order)
        roots.setdefault(lump_root(name), []).append(name)
    # Cylinders of the tyre links, re-expressed in the lump of their parent (joint at zero).
    moved: dict[str, list[str]] = {}
    for name in (n for n in links if n in tyres):  # URDF order: the same body every process
        j = parent_joint[name]
        T = in_root(j.parent) @ _T(j.origin)
        for s in links[name].collisions:
            moved.setdefault(lump_root(j.parent), []).append(
                f"    <collision>{_origin_xml(T @ _T(s.origin))}{_geometry_xml(s.geometry)}"
                "</collision>"
            )

    parts, base_com, base_mass = [], np.zeros(3), 0.0
    for root, members in roots.items():
        mass, first = 0.0, np.zeros(3)
        items = []
        for m in members:
            inert = links[m].inertial
            if inert is None or float(inert.mass) <= 0.0:
                continue
            Ti = in_root(m) @ _T(inert.origin)
            c, R = Ti[:3, 3], Ti[:3, :3]
            Ic = R @ np.asarray(inert.inertia, dtype=float) @ R.T
            items.append((float(inert.mass), c, Ic))
            mass += float(inert.mass)
            first += float(inert.mass) * c
        if mass <= 0.0:
            if root == urdf.base_link:
                raise _fail(path, "the base link and its fixed children have no mass")
            raise _fail(path, f"movable link {root!r} and its fixed children have no mass")
        com = first / mass
        inertia = np.zeros((3, 3))
        for m_i, c, Ic in items:
            d = c - com
            inertia += Ic + m_i * (float(d @ d) * np.eye(3) - np.outer(d, d))
        if not products:
            inertia = np.diag(np.diag(inertia))
        if root == urdf.base_link:
            base_com, base_mass = com, mass
        xml = [f'  <link name="{root}">']
        xml.append(
            f'    <inertial><origin xyz="{_fmt(com)}" rpy="0 0 0"/><mass value="{mass!r}"/>'
            f'<inertia ixx="{float(inertia[0, 0])!r}" ixy="{float(inertia[0, 1])!r}" '
            f'ixz="{float(inertia[0, 2])!r}" iyy="{float(inertia[1, 1])!r}" '
            f'iyz="{float(inertia[1, 2])!r}" izz="{float(inertia[2, 2])!r}"/></inertial>'
        )
        for m in members:
            Tm = in_root(m)
            for kind, shapes in (("collision", links[m].collisions), ("visual", links[m].visuals)):
                for s in shapes:
                    if s.geometry.mesh is not None:
                        raise _fail(path, f"link {m!r}: mesh geometry is not supported")
                    geometry = _geometry_xml(s.geometry)
                    if kind == "collision" and m in tyres:
                        r = float(s.geometry.cylinder.radius)
                        geometry = f'<geometry><sphere radius="{r!r}"/></geometry>'
                    xml.append(f"    <{kind}>{_origin_xml(Tm @ _T(s.origin))}{geometry}</{kind}>")
        xml.extend(moved.get(root, []))
        xml.append("  </link>")
        parts.append("\n".join(xml))
    for j in robot.joints:
        if j.type == "fixed" and j.child not in separate:
            continue
        P = lump_root(j.parent)
        T = in_root(j.parent) @ _T(j.origin)
        axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        limit = ""
        if j.type in ("revolute", "prismatic") and j.limit is not None:
            limit = (
                f'<limit lower="{float(j.limit.lower or 0.0)!r}" '
                f'upper="{float(j.limit.upper or 0.0)!r}" '
                f'effort="{float(j.limit.effort or 0.0)!r}" '
                f'velocity="{float(j.limit.velocity or 0.0)!r}"/>'
            )
        parts.append(
            f'  <joint name="{j.name}" type="{j.type}"><parent link="{P}"/>'
            f'<child link="{j.child}"/>{_origin_xml(T)}<axis xyz="{_fmt(axis)}"/>{limit}</joint>'
        )
    text = f'<?xml version="1.0"?>\n<robot name="{robot.name}_lumped">\n' + "\n".join(parts)
    return text + "\n</robot>\n", base_com, base_mass


def _check_on_axis(joint: Any, link: Any, path: str) -> None:
    """A wheel's cylinder must turn about its own axis (so that it can ride on the base)."""
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    axis = axis / np.linalg.norm(axis)
    for c in link.collisions:
        T = _T(c.origin)
        along = abs(float(T[:3, 2] @ axis))  # URDF cylinders run along their z axis
        off = float(np.linalg.norm(np.cross(T[:3, 3], axis)))
        if along < 1.0 - 1e-9 or off > 1e-9:
            raise _fail(
                path,
                f"wheel link {link.name!r}: its cylinder does not turn about its own axis; "
                "sphere tyre contacts need that (use BulletConfig(wheel_contact='cylinder'))",
            )


def read_urdf(
    path: str | os.PathLike[str],
    laser_link: str = "laser",
    products_of_inertia: bool = True,
    sphere_wheels: bool = False,
) -> UrdfFacts:
    """Parse and validate a robot URDF with yourdfpy (one-line BulletWorldError if malformed).

    Requires: primitive collision shapes only; a ``laser_link``; wheels = the links under
    continuous or revolute joints, each with one cylinder collision, on both sides.
    ``products_of_inertia=False`` leaves them out of ``lumped_urdf`` (see BulletConfig);
    ``sphere_wheels`` gives it sphere tyre contacts (module docstring).
    """
    path = str(path)
    urdf = _load_yourdfpy(path)
    robot = urdf.robot
    base = urdf.base_link
    names = {link.name for link in robot.links}
    if laser_link not in names:
        raise _fail(path, f"no laser link named {laser_link!r}")

    def pose(link: str) -> np.ndarray:
        return np.asarray(urdf.get_transform(frame_to=link, frame_from=base), dtype=float)

    pts, owners, boxes, masses = [], [], {}, {}
    for link in robot.links:
        Tl = pose(link.name)
        if link.inertial is not None:
            masses[link.name] = float(link.inertial.mass)
        for col in link.collisions:
            T = Tl @ _T(col.origin)
            pts.append(_footprint_points(col.geometry, T, path, link.name))
            owners.append(link.name)
            if col.geometry.box is not None:
                boxes[link.name] = (
                    tuple(float(s) for s in col.geometry.box.size),
                    tuple(float(v) for v in T[:3, 3]),
                )
    if not pts:
        raise _fail(path, "no collision geometry")
    allp = np.concatenate(pts)
    radius = float(np.hypot(allp[:, 0], allp[:, 1]).max())
    laser_T = pose(laser_link)
    lx, ly, lz = laser_T[:3, 3]
    # Shapes cut by the laser plane: rays start beyond their (padded) bounding boxes; the
    # fixed links that carry them stay separate links, so that the rest of the body's
    # bounding box lies below the plane and no ray ever reaches the robot's broadphase entry.
    reach, cut = 0.0, set()
    pad = AABB_PAD_M
    for q, owner in zip(pts, owners, strict=True):
        if q[:, 2].min() - pad <= lz <= q[:, 2].max() + pad:
            cut.add(owner)
            xs = (q[:, 0].min() - pad, q[:, 0].max() + pad)
            ys = (q[:, 1].min() - pad, q[:, 1].max() + pad)
            reach = max(reach, max(math.hypot(x - lx, y - ly) for x in xs for y in ys))
    parent_type = {j.child: j.type for j in robot.joints}
    separate = frozenset(
        n for n in cut if parent_type.get(n) == "fixed" and masses.get(n, 0.0) > 0.0
    )

    wheels = []
    for j in robot.joints:
        if j.type not in ("continuous", "revolute"):
            continue
        link = next(lk for lk in robot.links if lk.name == j.child)
        cyl = [c.geometry.cylinder for c in link.collisions if c.geometry.cylinder is not None]
        if len(cyl) != 1:
            raise _fail(path, f"wheel link {j.child!r} needs exactly one cylinder collision")
        if sphere_wheels:
            _check_on_axis(j, link, path)
        xyz = pose(j.child)[:3, 3]
        wheels.append(
            Wheel(
                joint=j.name,
                link=j.child,
                xyz=(float(xyz[0]), float(xyz[1]), float(xyz[2])),
                radius_m=float(cyl[0].radius),
                width_m=float(cyl[0].length),
                mass_kg=float(link.inertial.mass) if link.inertial is not None else 0.0,
                left=bool(xyz[1] > 0.0),
            )
        )
    if not any(w.left for w in wheels) or all(w.left for w in wheels):
        raise _fail(path, "need wheels (continuous joints with a cylinder) on both sides")
    tyres = frozenset(w.link for w in wheels) if sphere_wheels else frozenset()
    text, com, lump_mass = _lump(urdf, path, separate, products_of_inertia, tyres)
    return UrdfFacts(
        path=path,
        name=robot.name,
        base_link=base,
        radius_m=radius,
        laser_link=laser_link,
        laser_T=laser_T,
        laser_reach_m=reach,
        separate_links=tuple(sorted(separate)),
        link_masses=masses,
        total_mass_kg=float(sum(masses.values())),
        boxes=boxes,
        wheels=tuple(wheels),
        lumped_urdf=text,
        lumped_com=(float(com[0]), float(com[1]), float(com[2])),
        lumped_mass_kg=lump_mass,
        sphere_wheels=bool(sphere_wheels),
    )


def check_model(facts: UrdfFacts, model: RobotModel, tol_m: float = 1e-4) -> None:
    """Raise BulletWorldError if the URDF and the 2D sim's RobotModel disagree."""
    checks = [
        ("footprint radius r_i", facts.radius_m, model.radius_m),
        ("laser x", facts.laser_T[0, 3], model.laser_xyz[0]),
        ("laser y", facts.laser_T[1, 3], model.laser_xyz[1]),
        ("laser z", facts.laser_T[2, 3], model.laser_xyz[2]),
        ("wheel radius", np.mean([w.radius_m for w in facts.wheels]), model.wheel_radius_m),
        (
            "wheel separation",
            2.0 * np.mean([abs(w.xyz[1]) for w in facts.wheels]),
            model.wheel_separation_m,
        ),
    ]
    for what, a, b in checks:
        if not abs(float(a) - float(b)) <= tol_m:
            raise _fail(facts.path, f"{what} is {a:.6f} m here but {b:.6f} m in the RobotModel")
    yaw = math.atan2(facts.laser_T[1, 0], facts.laser_T[0, 0])
    if abs(yaw - model.laser_yaw) > 1e-6:
        raise _fail(facts.path, f"laser yaw {yaw:.6f} rad disagrees with the RobotModel")


def _quat_matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    """Rotation matrix of a PyBullet quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class JackalBody:
    """The robot's PyBullet body (the lumped URDF) in one physics client.

    PyBullet places a body by its base inertial frame (centre of mass, principal axes); this
    class converts to and from ``base_link`` poses.
    """

    def __init__(
        self,
        client: int,
        facts: UrdfFacts,
        *,
        wheel_friction: float,
        base_height_m: float,
        visuals: bool = False,
        urdf_file: str | os.PathLike[str] | None = None,
    ) -> None:
        """``urdf_file``: where ``facts.lumped_urdf`` is written already (else a temp file)."""
        self.client = client
        self.facts = facts
        self.base_height_m = float(base_height_m)
        flags = pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_USE_IMPLICIT_CYLINDER
        if not visuals:
            flags |= pb.URDF_IGNORE_VISUAL_SHAPES
        tmp = None
        if urdf_file is None:
            fd, tmp = tempfile.mkstemp(prefix="ssw_lumped_", suffix=".urdf")
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(facts.lumped_urdf)
            urdf_file = tmp
        try:
            self.body = pb.loadURDF(
                str(urdf_file), [0.0, 0.0, self.base_height_m], flags=flags, physicsClientId=client
            )
        except pb.error as e:
            raise _fail(facts.path, f"PyBullet could not load the lumped URDF: {e}") from None
        finally:
            if tmp is not None:
                os.unlink(tmp)
        n = pb.getNumJoints(self.body, physicsClientId=client)
        by_name = {
            pb.getJointInfo(self.body, j, physicsClientId=client)[1].decode(): j for j in range(n)
        }
        self.wheel_joints = [by_name[w.joint] for w in facts.wheels]
        self.wheel_left = np.array([w.left for w in facts.wheels])
        for j in range(-1, n):
            group, mask = GROUP_ROBOT, ROBOT_MASK
            if facts.sphere_wheels:  # tyres touch the floor only, the rest anything else
                tyre = j in self.wheel_joints
                group, mask = (GROUP_TYRE, GROUP_FLOOR) if tyre else (group, mask & ~GROUP_FLOOR)
            pb.setCollisionFilterGroupMask(self.body, j, group, mask, physicsClientId=client)
        for j in self.wheel_joints:
            pb.changeDynamics(self.body, j, lateralFriction=wheel_friction, physicsClientId=client)
        info = pb.getDynamicsInfo(self.body, -1, physicsClientId=client)
        self.mass_kg = float(info[0]) + sum(
            pb.getDynamicsInfo(self.body, j, physicsClientId=client)[0] for j in range(n)
        )
        # base_link -> inertial frame (l, q_l); keep its inverse for reading poses.
        self._l, self._ql = tuple(info[3]), tuple(info[4])
        self._inv_l, self._inv_ql = pb.invertTransform(self._l, self._ql, physicsClientId=client)

    # ---------------------------------------------------------------- state
    def reset(self, x: float, y: float, theta: float) -> None:
        """Put base_link at (x, y, theta) on the floor at rest; wheels at rest."""
        c = self.client
        q = pb.getQuaternionFromEuler((0.0, 0.0, theta), physicsClientId=c)
        pos, orn = pb.multiplyTransforms(
            (x, y, self.base_height_m), q, self._l, self._ql, physicsClientId=c
        )
        pb.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=c)
        pb.resetBaseVelocity(self.body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=c)
        for j in self.wheel_joints:
            pb.resetJointState(self.body, j, 0.0, 0.0, physicsClientId=c)

    def _query_pose(self) -> tuple[tuple[float, ...], tuple[float, ...], np.ndarray]:
        """(centre-of-mass position, base_link position, base_link rotation (3, 3)) from one
        PyBullet pose query."""
        c = self.client
        pos, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        p, q = pb.multiplyTransforms(pos, orn, self._inv_l, self._inv_ql, physicsClientId=c)
        return pos, p, _quat_matrix(q)

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)) of base_link in the world."""
        _, p, R = self._query_pose()
        return np.array(p), R

    def read(
        self,
    ) -> tuple[tuple[float, float, float], tuple[float, float], np.ndarray, np.ndarray]:
        """(planar pose (x, y, theta), twist (v, omega), base_link position (3,), rotation (3, 3)).

        theta is the heading of base_link's x axis in the plane; v the speed of base_link along
        it [m/s]; omega the yaw rate [rad/s]; R[2, 2] is 1 when upright.
        """
        pos, p, R = self._query_pose()
        lin, ang = pb.getBaseVelocity(self.body, physicsClientId=self.client)
        # velocity of base_link = v_com + w x (p_base - p_com)
        d = (p[0] - pos[0], p[1] - pos[1], p[2] - pos[2])
        vx = lin[0] + ang[1] * d[2] - ang[2] * d[1]
        vy = lin[1] + ang[2] * d[0] - ang[0] * d[2]
        theta = math.atan2(R[1, 0], R[0, 0])
        v = vx * math.cos(theta) + vy * math.sin(theta)
        return (p[0], p[1], theta), (v, ang[2]), np.array(p), R

    def read_pose(self) -> tuple[tuple[float, float, float], np.ndarray, np.ndarray]:
        """``read()`` without the twist, one PyBullet query fewer (the world's hot path: its
        twist is the step's mean from poses): ((x, y, theta), position (3,), rotation (3, 3))."""
        _, p, R = self._query_pose()
        return (p[0], p[1], math.atan2(R[1, 0], R[0, 0])), np.array(p), R

    def set_wheel_rates(self, left: float, right: float, torque_nm: float) -> None:
        """Velocity-controlled wheels: target rates [rad/s] under a torque limit [N m]."""
        rates = [left if is_left else right for is_left in self.wheel_left]
        pb.setJointMotorControlArray(
            self.body,
            self.wheel_joints,
            pb.VELOCITY_CONTROL,
            targetVelocities=rates,
            forces=[torque_nm] * len(rates),
            physicsClientId=self.client,
        )
