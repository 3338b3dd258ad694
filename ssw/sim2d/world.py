"""The light 2D world: unicycle robot, ORCA crowd, exact laser, exact collisions (a Backend).

One control step of ``scene.dt`` with F = ``laser.frames_per_step`` frames (F = 2 at 40 Hz):

1. The command is clipped to the robot's limits and the achieved (v, omega) moves toward it
   under the acceleration limits (ssw.sim2d.kinematics); it is then held for the whole step.
2. For each frame k = 1..F: the crowd advances dt / F, the robot is put on its arc at
   t0 + k dt / F, and a scan is cast from the laser origin (robot pose + the URDF's laser
   mount). So frame 1 of 2 sees the mid-step pose, frame 2 the end pose, each with the crowd
   at the same instant.
3. The noise model (ssw.sim2d.laser) is applied to the F frames with the rng given to ``load``
   (the only randomness in the world: F x n_beams normals, then F x n_beams uniforms, per step
   and at load; the crowd is deterministic), so a seed replays an episode bit for bit.
4. Clearances and collision flags are evaluated at the end pose.

A collision does not stop the world (the task layer ends the episode). Pedestrians ignore the
robot. A pedestrian's body shape is oriented along its walking direction; while it moves slower
than ``HEADING_MIN_SPEED`` it keeps its last heading (initially toward its first waypoint).
When both kinds of contact happen in one step, ``collided_with`` names the deeper one
(an obstacle on a tie). ``scene.bounds`` is not a wall: scenes that need one list it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ssw.geometry.raycast import PED_SHAPE_CODES, PackedObstacles, empty_pedestrians
from ssw.geometry.shapes import StaticMap
from ssw.robot import RobotModel, jackal
from ssw.sim2d.collision import pedestrian_clearance, static_clearance
from ssw.sim2d.kinematics import integrate_arc, limit_velocity
from ssw.sim2d.laser import Laser, LaserConfig
from ssw.types import WorldState

if TYPE_CHECKING:  # pragma: no cover
    from ssw.crowd import OrcaParams
    from ssw.scene import Scene


#: Below this speed [m/s] a pedestrian's body keeps its last heading.
HEADING_MIN_SPEED = 0.01


@njit(cache=True)
def _update_headings(vel, heading, min_speed):
    m2 = min_speed * min_speed
    for q in range(vel.shape[0]):
        vx = vel[q, 0]
        vy = vel[q, 1]
        if vx * vx + vy * vy > m2:
            heading[q] = math.atan2(vy, vx)


class World:
    """The 2D simulator behind the ``ssw.types.Backend`` protocol."""

    def __init__(
        self,
        robot: RobotModel | None = None,
        laser: LaserConfig | None = None,
        orca: OrcaParams | None = None,
    ) -> None:
        self.robot = robot if robot is not None else jackal()
        self.laser_cfg = laser if laser is not None else LaserConfig()
        self.orca = orca
        self.laser = Laser(
            self.laser_cfg, mount_xy=self.robot.laser_xyz[:2], mount_yaw=self.robot.laser_yaw
        )
        f, n = self.laser_cfg.frames_per_step, self.laser_cfg.n_beams
        self._exact = np.empty((f, n))  # noise-free ranges of the last frames [m]
        self._scans = np.empty((f, n), dtype=np.float32)
        self._poses = np.zeros((f, 3))
        self.scene: Scene | None = None
        self.crowd = None
        self.obstacles: PackedObstacles | None = None
        self.static_map: StaticMap | None = None
        self._rng: np.random.Generator | None = None

    # ------------------------------------------------------------------ Backend
    def load(self, scene: Scene, rng: np.random.Generator) -> WorldState:
        """Build the world for ``scene``; both frames of ``scans()`` are taken at the start pose."""
        self.scene = scene
        self._rng = rng
        self._dt = float(scene.dt)
        self._frame_dt = self._dt / self.laser_cfg.frames_per_step
        self.static_map = StaticMap.from_obstacles(scene.obstacles)
        self.obstacles = PackedObstacles.from_static_map(self.static_map)
        self._r = float(self.robot.radius_m)
        n_ped = len(scene.pedestrians)
        if n_ped:
            from ssw.crowd import Crowd  # L1 sibling; only needed for scenes with pedestrians

            self.crowd = Crowd(scene, self.orca)
            self._ped_shape = np.array(
                [PED_SHAPE_CODES[p.shape] for p in scene.pedestrians], dtype=np.int64
            )
            self._ped_heading = np.array(
                [_initial_heading(p.start, p.waypoints) for p in scene.pedestrians]
            )
        else:
            self.crowd = None
            pos, self._ped_heading, rad, self._ped_shape, act = empty_pedestrians()
            self._no_peds = (pos, pos.copy(), rad, act)
        self._steps = 0
        x, y, th = (float(v) for v in scene.robot.start)
        self._pose = (x, y, th)
        self._vel = (0.0, 0.0)
        for k in range(self.laser_cfg.frames_per_step):
            self._poses[k] = self._pose
            self._cast(k, self._pose)
        self._finish_step()
        return self._state

    def step(self, cmd: np.ndarray) -> WorldState:
        """Apply (v [m/s], omega [rad/s]) for one control step; returns the new state."""
        if self.scene is None:
            raise RuntimeError("World.step called before World.load")
        v_cmd, w_cmd = float(cmd[0]), float(cmd[1])
        if not (math.isfinite(v_cmd) and math.isfinite(w_cmd)):
            raise ValueError(f"World.step: command must be finite, got ({v_cmd}, {w_cmd})")
        v, w = limit_velocity(self._vel[0], self._vel[1], v_cmd, w_cmd, self.robot, self._dt)
        x0, y0, th0 = self._pose
        crowd = self.crowd
        pose = self._pose
        for k in range(self.laser_cfg.frames_per_step):
            if crowd is not None:
                crowd.step(self._frame_dt)
            pose = integrate_arc(x0, y0, th0, v, w, (k + 1) * self._frame_dt)
            self._poses[k] = pose
            self._cast(k, pose)
        self._pose = pose
        self._vel = (v, w)
        self._steps += 1
        self._finish_step()
        return self._state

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
        """The current state (a copy)."""
        if self.scene is None:
            raise RuntimeError("World.state called before World.load")
        return self._state.copy()

    def close(self) -> None:
        self.crowd = None
        self.scene = None

    # ------------------------------------------------------------------ internals
    def _peds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(positions, velocities, radii, active) of the crowd now."""
        c = self.crowd
        if c is None:
            return self._no_peds
        return c.positions, c.velocities, c.radii, c.active

    def _cast(self, k: int, pose: tuple[float, float, float]) -> None:
        pos, vel, rad, act = self._peds()
        if len(pos):
            _update_headings(vel, self._ped_heading, HEADING_MIN_SPEED)
        self.laser.cast(
            self._exact[k], pose, self.obstacles, pos, self._ped_heading, rad, self._ped_shape, act
        )

    def _finish_step(self) -> None:
        self.laser.add_noise(self._exact, self._scans, self._rng)
        x, y, th = self._pose
        pos, vel, rad, act = self._peds()
        ob = self.obstacles
        d_obs = static_clearance(x, y, self._r, ob.circles, ob.poly_verts, ob.poly_start)
        d_ped = pedestrian_clearance(x, y, self._r, pos, rad, act)
        hit_obs, hit_ped = d_obs <= 0.0, d_ped <= 0.0
        if hit_obs and (not hit_ped or d_obs <= d_ped):
            with_ = "obstacle"
        elif hit_ped:
            with_ = "pedestrian"
        else:
            with_ = None
        self._state = WorldState(
            t=self._steps * self._dt,
            pose=np.array(self._pose),
            velocity=np.array(self._vel),
            ped_pos=pos.copy(),
            ped_vel=vel.copy(),
            ped_radius=rad.copy(),
            ped_active=act.copy(),
            collision=with_ is not None,
            collided_with=with_,
            nearest_obstacle_m=d_obs,
            nearest_pedestrian_m=d_ped,
            robot_radius=self._r,
        )


def _initial_heading(
    start: tuple[float, float], waypoints: tuple[tuple[float, float], ...]
) -> float:
    """Heading [rad] toward the first waypoint that differs from ``start`` (0 if none)."""
    for wx, wy in waypoints:
        dx, dy = wx - start[0], wy - start[1]
        if dx * dx + dy * dy > 0.0:
            return math.atan2(dy, dx)
    return 0.0
