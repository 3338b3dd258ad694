"""Settings of the PyBullet world (physics rate, friction, drive, meshes, fault thresholds)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ssw.bullet.errors import BulletWorldError
from ssw.bullet.pedestrians import BODY_MODES

WHEEL_CONTACTS = ("sphere", "cylinder")


@dataclass(frozen=True)
class BulletConfig:
    """How ``ssw.bullet.World`` simulates; the defaults are the validated setting."""

    physics_hz: float = 240.0
    """Physics rate [Hz], at least 240; each laser frame (scene.dt / 2) is split into
    ceil(physics_hz * frame time) substeps."""
    wheel_contact: str = "sphere"
    """How the tyres touch the floor: 'sphere' (a sphere of the wheel's radius per wheel, the
    floor only; the wheel cylinders, fixed on the base, meet obstacles and pedestrians:
    6-9 % faster control steps, see ``ssw.bullet.jackal``) or 'cylinder' (the URDF's
    cylinders touch everything)."""
    solver_iterations: int = 10
    """Constraint solver iterations per substep."""
    wheel_friction: float = 0.5
    """Wheel lateral friction coefficient (jackal_description's mu)."""
    floor_friction: float = 1.0
    """Floor friction coefficient; PyBullet multiplies the two, so wheel-floor mu = 0.5."""
    wheel_torque_nm: float = 20.0
    """Torque limit of each velocity-controlled wheel motor [N m]; above what friction
    transmits (0.5 * 18.8 kg * 9.81 / 4 * 0.098 m = 2.3 N m), so the tyres slip first."""
    feedback_time_s: float = 0.25
    """Twist feedback of the drive (ssw.bullet.drive): the integrated along-track and heading
    errors are corrected at 1 / this rate [s]; 0 is the open-loop skid-steer drive."""
    feedback_max_error_m: float = 0.1
    """Clamp of the integrated along-track error [m] (a blocked robot does not wind up)."""
    feedback_max_error_rad: float = 0.1
    """Clamp of the integrated heading error [rad]."""
    products_of_inertia: bool = False
    """Give PyBullet the base's products of inertia. They tilt its principal axes 6.8 deg about
    y (ixz = 0.0164 kg m^2); PyBullet's base frame is the principal one, so its bounding box of
    the chassis then reaches into the laser plane and every beam pays a narrow-phase test
    against the robot (+0.04-0.09 ms per scan). Off: the moments about base_link's axes are
    kept, the products (<= 5 % of them) dropped - no measurable effect on a flat floor."""
    ray_threads: int = 1
    """Threads of each rayTestBatch (1: single core)."""
    ray_predict: bool = True
    """Cast each beam first only as far as the previous frame says it reaches, and again over
    the rest only when that returns nothing (``ssw.bullet.lidar``): the same ranges, fewer
    tests. False: one full-length ray per beam."""
    raw_rays: bool = True
    """Read the ray results through Bullet's C API (``ssw.bullet.raw_rays``: the same
    ranges without 13k Python objects per scan) where it is reachable (DIRECT clients of a
    pybullet build with its symbol table); False, or where it is not: ``rayTestBatch``."""
    mesh_tol_m: float = 5e-4
    """Largest radial error of the polygons that stand for discs and ellipses [m]."""
    static_tile_m: float = 6.0
    """The static mesh is cut into square tiles of this side [m], one body each
    (``ssw.bullet.statics``): the broadphase then skips the tiles a ray does not cross
    (bench scene, 8 tiles, one idle core, 5 paired runs: scan -10 %, control step -5 %;
    with rays shortened from the previous frame the trees are walked over short rays
    already, and each tile is one more body in every substep). 0: one body."""
    pedestrian_body: str = "shape"
    """'shape': each pedestrian's cross-section is its Scene shape (as the 2D laser sees it);
    'capsule': every pedestrian is a capsule of its bounding radius."""
    contact_tol_m: float = 1e-3
    """A contact point counts as a collision when its distance is below this [m]
    (PyBullet also reports points a little apart)."""
    fault_tilt_rad: float = math.pi / 4
    """The robot has flipped when base_link's z axis leans more than this [rad]."""
    fault_lift_m: float = 0.10
    """The robot has left the floor when base_link is this far above (or below) its resting
    height [m]."""

    def __post_init__(self) -> None:
        def bad(name: str, msg: str) -> BulletWorldError:
            return BulletWorldError(f"BulletConfig.{name}: {msg}, got {getattr(self, name)!r}")

        for name in (
            "physics_hz",
            "wheel_friction",
            "floor_friction",
            "wheel_torque_nm",
            "mesh_tol_m",
            "fault_tilt_rad",
            "fault_lift_m",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise bad(name, "must be a finite number")
            if v <= 0:
                raise bad(name, "must be > 0")
        for name in (
            "feedback_time_s",
            "feedback_max_error_m",
            "feedback_max_error_rad",
            "static_tile_m",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (v >= 0):
                raise bad(name, "must be a number >= 0")
        if self.physics_hz < 240.0:
            raise bad("physics_hz", "must be >= 240")
        for name in ("solver_iterations", "ray_threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise bad(name, "must be an integer >= 1")
        for name in ("products_of_inertia", "ray_predict", "raw_rays"):
            if not isinstance(getattr(self, name), bool):
                raise bad(name, "must be true or false")
        if self.wheel_contact not in WHEEL_CONTACTS:
            raise bad("wheel_contact", f"must be one of {', '.join(WHEEL_CONTACTS)}")
        if self.pedestrian_body not in BODY_MODES:
            raise bad("pedestrian_body", f"must be one of {', '.join(BODY_MODES)}")
        if not 0.0 <= self.contact_tol_m < 0.05:
            raise bad("contact_tol_m", "must be in [0, 0.05)")
