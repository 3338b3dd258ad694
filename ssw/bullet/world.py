"""The PyBullet 3D world behind the ``ssw.types.Backend`` protocol (the Gazebo stand-in).

One control step of ``scene.dt`` (0.05 s) with F = ``laser.frames_per_step`` frames (2):

1. Drive (``ssw.bullet.drive``): the command is clipped and rate-limited exactly as the 2D
   sim does, corrected by the twist feedback, and turned into wheel rates of a skid-steer
   drive (effective separation 1.5 x the track width), held for the whole step by
   velocity-controlled wheel motors. Whatever the tyres' slip makes of it is what happens.
2. For each frame k = 1..F: the crowd (``ssw.crowd``, the 2D sim's ORCA) advances dt / F and
   the pedestrian bodies are moved there; physics advances dt / F in substeps of at most
   1 / physics_hz (6 x 1/240 s); contacts are read; one ``rayTestBatch`` scan is cast from
   the laser link's pose. Frame 1 of 2 is at mid-step, frame 2 at the end of the step.
3. The 2D laser's noise model is applied to the F frames with the rng given to ``load``
   (the same draws as ``ssw.sim2d.World`` makes).
4. State: the pose of base_link from the physics and its step-mean achieved (v, omega); a collision is
   any contact of the robot with anything but the floor in either frame of the step;
   clearances are the 2D world's (2D distance from the footprint circle of radius r_i), so
   rewards mean the same in both worlds; ``fault`` when the robot has flipped or left the
   floor.

Body count: floor, robot, the merged static mesh (if any obstacle; one body per tile,
``BulletConfig.static_tile_m``) and one body per pedestrian. All but the robot are static
rigid bodies (``useMaximalCoordinates``), not fixed-base multibodies: Bullet's multibody
world runs its dynamics over every multibody in every substep, fixed or not (measured on
the bench scene, 12 pedestrians and 8 tiles, best of 6 interleaved runs: 0.22 -> 0.16 ms per
frame of 6 substeps; the same contacts and trajectories bit for bit). The world is Bullet's
``btMultiBodyDynamicsWorld`` (``RESET_USE_DISCRETE_DYNAMICS_WORLD``), not PyBullet's default
soft-body world, whose ray test and step also walk the (here empty) soft bodies: ~2 % of a
step, same results. ``load`` of a scene with the
same obstacles and pedestrian bodies as the one built reuses every body; any other scene
rebuilds the client with ``resetSimulation``, the only way PyBullet frees mesh shapes (after
removeBody, removeCollisionShape refuses: "it is used", and each shape kept about 50 kB).
Replays are bit-identical either way.

GUI (``gui=True``): PyBullet's window with visual shapes and a top-down camera on the scene;
only one GUI client per process (a PyBullet rule).
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pybullet as pb

from ssw.bullet.config import BulletConfig
from ssw.bullet.drive import SkidSteerDrive
from ssw.bullet.errors import BulletWorldError
from ssw.bullet.jackal import (
    GROUP_FLOOR,
    GROUP_ROBOT,
    GROUP_TYRE,
    JackalBody,
    UrdfFacts,
    check_model,
    read_urdf,
)
from ssw.bullet.lidar import Hokuyo
from ssw.bullet.pedestrians import PedestrianBodies, initial_heading
from ssw.bullet.statics import StaticBody, build_static_body
from ssw.geometry.raycast import PackedObstacles
from ssw.geometry.shapes import StaticMap
from ssw.robot import RobotModel, jackal, jackal_urdf_path
from ssw.scene import Scene, SceneError, atomic_write_text, validate_scene
from ssw.sim2d.collision import pedestrian_clearance, static_clearance
from ssw.sim2d.laser import LaserConfig, apply_noise
from ssw.sim2d.world import HEADING_MIN_SPEED
from ssw.types import WorldState

if TYPE_CHECKING:  # pragma: no cover
    from ssw.crowd import OrcaParams

log = logging.getLogger(__name__)

#: Half the side of the square floor [m].
FLOOR_HALF_SIZE_M = 500.0
#: Rays start this far [m] beyond the robot's own shapes in the laser plane.
RAY_START_MARGIN_M = 0.005


def _scene_key(scene: Scene, body_mode: str) -> tuple:
    """What the built bodies depend on: obstacles and each pedestrian's body."""
    peds = tuple(
        (p.shape if body_mode == "shape" else "circle", p.radius, p.height)
        for p in scene.pedestrians
    )
    return (scene.obstacles, peds)


class World:
    """The PyBullet world (``ssw.types.Backend``): a Jackal, its Hokuyo, obstacles, a crowd.

    Args:
        robot: the RobotModel the 2D sim uses (default ``ssw.robot.jackal()``); its URDF is
            loaded and must agree with it (footprint radius, laser frame, wheels).
        laser: the laser (default ``LaserConfig()``, noise on).
        orca: the crowd's ORCA parameters (default ``OrcaParams()``).
        gui: open PyBullet's GUI instead of the headless DIRECT client.
        config: physics settings (``BulletConfig``).
        urdf: a URDF to load instead of ``robot.urdf_path``.
    """

    def __init__(
        self,
        robot: RobotModel | None = None,
        laser: LaserConfig | None = None,
        orca: OrcaParams | None = None,
        *,
        gui: bool = False,
        config: BulletConfig | None = None,
        urdf: str | os.PathLike[str] | None = None,
    ) -> None:
        self.robot = robot if robot is not None else jackal()
        self.laser_cfg = laser if laser is not None else LaserConfig()
        self.orca = orca
        self.cfg = config if config is not None else BulletConfig()
        self.gui = bool(gui)
        path = urdf if urdf is not None else (self.robot.urdf_path or jackal_urdf_path())
        self.facts: UrdfFacts = read_urdf(
            path,
            products_of_inertia=self.cfg.products_of_inertia,
            sphere_wheels=self.cfg.wheel_contact == "sphere",
        )
        check_model(self.facts, self.robot)
        self._laser_height_m = self.robot.base_height_m + float(self.facts.laser_T[2, 3])
        self._ray_start_m = self.facts.laser_reach_m + RAY_START_MARGIN_M
        if self._ray_start_m >= self.laser_cfg.range_min:
            raise BulletWorldError(
                f"{self.facts.path}: the robot's own shapes reach {self.facts.laser_reach_m:.3f} m "
                f"from the laser in its plane, beyond range_min {self.laser_cfg.range_min} m"
            )
        self._tmpdir = tempfile.TemporaryDirectory(prefix="ssw_bullet_")
        self._urdf_file = os.path.join(self._tmpdir.name, "robot_lumped.urdf")
        atomic_write_text(self._urdf_file, self.facts.lumped_urdf)
        self.client = pb.connect(pb.GUI if self.gui else pb.DIRECT)
        if self.client < 0:
            raise BulletWorldError("pybullet: could not connect a physics client")
        if self.gui:
            pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=self.client)
        f_, n = self.laser_cfg.frames_per_step, self.laser_cfg.n_beams
        self._exact = np.empty((f_, n))
        self._scans = np.empty((f_, n), dtype=np.float32)
        self._poses = np.zeros((f_, 3))
        self._key: tuple | None = None
        self._dt: float | None = None
        self.scene: Scene | None = None
        self.crowd = None
        self.static: StaticBody | None = None
        self.peds: PedestrianBodies | None = None
        self._state: WorldState | None = None
        self._closed = False

    # ------------------------------------------------------------------ building
    def _physics_parameters(self, dt: float) -> None:
        frame_dt = dt / self.laser_cfg.frames_per_step
        self._substeps = max(1, math.ceil(frame_dt * self.cfg.physics_hz - 1e-9))
        pb.setGravity(0.0, 0.0, -9.81, physicsClientId=self.client)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=frame_dt,
            numSubSteps=self._substeps,
            numSolverIterations=self.cfg.solver_iterations,
            enableConeFriction=0,
            deterministicOverlappingPairs=1,
            physicsClientId=self.client,
        )

    def _build(self, scene: Scene) -> None:
        """Rebuild the client for ``scene``: floor, robot, static mesh, pedestrians."""
        c = self.client
        pb.resetSimulation(flags=pb.RESET_USE_DISCRETE_DYNAMICS_WORLD, physicsClientId=c)
        if self.gui:  # no redraws while the bodies are made
            pb.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 0, physicsClientId=c)
        self._physics_parameters(scene.dt)
        # A thin box, not a plane: a plane's infinite bounding box meets every laser ray in the
        # broadphase (0.07 ms per scan), the box's top face at z = 0 lies below them.
        half = (FLOOR_HALF_SIZE_M, FLOOR_HALF_SIZE_M, 0.05)
        floor_shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        floor_vis = -1
        if self.gui:
            floor_vis = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=half, rgbaColor=(0.9, 0.9, 0.9, 1.0), physicsClientId=c
            )
        self.floor = pb.createMultiBody(
            0.0,
            floor_shape,
            floor_vis,
            basePosition=(0.0, 0.0, -0.05),
            useMaximalCoordinates=True,
            physicsClientId=c,
        )
        pb.changeDynamics(
            self.floor, -1, lateralFriction=self.cfg.floor_friction, physicsClientId=c
        )
        floor_mask = GROUP_TYRE if self.facts.sphere_wheels else GROUP_ROBOT
        pb.setCollisionFilterGroupMask(self.floor, -1, GROUP_FLOOR, floor_mask, physicsClientId=c)
        self.body = JackalBody(
            c,
            self.facts,
            wheel_friction=self.cfg.wheel_friction,
            base_height_m=self.robot.base_height_m,
            visuals=self.gui,
            urdf_file=self._urdf_file,
        )
        self.lidar = Hokuyo(
            c,
            self.laser_cfg,
            self.facts.laser_T,
            self._ray_start_m,
            self.cfg.ray_threads,
            self.cfg.ray_predict,
            self.cfg.raw_rays,
        )
        self.static = build_static_body(
            c,
            scene.obstacles,
            self.cfg.mesh_tol_m,
            self._laser_height_m,
            visuals=self.gui,
            tile_m=self.cfg.static_tile_m,
        )
        self.peds = PedestrianBodies(
            c, scene.pedestrians, self.cfg.mesh_tol_m, self.cfg.pedestrian_body, visuals=self.gui
        )
        self._key = _scene_key(scene, self.cfg.pedestrian_body)
        self._dt = float(scene.dt)
        if self.gui:
            xmin, ymin, xmax, ymax = scene.bounds
            pb.resetDebugVisualizerCamera(
                cameraDistance=0.9 * max(xmax - xmin, ymax - ymin),
                cameraYaw=0.0,
                cameraPitch=-70.0,
                cameraTargetPosition=(0.5 * (xmin + xmax), 0.5 * (ymin + ymax), 0.0),
                physicsClientId=c,
            )
            pb.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 1, physicsClientId=c)

    def _check_scene(self, scene: Scene) -> None:
        if not isinstance(scene, Scene):
            raise BulletWorldError(
                f"World.load: expected an ssw.scene.Scene, got {type(scene).__name__}"
            )
        source = scene.name or "<scene>"
        validate_scene(scene, source)
        if not (math.isfinite(scene.dt) and scene.dt > 0):
            raise SceneError(f"{source}: dt: must be > 0, got {scene.dt!r}")
        for i, p in enumerate(scene.pedestrians):
            if p.height <= self._laser_height_m:
                log.warning(
                    "%s: pedestrians[%d] is %.2f m tall, not above the laser plane (%.3f m)",
                    source,
                    i,
                    p.height,
                    self._laser_height_m,
                )

    # ------------------------------------------------------------------ Backend
    def load(self, scene: Scene, rng: np.random.Generator) -> WorldState:
        """Build (or reuse) the world for ``scene``; both frames are taken at the start pose."""
        if self._closed:
            raise RuntimeError("World.load called after World.close")
        self._check_scene(scene)
        key = _scene_key(scene, self.cfg.pedestrian_body)
        if key != self._key or float(scene.dt) != self._dt:
            self._build(scene)
        self.scene = scene
        self._rng = rng
        smap = StaticMap.from_obstacles(scene.obstacles)
        self._packed = PackedObstacles.from_static_map(smap)
        if scene.pedestrians:
            from ssw.crowd import Crowd

            self.crowd = Crowd(scene, self.orca)
            self._heading = np.array(
                [initial_heading(p.start, p.waypoints) for p in scene.pedestrians]
            )
        else:
            self.crowd = None
            self._heading = np.zeros(0)
            self._no_peds = (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0, bool))
        self._move_pedestrians()
        x, y, th = (float(v) for v in scene.robot.start)
        self.body.reset(x, y, th)
        self.body.set_wheel_rates(0.0, 0.0, self.cfg.wheel_torque_nm)
        self.drive = SkidSteerDrive(
            self.robot,
            scene.dt,
            self.cfg.feedback_time_s,
            self.cfg.feedback_max_error_m,
            self.cfg.feedback_max_error_rad,
        )
        self._vel = (0.0, 0.0)
        self._steps = 0
        self._hit: dict[str, float] = {}
        read = self.body.read_pose()
        pose, p, R = read
        self._poses[:] = pose
        self.lidar.forget()  # the robot was placed anew: no previous frame to go by
        self.lidar.cast(self._exact[0], p, R)
        self._exact[1:] = self._exact[0]
        self._finish_step(read)
        return self._state.copy()

    def step(self, cmd: np.ndarray | Sequence[float]) -> WorldState:
        """Apply (v [m/s], omega [rad/s]) for one control step; returns the new state."""
        if self.scene is None:
            raise RuntimeError("World.step called before World.load")
        v_cmd, w_cmd = float(cmd[0]), float(cmd[1])
        if not (math.isfinite(v_cmd) and math.isfinite(w_cmd)):
            raise ValueError(f"World.step: command must be finite, got ({v_cmd}, {w_cmd})")
        left, right = self.drive.command(v_cmd, w_cmd)
        self.body.set_wheel_rates(left, right, self.cfg.wheel_torque_nm)
        pose0 = tuple(self._poses[-1])
        frame_dt = self._dt / self.laser_cfg.frames_per_step
        self._hit = {}
        for k in range(self.laser_cfg.frames_per_step):
            if self.crowd is not None:
                self.crowd.step(frame_dt)
                self._move_pedestrians()
            pb.stepSimulation(physicsClientId=self.client)
            self._read_contacts()
            read = self.body.read_pose()
            pose, p, R = read
            self._poses[k] = pose
            self.lidar.cast(self._exact[k], p, R)
        self._vel = self.drive.observe(pose0, pose)
        self._steps += 1
        self._finish_step(read)  # the last frame's read: the physics has not moved since
        return self._state.copy()

    def scans(self) -> np.ndarray:
        """(frames_per_step, n_beams) float32 ranges [m] of the last step (a copy)."""
        return self._scans.copy()

    def scan_poses(self) -> np.ndarray:
        """(frames_per_step, 3) robot pose (x, y, theta) at each frame of ``scans()``."""
        return self._poses.copy()

    def exact_scans(self) -> np.ndarray:
        """(frames_per_step, n_beams) float64 noise-free ranges [m] behind ``scans()``."""
        return self._exact.copy()

    def state(self) -> WorldState:
        if self._state is None:
            raise RuntimeError("World.state called before World.load")
        return self._state.copy()

    def body_count(self) -> int:
        """Bodies in the physics client (floor + robot + static mesh + pedestrians)."""
        return pb.getNumBodies(physicsClientId=self.client)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                pb.disconnect(physicsClientId=self.client)
            except pb.error:  # already gone (e.g. the GUI window was closed)
                pass
            self._tmpdir.cleanup()
        self.crowd = None
        self.scene = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ internals
    def _peds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        c = self.crowd
        if c is None:
            return self._no_peds
        return c.positions, c.velocities, c.radii, c.active

    def _move_pedestrians(self) -> None:
        if self.crowd is None:
            return
        pos, vel, _, act = self._peds()
        self.peds.update(pos, vel, self._heading, act, HEADING_MIN_SPEED)

    def _read_contacts(self) -> None:
        """Record the deepest contact of the robot with an obstacle or a pedestrian."""
        floor = self.floor
        static = self.static.ids if self.static is not None else frozenset()
        ped_ids = self.peds.ids
        tol = self.cfg.contact_tol_m
        for cp in pb.getContactPoints(bodyA=self.body.body, physicsClientId=self.client):
            other, dist = cp[2], cp[8]
            if other == floor or dist > tol:
                continue
            kind = "obstacle" if other in static else "pedestrian" if other in ped_ids else "other"
            if dist < self._hit.get(kind, math.inf):
                self._hit[kind] = dist

    def _finish_step(self, read: tuple) -> None:
        """The step's noisy scans and state, from ``read`` (``JackalBody.read_pose()`` now)."""
        self._scans[:] = apply_noise(self._exact, self.laser_cfg, self._rng)
        (x, y, th), p, R = read
        v, w = self._vel
        up_z = float(R[2, 2])
        pos, vel, rad, act = self._peds()
        ob = self._packed
        r = float(self.robot.radius_m)
        d_obs = static_clearance(x, y, r, ob.circles, ob.poly_verts, ob.poly_start)
        d_ped = pedestrian_clearance(x, y, r, pos, rad, act)
        with_ = min(self._hit, key=self._hit.get) if self._hit else None
        if with_ == "other":
            with_ = "obstacle"
        lift = abs(float(p[2]) - self.robot.base_height_m)
        fault = (
            not all(math.isfinite(q) for q in (x, y, th, v, w))
            or up_z < math.cos(self.cfg.fault_tilt_rad)
            or lift > self.cfg.fault_lift_m
        )
        self._state = WorldState(
            t=self._steps * self._dt,
            pose=np.array((x, y, th)),
            velocity=np.array((v, w)),
            # The crowd's own arrays: they hold still until the next step, and every state
            # handed out is a copy (``state``, ``step``, ``load``).
            ped_pos=pos,
            ped_vel=vel,
            ped_radius=rad,
            ped_active=act,
            collision=with_ is not None,
            collided_with=with_,
            nearest_obstacle_m=float(d_obs),
            nearest_pedestrian_m=float(d_ped),
            robot_radius=r,
            fault=bool(fault),
        )
